# Hand-made demonstration controllers, maps and an urban/extra-urban style trajectory.
"""Demonstration calibrations of realistic size and range.

They stand in for ``dyncal invert`` / ``dyncal static`` output wherever a
calibration is needed before those stages have run (code generation tests, SIL
smoke runs). The numbers are shaped like a 1.5 L turbo diesel: about 4.2 Nm
per mg of fuel, SOI advancing with speed, EGR high at part load, VGT closing
at low speed and high load.

>>> s = demo_dynamic_set()
>>> sorted(s.elements)
['egr_pos', 'm_inj', 'soi', 'vgt_pos']
"""

from __future__ import annotations

import numpy as np

from .common import Port
from .files import EcuSet, make_set
from .hammerstein import HammersteinWienerController, InputNonlinearity, LinearBlock
from .lookup import Axis, LookupMap
from .pi import PIController
from .polynomial import volterra_eq314

SPEED_BREAKPOINTS = (600.0, 800.0, 1000.0, 1250.0, 1500.0, 1750.0, 2000.0, 2250.0, 2500.0,
                     2750.0, 3000.0, 3250.0, 3500.0, 3800.0, 4100.0, 4500.0)
"""Speed axis of the demo maps (rpm), denser at low speed as production maps are."""


def _tq_port() -> Port:
    return Port.make("tq_dem", -50.0, 450.0)


def _n_port() -> Port:
    return Port.make("n_eng", 600.0, 4500.0)


def demo_volterra(actuator: str):
    """A Volterra (eq. 3.14) controller for ``actuator`` with plausible normalised coefficients."""
    theta = {
        # steady state m_inj ~ tq_dem / 4.2 (normalised), a little speed dependence
        "m_inj": [0.060, 0.520, 0.030, 0.680, 0.020, -0.030, 0.050, -0.020, 0.010],
        "soi": [-0.100, 0.080, -0.280, 0.300, -0.020, 0.030, 0.010, 0.050, -0.020],
        "egr_pos": [-0.150, -0.300, -0.120, 0.600, -0.050, 0.020, 0.030, -0.010, 0.020],
    }[actuator]
    out = Port.make(actuator)
    return volterra_eq314(f"{actuator}_volterra", out, theta, _tq_port(), _n_port(),
                          provenance={"source": "dyncal_gen.controllers.examples (hand-made)"})


def demo_hw_vgt() -> HammersteinWienerController:
    """A Hammerstein-Wiener VGT controller (10 sigmoid units per input, 1 zero, 2 poles, 1 delay)."""
    rng = np.random.default_rng(7)
    nls = []
    for sign in (-1.0, -0.4):
        w = rng.uniform(1.0, 4.0, 10) * np.where(rng.random(10) < 0.5, -1, 1)
        b = rng.uniform(-2.0, 2.0, 10)
        a = sign * rng.uniform(0.02, 0.12, 10)
        nls.append(InputNonlinearity(tuple(w.round(4)), tuple(b.round(4)), tuple(a.round(4)),
                                     linear=0.1 * sign, offset=0.0))
    lbs = (LinearBlock((0.25, 0.10), (-1.1, 0.35), 1), LinearBlock((0.20, 0.05), (-1.0, 0.30), 1))
    bps = tuple(np.linspace(-2.0, 2.0, 10).round(4))
    vals = tuple(np.tanh(np.linspace(-2.0, 2.0, 10)).round(4))
    return HammersteinWienerController("vgt_pos_hw", (_tq_port(), _n_port()), Port.make("vgt_pos"),
                                       tuple(nls), lbs, bps, vals,
                                       provenance={"source": "dyncal_gen.controllers.examples (hand-made)"})


def demo_dynamic_set() -> EcuSet:
    """Four dynamic controllers: Volterra for m_inj, soi, egr_pos; Hammerstein-Wiener for vgt_pos."""
    els = {a: demo_volterra(a) for a in ("m_inj", "soi", "egr_pos")}
    els["vgt_pos"] = demo_hw_vgt()
    return make_set("dynamic", els)


def _map_values(actuator: str, n: np.ndarray, tq: np.ndarray) -> np.ndarray:
    N, T = np.meshgrid(n, tq, indexing="ij")
    load = np.clip(T / 450.0, 0.0, 1.0)
    spd = (N - 600.0) / 3900.0
    if actuator == "m_inj":
        v = np.clip(T, 0.0, None) / 4.2 + 2.0 + 3.0 * spd
        return np.clip(v, 0.0, 80.0)
    if actuator == "soi":
        return np.clip(-2.0 - 14.0 * spd - 6.0 * load + 3.0 * spd * load, -30.0, 10.0)
    if actuator == "egr_pos":
        return np.clip(70.0 * (1.0 - load) ** 1.5 * (1.0 - 0.6 * spd), 0.0, 100.0)
    return np.clip(95.0 - 45.0 * load * (1.0 - 0.5 * spd) - 10.0 * (1.0 - spd), 20.0, 100.0)


def demo_map(actuator: str, even_torque: bool = True) -> LookupMap:
    """A 16 x 16 speed x torque map for ``actuator`` (explicit speed axis, even torque axis)."""
    n = np.array(SPEED_BREAKPOINTS)
    tq_axis = Axis.evenly(-50.0, 450.0, 16) if even_torque else \
        Axis(tuple(float(v) for v in np.linspace(-50.0, 450.0, 16)))
    vals = _map_values(actuator, n, np.array(tq_axis.breakpoints)).round(3)
    return LookupMap(f"{actuator}_map", (_n_port(), _tq_port()), Port.make(actuator),
                     (Axis(SPEED_BREAKPOINTS), tq_axis), vals,
                     provenance={"source": "dyncal_gen.controllers.examples (hand-made)"})


def demo_torque_curve() -> LookupMap:
    """A 1-D m_inj-from-torque-demand curve (inner-torque style)."""
    tq = np.linspace(-50.0, 450.0, 11)
    vals = np.clip(np.clip(tq, 0.0, None) / 4.2 + 2.0, 0.0, 80.0).round(3)
    return LookupMap("m_inj_curve", (_tq_port(),), Port.make("m_inj"),
                     (Axis(tuple(float(v) for v in tq)),), vals)


def demo_static_set() -> EcuSet:
    """Four 16 x 16 maps, one per actuator."""
    return make_set("maps", {a: demo_map(a) for a in ("m_inj", "soi", "egr_pos", "vgt_pos")})


def demo_pi_boost() -> PIController:
    """A VGT boost-pressure PI loop (closing the vanes raises boost, hence negative gains)."""
    return PIController("vgt_boost_pi", (Port.make("p_boost_sp"), Port.make("p_boost")),
                        Port.make("vgt_pos"), kp=-0.25, ki=-0.8, sample_time_s=0.1,
                        initial_integrator=70.0)


def demo_trajectory(n_samples: int = 2000, seed: int = 0, dt: float = 0.1) -> dict:
    """A drive-cycle-like operating trajectory: speed ramps and holds, torque steps and tip-ins.

    Returns ``{"t", "n_eng", "tq_dem"}`` arrays at ``dt``; same seed -> same trajectory.
    """
    rng = np.random.default_rng(seed)
    n = np.empty(n_samples)
    tq = np.empty(n_samples)
    speed, torque = 800.0, 0.0
    k = 0
    while k < n_samples:
        hold = int(rng.integers(20, 120))
        target_n = float(rng.choice([800.0, 1200.0, 1800.0, 2400.0, 3000.0, 3600.0]))
        target_tq = float(rng.uniform(-40.0, 420.0))
        for j in range(hold):
            if k >= n_samples:
                break
            speed += np.clip(target_n - speed, -60.0, 60.0)
            torque += np.clip(target_tq - torque, -35.0, 35.0)
            n[k] = speed + rng.normal(0.0, 5.0)
            tq[k] = torque + rng.normal(0.0, 2.0)
            k += 1
    return {"t": np.arange(n_samples) * dt, "n_eng": n, "tq_dem": tq}
