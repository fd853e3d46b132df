"""Modules that moved keep their old import paths for one release, with a warning
(:mod:`wisar_env._moved`)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import baselines  # noqa: F401  (registers its moves)
import training  # noqa: F401  (registers its moves)
from wisar_env._moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_is_the_new_module_and_warns(old: str) -> None:
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=rf"{old} moved to {MOVED[old]}"):
        mod = importlib.import_module(old)
    assert mod is importlib.import_module(MOVED[old])


def test_no_module_is_left_at_an_old_path() -> None:
    assert {old.split(".")[0] for old in MOVED} == {"wisar_env", "baselines", "training"}
    for old in MOVED:
        package, name = old.rsplit(".", 1)
        home = importlib.import_module(package).__path__
        assert importlib.machinery.PathFinder.find_spec(name, home) is None, old


def test_from_an_old_path_works_in_a_fresh_interpreter() -> None:
    code = ("import warnings; warnings.simplefilter('error')\n"
            "try:\n    from wisar_env.figures import FIGURES\n"
            "except DeprecationWarning as e:\n    print('warned', e)\n")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("warned wisar_env.figures moved to wisar_env.viz.figures")


@pytest.mark.parametrize(
    ("old", "name", "new"),
    [
        ("wisar_env.terrain", "validate_layout", "wisar_env.layout"),
        ("wisar_env.lost_person", "read_profile", "wisar_env.profile_files"),
        ("wisar_env.lost_person", "load_profile", "wisar_env.profile_files"),
        ("baselines.common", "OneSearch", "baselines.contract"),
    ],
)
def test_a_name_that_moved_out_of_a_module_warns_and_is_the_new_one(
    old: str, name: str, new: str
) -> None:
    with pytest.warns(DeprecationWarning, match=rf"{old}\.{name} moved to {new}\.{name}"):
        got = getattr(importlib.import_module(old), name)
    assert got is getattr(importlib.import_module(new), name)
    with pytest.raises(AttributeError, match="no attribute 'nowhere'"):
        importlib.import_module(old).nowhere  # noqa: B018


def test_python_m_on_an_old_path_runs_the_new_module_and_warns() -> None:
    """``python -m baselines.robustness`` (the command the shipped manifest records) still
    runs the study's command line, with the warning."""
    command = [sys.executable, "-W", "always::DeprecationWarning", "-m", "baselines.robustness"]
    out = subprocess.run([*command, "--help"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("usage: python -m baselines.studies.robustness")
    assert "python -m baselines.robustness: the module moved to baselines.studies.robustness" in (
        out.stderr
    )


def test_python_m_baselines_studies_runs_the_papers_studies() -> None:
    out = subprocess.run([sys.executable, "-m", "baselines.studies", "--help"],
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert out.stdout.startswith("usage: python -m baselines.studies ")
    assert "table2-hypotheses" in out.stdout


def test_the_old_studies_names_warn_and_are_the_papers() -> None:
    import baselines.studies
    from baselines.studies import paper

    with pytest.warns(DeprecationWarning, match=r"baselines\.studies\.vb_table moved to"):
        assert baselines.studies.vb_table is paper.vb_table
