"""The registries of the simulation's models: how the lost person moves, how the team detects
it.

``TargetConfig.person_model`` names an entry of :data:`PERSON_MODELS`, ``RobotConfig.detection``
one of :data:`DETECTORS`; the configs accept exactly these keys (an unknown name is a
``ValueError`` listing them). :func:`~wisar_env.core.params.make_params` resolves the choice
once, and the core's step calls what was resolved: it names no model. A new model is one file
(its functions) and one registry line::

    from wisar_env.models import PersonModel, register_person_model

    register_person_model(PersonModel("stays_put", "never moves", advance=stay_put))

An entry's functions are given as callables or as ``"module:function"`` references, imported
when a configuration first uses them (the shipped entries are references, so importing
``wisar_env`` imports no kernel it does not use). Their signatures:

* a person model's ``advance(params, person, rows, terrain, *, knots) -> (person, path)``:
  every search's person through its phase ``rows`` (B,) of the timeline, as
  :func:`wisar_env.core.person.advance_person` (a :class:`~wisar_env.core.person.Person` in,
  the moved one and its :class:`~wisar_env.core.person.PersonMove` out);
* a detector's ``detect(params, team, path, hazard, threshold, t_disc) -> (hazard, t_found)``:
  (B,) arrays; ``team`` the robots' swept motion (:class:`~wisar_env.core.sensing.TeamMove`),
  ``path`` the person's, ``hazard`` what the search has accumulated so far, ``threshold`` the
  ``Exp(1)`` draw of its reset (``inf`` unless ``draws_threshold``), ``t_disc`` the time the
  swept disc of ``target_detection_radius_m`` first touched the person this step (``inf``:
  not, or not computed when ``swept_disc`` is off); ``t_found`` finite where the person is
  detected. ``detect=None`` is the disc alone.

Entries are frozen; names are lower-case identifiers and are never replaced (a published
result names its model), so :func:`register_person_model` refuses a name in use.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from wisar_env._checks import check_new_name

__all__ = [
    "DETECTORS",
    "PERSON_MODELS",
    "Detector",
    "PersonModel",
    "Ref",
    "register_detector",
    "register_person_model",
    "resolve",
]

#: A function, or a ``"module:function"`` reference to one.
Ref = Callable[..., Any] | str


@dataclass(frozen=True, slots=True)
class PersonModel:
    """How the simulated person moves (``TargetConfig.person_model``).

    Attributes:
        name: The registry key.
        what: One line for the docs and the errors.
        advance: The motion over a phase (the module's signature).
        decisions: At reset each search also draws three uniforms per decision (``t = 0``
            and every perturbation, :attr:`~wisar_env.core.person.Person.uniforms`), and the
            parameters carry the terrains' linear features and the strategy mix (the
            behavioural person's extra state).
    """

    name: str
    what: str
    advance: Ref
    decisions: bool = False


@dataclass(frozen=True, slots=True)
class Detector:
    """How the team detects the person (``RobotConfig.detection``; clues and obstacles keep
    their discs).

    Attributes:
        name: The registry key.
        what: One line for the docs and the errors.
        detect: The detection over a step (the module's signature); None: the swept disc.
        swept_disc: The step computes ``t_disc`` over the person's whole path (off, it is
            ``inf`` and costs nothing).
        draws_threshold: Each search draws one ``Exp(1)`` threshold from its detection
            stream at reset.
    """

    name: str
    what: str
    detect: Ref | None = None
    swept_disc: bool = True
    draws_threshold: bool = False


_PERSON: dict[str, PersonModel] = {}
_DETECTORS: dict[str, Detector] = {}
#: The person models, by name (read-only: add one with :func:`register_person_model`).
PERSON_MODELS: Mapping[str, PersonModel] = MappingProxyType(_PERSON)
#: The detectors, by name (read-only: add one with :func:`register_detector`).
DETECTORS: Mapping[str, Detector] = MappingProxyType(_DETECTORS)


def _register(table: dict[str, Any], kind: str, entry: Any, refs: tuple[str, ...]) -> Any:
    check_new_name(kind, entry.name, table)
    for ref in refs:
        value = getattr(entry, ref)
        if value is not None and not (callable(value) or (isinstance(value, str) and ":" in value)):
            raise ValueError(
                f"{kind} {entry.name!r}: {ref} is invalid: must be a function or a "
                f"'module:function' reference, got {value!r}"
            )
    table[entry.name] = entry
    return entry


def register_person_model(model: PersonModel) -> PersonModel:
    """Add ``model`` to :data:`PERSON_MODELS` (``person_model=model.name`` then works).

    Raises:
        ValueError: If the name is invalid or already registered, or ``advance`` is neither
            a function nor a reference.
    """
    return _register(_PERSON, "person model", model, ("advance",))  # type: ignore[no-any-return]


def register_detector(detector: Detector) -> Detector:
    """Add ``detector`` to :data:`DETECTORS` (``detection=detector.name`` then works).

    Raises:
        ValueError: If the name is invalid or already registered, or ``detect`` is neither
            None, a function nor a reference.
    """
    return _register(_DETECTORS, "detector", detector, ("detect",))  # type: ignore[no-any-return]


def resolve(ref: Ref) -> Callable[..., Any]:
    """The function ``ref`` names (a callable is itself).

    Raises:
        ValueError: If the module or the function cannot be found.
    """
    if callable(ref):
        return ref
    module, _, name = ref.partition(":")
    try:
        found = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"model function {ref!r} cannot be found: {exc}") from None
    if not callable(found):
        raise ValueError(f"model function {ref!r} is not callable")
    return found  # type: ignore[no-any-return]


register_person_model(PersonModel(
    "predictor", "obeys the predictor: the Eq. (6) slope law with the paper's perturbations",
    advance="wisar_env.core.person:advance_person"))  # fmt: skip
register_person_model(PersonModel(
    "behavioural", "reorientation strategies of Lost Person Behavior at Tobler's speed "
    "(wisar_env.behaviour)", advance="wisar_env.core.behavioural_person:advance_behavioural",
    decisions=True))  # fmt: skip
register_person_model(PersonModel(
    "to_find", "walks straight through the head start, then stays (a real case's person)",
    advance="wisar_env.core.case_person:advance_to_find"))  # fmt: skip
register_detector(Detector("disc", "certain within target_detection_radius_m"))
register_detector(Detector(
    "lateral_range", "Koopman's inverse-cube law with sweep width sweep_width_m",
    detect="wisar_env.core.detection:detect_lateral_range", swept_disc=False,
    draws_threshold=True))  # fmt: skip
