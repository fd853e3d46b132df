"""How one seed becomes an episode's random streams (one place for the layout).

``WisarEnv.reset(seed=s)`` (and search ``b`` of the batched core reset with seed ``s``) take
children of ``SeedSequence(s)``: child 0 for the simulation, child 4 for the action and
observation spaces. The simulation child gives the generators of the terrain (child 0), the
lost person (child 1) and the robots / ray offset (child 3), a fourth for the per-ray speed
factors (child 5), drawn only when ``ray_speed_jitter_3sigma > 0``, and a fifth for the
detection (child 6: the threshold of ``"lateral_range"`` detection, drawn only in that mode).
The other children (once a clue stream and spare streams) are never drawn; they keep their
numbers so that a seed gives the same episode as before.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SIMULATION", "SPACES", "Streams", "child", "make_streams"]

#: Children of ``SeedSequence(seed)``: the simulation and the agents' spaces.
SIMULATION, SPACES = 0, 4
#: Children of the simulation's sequence: terrain, lost person, robots / ray offset, the
#: per-ray speed factors (``PredictionConfig.ray_speed_jitter_3sigma``) and the detection
#: threshold (``RobotConfig.detection = "lateral_range"``).
_TERRAIN, _TARGET, _ROBOTS, _RAY_JITTER, _DETECTION = 0, 1, 3, 5, 6


def child(seed_seq: np.random.SeedSequence, i: int) -> np.random.SeedSequence:
    """Child ``i`` of ``seed_seq``, as ``seed_seq.spawn(i + 1)[i]`` on a fresh sequence
    (without spawning, so it can be called any number of times)."""
    return np.random.SeedSequence(
        seed_seq.entropy, spawn_key=(*seed_seq.spawn_key, i), pool_size=seed_seq.pool_size
    )


class Streams:
    """Independent random streams of one episode (``ray_jitter``: the per-ray speed factors,
    ``detection``: the lateral-range threshold, each drawn only when its option is on).

    Each generator is built on first use, from its child of the simulation sequence, and then
    kept: a stream never drawn costs nothing (building one is ~25 µs, most of a reset's
    seeding), and one built late draws exactly what one built early would.
    """

    __slots__ = ("_made", "_seq")

    def __init__(self, seed_seq: np.random.SeedSequence) -> None:
        self._seq = seed_seq
        self._made: dict[int, np.random.Generator] = {}

    def _stream(self, i: int) -> np.random.Generator:
        gen = self._made.get(i)
        if gen is None:
            gen = self._made[i] = np.random.Generator(np.random.PCG64(child(self._seq, i)))
        return gen

    @property
    def terrain(self) -> np.random.Generator:
        """The terrain stream (a pool's draw, a generated height map)."""
        return self._stream(_TERRAIN)

    @property
    def target(self) -> np.random.Generator:
        """The lost person's stream."""
        return self._stream(_TARGET)

    @property
    def robots(self) -> np.random.Generator:
        """The robots' stream (the ray offset)."""
        return self._stream(_ROBOTS)

    @property
    def ray_jitter(self) -> np.random.Generator:
        """The per-ray speed factors' stream."""
        return self._stream(_RAY_JITTER)

    @property
    def detection(self) -> np.random.Generator:
        """The detection threshold's stream."""
        return self._stream(_DETECTION)


def make_streams(seed_seq: np.random.SeedSequence) -> Streams:
    """The terrain, lost-person, robot, ray-jitter and detection streams of the simulation
    sequence ``seed_seq`` (each built on first use)."""
    return Streams(seed_seq)
