"""What the model figures are computed on: :class:`FigureSettings`, the terrains and models.

The settings of :mod:`wisar_env.viz.figures` (re-exported there): the seed and grid of the
procedural terrain, the curve-fit-error study; every figure puts the LKP at :data:`LKP`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wisar_env.lost_person import CHILD_1_6, LostPersonProfile
from wisar_env.prediction import IsoprobabilityModel, PredictionConfig
from wisar_env.terrain import DEFAULT_CELL_SIZE_M, DEFAULT_SHAPE, HeightMap, Obstacles

__all__ = ["DEFAULT_SEED", "LKP", "FigureSettings"]

LKP = (0.0, 0.0)
DEFAULT_SEED = 2011


@dataclass(frozen=True, slots=True, kw_only=True)
class FigureSettings:
    """What the figures are computed on.

    Attributes:
        seed: seed of the procedural terrain (``HeightMap.generate``).
        terrain_shape: (rows, cols) of the height map.
        cell_size_m: cell size, m (the default grid is [M11]'s 513 x 513 over 3 km).
        relief_m: max - min height of the rugged terrain, m.
        error_rays: ray-set sizes of the curve-fit-error study (Fig. 9).
        error_offsets: random ray-set offsets per size.
        error_reference_rays: rays of the "true" curves (360 in [M11] §V-A).
        error_time_s: time of the curves in the error study, s.
        dpi: resolution of the saved PNGs.
    """

    seed: int = DEFAULT_SEED
    terrain_shape: tuple[int, int] = DEFAULT_SHAPE
    cell_size_m: float = DEFAULT_CELL_SIZE_M
    relief_m: float = 250.0
    error_rays: tuple[int, ...] = (3, 5, 8, 10, 15, 20, 25, 30, 40, 60)
    error_offsets: int = 20
    error_reference_rays: int = 360
    error_time_s: float = 1800.0
    dpi: int = 110

    def __post_init__(self) -> None:
        if self.error_offsets < 1 or self.error_reference_rays < 3 or self.dpi < 20:
            raise ValueError(
                "error_offsets must be >= 1, error_reference_rays >= 3 and dpi >= 20, got "
                f"{self.error_offsets}, {self.error_reference_rays}, {self.dpi}"
            )
        if not self.error_rays or min(self.error_rays) < 3:
            raise ValueError(f"error_rays must be non-empty counts >= 3, got {self.error_rays}")

    @classmethod
    def quick(cls) -> FigureSettings:
        """Coarse settings for tests and smoke runs (seconds, not tens of seconds)."""
        return cls(
            terrain_shape=(65, 65),
            cell_size_m=3000.0 / 64,
            error_rays=(3, 8),
            error_offsets=2,
            error_reference_rays=36,
            dpi=40,
        )


def _rugged(s: FigureSettings) -> HeightMap:
    rng = np.random.default_rng(s.seed)
    return HeightMap.generate(
        rng, shape=s.terrain_shape, cell_size_m=s.cell_size_m, relief_m=s.relief_m
    )


def _flat(s: FigureSettings) -> HeightMap:
    return HeightMap.flat(s.terrain_shape, s.cell_size_m)


def _model(
    hm: HeightMap,
    n_rays: int,
    *,
    profile: LostPersonProfile = CHILD_1_6,
    obstacles: Obstacles | None = None,
) -> IsoprobabilityModel:
    cfg = PredictionConfig(n_rays=n_rays, ray_offset_rad=0.0)
    return IsoprobabilityModel.from_profile(hm, profile, cfg, obstacles=obstacles)
