# PI loop on m_inj that makes the engine follow a torque demand (the thesis's chapter-3 test bed).
"""Torque-following fuel loop.

The thesis excited soi, EGR and VGT with APRBS while a PI controller on the injected
fuel tracked the cycle's torque. The loop here is that PI with a static feed-forward
(an affine torque-per-fuel estimate) so that the PI only trims; it integrates
conditionally so a saturated injector does not wind it up.

Examples
--------
>>> loop = TorqueFuelLoop(FuelLoopSettings())
>>> m = loop.step(tq_dem=100.0, tq_meas=100.0, n_eng=2000.0)
>>> bool(0.0 < m < 45.0)
True
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FuelLoopSettings:
    """Gains and limits of the torque-following fuel loop (defaults suit passenger-1.5l)."""

    kp: float = 0.04
    """Proportional gain [mg per Nm of torque error]."""
    ki: float = 0.6
    """Integral gain [mg per Nm s]."""
    torque_per_mg: float = 6.0
    """Feed-forward slope: brake torque gained per mg of fuel [Nm/mg]."""
    motoring_torque: float = -15.0
    """Feed-forward intercept: brake torque at zero fuel at 1000 rpm [Nm]."""
    motoring_per_krpm: float = -6.0
    """Change of the zero-fuel torque per 1000 rpm [Nm/krpm]."""
    m_inj_max: float = 45.0
    """Injector / smoke limit of the command [mg/stroke]."""
    dt: float = 0.1
    """Loop sample time [s]."""


class TorqueFuelLoop:
    """PI on m_inj with feed-forward; call :meth:`step` once per sample."""

    def __init__(self, settings: FuelLoopSettings):
        self.settings = settings
        self.integral = 0.0

    def feed_forward(self, tq_dem: float, n_eng: float) -> float:
        """Fuel that the affine torque estimate says delivers ``tq_dem`` at ``n_eng``."""
        s = self.settings
        zero_fuel = s.motoring_torque + s.motoring_per_krpm * (n_eng / 1000.0 - 1.0)
        return (tq_dem - zero_fuel) / s.torque_per_mg

    def step(self, tq_dem: float, tq_meas: float, n_eng: float) -> float:
        """Fuel command for this sample from the demand and the last measured torque."""
        s = self.settings
        err = tq_dem - tq_meas
        base = self.feed_forward(tq_dem, n_eng) + s.kp * err
        trial = self.integral + s.ki * err * s.dt
        cmd = base + trial
        if 0.0 <= cmd <= s.m_inj_max:
            self.integral = trial
        else:  # saturated: hold the integrator (no wind-up)
            cmd = min(max(base + self.integral, 0.0), s.m_inj_max)
        return cmd
