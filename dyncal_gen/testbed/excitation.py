# Excitation signals for transient identification tests: APRBS, PRBS, chirp, eq. 6.1 limits, alternating holds.
"""Identification signals, all seeded.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(1)
>>> u = aprbs(100, -12.0, 0.0, min_hold=5, max_hold=20, rng=rng)
>>> bool(u.min() >= -12.0 and u.max() <= 0.0), len(np.unique(u)) > 3
(True, True)
"""

from __future__ import annotations

import numpy as np

from ..errors import UserInputError


def _check_holds(min_hold: int, max_hold: int) -> None:
    if min_hold < 1 or max_hold < min_hold:
        raise UserInputError(f"expected 1 <= min_hold <= max_hold (samples), got {min_hold}, {max_hold}")


def hold_lengths(n: int, min_hold: int, max_hold: int, rng: np.random.Generator) -> np.ndarray:
    """Random hold lengths (samples, uniform in [min_hold, max_hold]) that together cover n samples."""
    _check_holds(min_hold, max_hold)
    lengths = []
    total = 0
    while total < n:
        k = int(rng.integers(min_hold, max_hold + 1))
        lengths.append(k)
        total += k
    return np.array(lengths, dtype=int)


def aprbs(n: int, lo: float, hi: float, min_hold: int, max_hold: int,
          rng: np.random.Generator) -> np.ndarray:
    """Amplitude-modulated PRBS: random levels in [lo, hi] held for random lengths.

    The levels are drawn uniformly, so the amplitude range is covered as well as the
    frequency range (the reason the thesis preferred it to a chirp).
    """
    if not hi > lo:
        raise UserInputError(f"expected max > min, got min {lo}, max {hi}")
    lengths = hold_lengths(n, min_hold, max_hold, rng)
    levels = rng.uniform(lo, hi, len(lengths))
    return np.repeat(levels, lengths)[:n]


def prbs(n: int, lo: float, hi: float, min_hold: int, max_hold: int,
         rng: np.random.Generator) -> np.ndarray:
    """Pseudo-random binary sequence between lo and hi with random hold lengths."""
    lengths = hold_lengths(n, min_hold, max_hold, rng)
    levels = np.where(np.arange(len(lengths)) % 2 == 0, lo, hi).astype(float)
    if rng.random() < 0.5:
        levels = lo + hi - levels
    return np.repeat(levels, lengths)[:n]


def chirp(n: int, lo: float, hi: float, f0_hz: float, f1_hz: float, dt: float) -> np.ndarray:
    """Linear-frequency sweep from f0 to f1 over the record, between lo and hi."""
    t = np.arange(n) * dt
    duration = max(t[-1], dt) if n else dt
    phase = 2 * np.pi * (f0_hz * t + 0.5 * (f1_hz - f0_hz) / duration * t ** 2)
    return lo + (hi - lo) * 0.5 * (1.0 - np.cos(phase))


def scale_into_limits(r01: np.ndarray, lo, hi) -> np.ndarray:
    """Thesis eq. 6.1: output = (max - min) * random value + min, with min/max per sample.

    ``lo`` and ``hi`` are arrays (limit maps evaluated at each sample's speed and load)
    or scalars; values where max < min are refused.
    """
    r01 = np.asarray(r01, dtype=float)
    lo = np.broadcast_to(np.asarray(lo, dtype=float), r01.shape)
    hi = np.broadcast_to(np.asarray(hi, dtype=float), r01.shape)
    if np.any(hi < lo):
        raise UserInputError("limit maps give max < min at some operating points")
    return (hi - lo) * r01 + lo


#: The chapter-6 sequence: which of (speed, load, boost, EGR) a test point changes.
ALTERNATING_PATTERN = (
    ("n_eng", "tq_dem", "p_boost_sp", "egr_rate_sp"),   # vary all
    ("egr_rate_sp",),                                   # vary EGR only
    ("n_eng", "tq_dem", "p_boost_sp", "egr_rate_sp"),   # vary all
    ("p_boost_sp",),                                    # vary boost only
)


def alternating_holds(n: int, period: int, rng: np.random.Generator,
                      channels=("n_eng", "tq_dem", "p_boost_sp", "egr_rate_sp")) -> dict[str, np.ndarray]:
    """Random values in 0..1 per channel, changing per the alternating pattern every ``period`` samples.

    Scale the result into limits with :func:`scale_into_limits`.
    """
    if period < 1:
        raise UserInputError("expected a period of at least one sample")
    n_points = -(-n // period)
    values = {c: np.empty(n_points) for c in channels}
    current = {c: rng.random() for c in channels}
    for k in range(n_points):
        changed = ALTERNATING_PATTERN[k % len(ALTERNATING_PATTERN)]
        for c in channels:
            if k == 0 or c in changed:
                current[c] = rng.random()
            values[c][k] = current[c]
    return {c: np.repeat(v, period)[:n] for c, v in values.items()}
