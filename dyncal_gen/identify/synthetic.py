# Synthetic systems with known structure, to test and benchmark the identification structures.
"""Known systems excited by an amplitude-modulated PRBS.

These have nothing to do with the engine: they give the identification code
ground truth (terms, poles) to be checked against. All take a seed.

Examples
--------
>>> train = polynomial_system(500, seed=1)
>>> train.u.shape, train.input_names
((500, 2), ('a', 'b'))
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from .data import Experiment


def aprbs(n: int, n_inputs: int, rng: np.random.Generator, hold_min: int = 3, hold_max: int = 25) -> np.ndarray:
    """Amplitude-modulated PRBS in [-1, 1]: random levels held for random lengths (independent per column)."""
    out = np.empty((n, n_inputs))
    for j in range(n_inputs):
        t = 0
        while t < n:
            k = int(rng.integers(hold_min, hold_max + 1))
            out[t:t + k, j] = rng.uniform(-1.0, 1.0)
            t += k
    return out


POLYNOMIAL_TRUE_TERMS = {"1": 0.2, "y(t-1)": 0.5, "y(t-2)": -0.2, "a(t-1)": 0.8,
                         "a(t-1)*b(t-2)": 0.3, "b(t-1)^2": -0.4}
"""Terms and coefficients of :func:`polynomial_system` (names as PolynomialNarx writes them)."""


def polynomial_system(n: int, seed: int = 0, noise: float = 0.0) -> Experiment:
    """Polynomial NARX with the known terms :data:`POLYNOMIAL_TRUE_TERMS`; inputs ``a``, ``b``, output ``y``.

    ``noise`` is the standard deviation of white noise added to the output
    measurement only (the recursion runs on the noise-free output).
    """
    rng = np.random.default_rng(seed)
    u = aprbs(n, 2, rng, 1, 6)
    a, b = u[:, 0], u[:, 1]
    y = np.zeros(n)
    for t in range(2, n):
        y[t] = (0.2 + 0.5 * y[t - 1] - 0.2 * y[t - 2] + 0.8 * a[t - 1] + 0.3 * a[t - 1] * b[t - 2]
                - 0.4 * b[t - 1] ** 2)
    return Experiment(u, y + noise * rng.standard_normal(n), ("a", "b"), "y", f"polynomial_system(seed={seed})")


def nonlinear_plant(n: int, seed: int = 0, noise: float = 0.0) -> Experiment:
    """Second-order nonlinear plant with a speed-like operating input and a saturating output.

    Inputs ``fuel`` and ``speed``, output ``torque`` (names only; the dynamics
    are made up): a state-dependent gain, a slow and a fast state, and a
    static output saturation, in the spirit of a mean-value engine.
    """
    rng = np.random.default_rng(seed)
    u = aprbs(n, 2, rng, 4, 30)
    fuel, speed = 0.5 * (u[:, 0] + 1.0), 0.5 * (u[:, 1] + 1.0)
    x1 = np.empty(n)
    x2 = np.empty(n)
    # Start at rest for the first inputs, as a test bed run starts from a settled point.
    x1[0] = fuel[0] * (1.0 + 0.6 * speed[0])
    x2[0] = 0.08 * x1[0] / (0.08 + 0.05 * speed[0])
    for t in range(n - 1):
        x1[t + 1] = 0.7 * x1[t] + 0.3 * fuel[t] * (1.0 + 0.6 * speed[t])
        x2[t + 1] = 0.92 * x2[t] + 0.08 * x1[t] - 0.05 * speed[t] * x2[t]
    speed_prev = np.r_[speed[0], speed[:-1]]  # strictly proper: the output reacts one sample later
    y = 100.0 * np.tanh(1.5 * x1 + 0.8 * x2) - 20.0 * speed_prev
    return Experiment(np.c_[fuel * 30.0, 800.0 + speed * 1400.0], y + noise * rng.standard_normal(n),
                      ("fuel", "speed"), "torque", f"nonlinear_plant(seed={seed})")


HW_TRUE_POLES = ((0.85, 0.6), (0.9 + 0.2j, 0.9 - 0.2j))
"""Poles of the two linear blocks of :func:`hammerstein_wiener_system` (input 1, input 2)."""
HW_TRUE_ZEROS = (-0.5, 0.3)
"""Zero of each linear block, kept away from the poles so every pole shows in the response."""


def hammerstein_wiener_system(n: int, seed: int = 0, noise: float = 0.01) -> Experiment:
    """Two-input Hammerstein-Wiener system: static input maps, 2-pole/1-zero blocks, static output map.

    ``w1 = tanh(2 u1)``, ``w2 = u2 + 0.5 u2^2``; block i is
    ``B_i(q)/F_i(q)`` with one sample delay, one zero and the poles
    :data:`HW_TRUE_POLES` and unit static gain; ``z`` is the sum of both blocks
    and the output map is ``y = 2 z + 0.6 z^2`` (monotone over the reachable
    range). ``noise`` is relative to the output's standard deviation.
    """
    rng = np.random.default_rng(seed)
    u = aprbs(n, 2, rng, 2, 20)
    w = [np.tanh(2.0 * u[:, 0]), u[:, 1] + 0.5 * u[:, 1] ** 2]
    z = np.zeros(n)
    for wi, poles, zero in zip(w, HW_TRUE_POLES, HW_TRUE_ZEROS):
        F = np.real(np.poly(poles))
        B = np.array([1.0, -zero])
        B = B * F.sum() / B.sum()  # unit static gain
        # Leading zero: one sample delay. The blocks start at rest for their first input.
        z += lfilter(np.r_[0.0, B], F, wi - wi[0]) + wi[0]
    y = 2.0 * z + 0.6 * z ** 2
    y = y + noise * float(np.std(y)) * rng.standard_normal(n)
    return Experiment(u, y, ("u1", "u2"), "y", f"hammerstein_wiener_system(seed={seed})")


def escaping_map(n: int, seed: int = 0) -> Experiment:
    """Chaotic logistic map (r = 4) measured with noise, input ``u`` nudging it slightly.

    At r = 4 the map just fills [0, 1]; when the polynomial fitted to the noisy
    samples overshoots, its free run leaves [0, 1] and diverges. Seed 3 with
    300 samples does so for a degree-2 model with one input and one output lag:
    a reproducible training run that must be refused.
    """
    rng = np.random.default_rng(seed)
    u = aprbs(n, 1, rng, 1, 3)
    y = np.empty(n)
    y[0] = 0.3
    for t in range(1, n):
        y[t] = min(max(4.0 * y[t - 1] * (1.0 - y[t - 1]) + 0.01 * u[t - 1, 0], 0.0), 1.0)
    return Experiment(u, y + 0.02 * rng.standard_normal(n), ("u",), "y", f"escaping_map(seed={seed})")


def engine_like(n: int, seed: int = 0, noise: float = 0.01) -> dict:
    """Five-input, three-output plant shaped like the thesis's study 1 (not a physical engine).

    Inputs ``fuel, soi, egr, vgt, speed`` (APRBS in [-1, 1]); outputs
    ``torque`` (fast lag of an efficiency-weighted fuel), ``nox`` (exponential
    in a slow boost state, the EGR fraction and the injection timing) and
    ``pm`` (rising sharply at low air-fuel ratio). ``noise`` is relative to
    each output's standard deviation. Returns ``{output name: Experiment}``.
    """
    rng = np.random.default_rng(seed)
    u = aprbs(n, 5, rng, 5, 40)
    fuel, soi, egr, vgt, speed = (0.5 * (u[:, j] + 1.0) for j in range(5))
    tq, boost, xegr = np.empty(n), np.empty(n), np.empty(n)
    b_in = 0.4 + 0.5 * fuel * (1.2 - vgt) * (0.5 + speed)
    tq[0], boost[0], xegr[0] = fuel[0], b_in[0], egr[0] / (1.0 + b_in[0])
    for t in range(n - 1):
        eff = 1.0 - 0.4 * (soi[t] - 0.6) ** 2 - 0.2 * xegr[t]
        tq[t + 1] = 0.6 * tq[t] + 0.4 * (fuel[t] * eff * (0.8 + 0.4 * boost[t]) - 0.1 * speed[t])
        boost[t + 1] = 0.93 * boost[t] + 0.07 * b_in[t]
        xegr[t + 1] = 0.8 * xegr[t] + 0.2 * egr[t] / (1.0 + boost[t])
    lam = (0.6 + boost) / (0.2 + fuel)
    out = {"torque": 200.0 * tq,
           "nox": 80.0 * np.exp(1.5 * fuel - 2.5 * xegr + 1.2 * (1.0 - soi)) * (0.6 + 0.4 * boost),
           "pm": 0.3 + 4.0 / (1.0 + np.exp(4.0 * (lam - 1.6)))}
    names = ("fuel", "soi", "egr", "vgt", "speed")
    exps = {}
    for k, y in out.items():
        y = np.r_[y[0], y[:-1]]  # measured one sample later: no direct feed-through
        exps[k] = Experiment(u, y + noise * float(np.std(y)) * rng.standard_normal(n), names, k,
                             f"engine_like(seed={seed})")
    return exps
