# Settings of the static calibration: grid, DoE, calibration bounds, emission limits, smoothness.
"""Frozen settings of ``dyncal static`` and the parsing of their command-line forms.

Examples
--------
>>> parse_grid("16x16")
(16, 16)
>>> StaticSettings().variant
'pointwise'
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ..errors import UserInputError

VARIANTS: tuple[str, ...] = ("pointwise", "cycle-weighted")
"""The two ways of applying the emission limits."""

#: Speed envelope (idle, rated) of the shipped engines [rpm]; other engines use ``DEFAULT_SPEEDS``.
ENGINE_SPEEDS: dict[str, tuple[float, float]] = {"passenger-1.5l": (800.0, 4000.0),
                                                 "v6-3.0l": (800.0, 2500.0)}
DEFAULT_SPEEDS = (800.0, 4000.0)


def parse_grid(text: str, source: str = "--grid") -> tuple[int, int]:
    """``"16x16"`` -> ``(16, 16)`` (speed points x torque points), each 3..64."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", str(text))
    if not m:
        raise UserInputError(f"expected SPEEDSxTORQUES such as 16x16, got {text!r}", source=source)
    n_speed, n_torque = int(m.group(1)), int(m.group(2))
    for count, what in ((n_speed, "speed"), (n_torque, "torque")):
        if not 3 <= count <= 64:
            raise UserInputError(f"expected 3..64 {what} points, got {count} (in {text!r})", source=source)
    return n_speed, n_torque


@dataclass(frozen=True)
class Bounds:
    """Calibration bounds of the air-path and injection-timing actuators (what the maps may command)."""

    soi: tuple[float, float] = (-16.0, 2.0)
    """Start of injection [degCA after TDC]."""
    egr_pos: tuple[float, float] = (0.0, 75.0)
    """EGR valve position [%] (the valve's flow stops growing near 80 %)."""
    vgt_pos: tuple[float, float] = (25.0, 100.0)
    """VGT vane position [%, 100 = open]."""
    m_inj: tuple[float, float] = (0.0, 45.0)
    """Injected fuel [mg/stroke]; the upper end is the injector / full-load limit."""

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """``{actuator: (lo, hi)}`` in the order m_inj, soi, egr_pos, vgt_pos."""
        return {"m_inj": self.m_inj, "soi": self.soi, "egr_pos": self.egr_pos, "vgt_pos": self.vgt_pos}


@dataclass(frozen=True)
class DoeSettings:
    """Space-filling steady-state test plan run on the settled engine, one speed line at a time."""

    points_per_speed: int = 192
    """Sobol points per speed line over (m_inj, soi, egr_pos, vgt_pos)."""
    hold_s: float = 5.0
    """Shortest hold of each point before it counts as settled [s]."""
    max_hold_s: float = 12.0
    """Longest hold; a point still moving then is logged with its drift [s]."""
    average_s: float = 0.5
    """Averaging window at the end of each hold [s]."""
    settle_tolerance_nm: float = 0.05
    """A point is settled when the torque moved less than this over the last second [Nm]."""
    workers: int = 2
    """Processes running speed lines in parallel (FMPy is not thread-safe)."""


@dataclass(frozen=True)
class StaticSettings:
    """Everything that decides a static calibration (same settings and engine -> same maps)."""

    grid: tuple[int, int] = (16, 16)
    """Speed points x torque points of the maps."""
    variant: str = "pointwise"
    """``pointwise`` (limits at every cell) or ``cycle-weighted`` (limits on cycle totals)."""
    cycle: str = "eudc"
    """Cycle whose residence time weights the cells (cycle-weighted) and that scores the maps."""
    nox_limit_ppm: float | None = None
    """NOx limit: per cell (pointwise, default 230 ppm) or on the cycle mean (cycle-weighted,
    default 127 ppm, the thesis's production maps)."""
    pm_limit_gph: float | None = None
    """PM limit: per cell (pointwise, default none: the smoke limit on lambda does the work) or on
    the cycle mean (cycle-weighted, default 2.15 g/h)."""
    outside_nox_limit_ppm: float = 230.0
    """Cycle-weighted only: point-wise NOx limit of the cells the cycle never visits [ppm]."""
    full_load_fraction: float = 0.8
    """Point-wise emission limits apply up to this fraction of each speed's full-load torque;
    above it (the full-load region) only the smoke limit does, as in production calibrations."""
    lambda_min: float = 1.2
    """Smoke limit: lowest oxygen-based lambda a cell may run at (both variants)."""
    speed_range: tuple[float, float] | None = None
    """Speed axis (idle, rated) [rpm]; default from the engine (``ENGINE_SPEEDS``)."""
    smoothing: float = 1.0
    """Weight of the smoothness penalty (squared second differences of the normalised soi, EGR
    and VGT maps between neighbouring cells) relative to the fuel cost."""
    pm_weight: float = 0.02
    """PM in the cost [mg of fuel per g/h of PM at a cell]: a tie-breaker. Fuel is nearly flat
    along many soi/EGR/VGT directions, and without it point-wise maps (where PM is bounded
    only by the smoke limit) land anywhere on that plateau, PM and all."""
    seed: int = 0
    """Seed of the scrambled Sobol test plan."""
    torque_tolerance_nm: float = 0.3
    """Verification on the engine: fuel is corrected until each cell is within this [Nm]."""
    bounds: Bounds = field(default_factory=Bounds)
    """Calibration bounds of the actuators."""
    doe: DoeSettings = field(default_factory=DoeSettings)
    """Test plan and settling."""

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise UserInputError(f"unknown variant {self.variant!r}; expected one of {', '.join(VARIANTS)}",
                                 source="--variant")
        for name, val in (("nox_limit_ppm", self.nox_limit_ppm), ("pm_limit_gph", self.pm_limit_gph)):
            if val is not None and not val > 0:
                raise UserInputError(f"expected a positive limit, got {val!r}",
                                     source="--" + name.split("_limit")[0] + "-limit")
        if not 0.9 <= self.lambda_min <= 3.0:
            raise UserInputError(f"expected a smoke limit lambda in [0.9, 3], got {self.lambda_min!r}",
                                 source="--lambda-min")
        if self.smoothing < 0:
            raise UserInputError(f"expected a non-negative smoothing weight, got {self.smoothing!r}",
                                 source="--smoothing")

    @property
    def nox_limit(self) -> float:
        """The NOx limit in force for this variant [ppm]."""
        if self.nox_limit_ppm is not None:
            return float(self.nox_limit_ppm)
        return 230.0 if self.variant == "pointwise" else 127.0

    @property
    def pm_limit(self) -> float | None:
        """The PM limit in force for this variant [g/h] (None: no point-wise PM limit)."""
        if self.pm_limit_gph is not None:
            return float(self.pm_limit_gph)
        return None if self.variant == "pointwise" else 2.15
