# Bit-exact integer-numpy twins of the fixed-point primitives in templates/c/dyncal_fixpt.h.j2.
"""The integer arithmetic of the generated C, on int64 numpy arrays.

Each function mirrors the C helper of the same name (without the ``dc_``
prefix) exactly: same rounding (half up: ``floor((x + 2**(sh-1)) / 2**sh)``),
same saturation. Arguments are int64 arrays holding int32 / uint16 values; the
callers keep every intermediate inside the domain the C helpers document
(|x| <= 2**62 before a shift), so int64 never overflows here either.

>>> import numpy as np
>>> rshr64(np.array([5, -5, 6, -6, -7]), 2).tolist()   # x/4 rounded half up
[1, -1, 2, -1, -2]
>>> mul32(np.array([2**30]), np.array([2**30]), 28).tolist()
[2147483647]
"""

from __future__ import annotations

import numpy as np

I32_MIN = -(2**31)
I32_MAX = 2**31 - 1


def i64(x) -> np.ndarray:
    """As an int64 array."""
    if isinstance(x, np.ndarray) and x.dtype == np.int64:
        return x
    return np.asarray(x, dtype=np.int64)


def _clamp(x, lo, hi) -> np.ndarray:
    # np.minimum/np.maximum: same result as np.clip, much less overhead on small arrays
    return np.minimum(np.maximum(x, lo), hi)


def sat32(x) -> np.ndarray:
    """Saturate to int32."""
    return _clamp(i64(x), I32_MIN, I32_MAX)


def rshr64(x, sh: int) -> np.ndarray:
    """Rounding arithmetic right shift (round half up)."""
    x = i64(x)
    if sh == 0:
        return x
    return (x + (np.int64(1) << np.int64(sh - 1))) >> np.int64(sh)


def mul32(a, b, sh: int) -> np.ndarray:
    """``sat32(rshr64(a * b, sh))`` for int32 a, b."""
    return sat32(rshr64(i64(a) * i64(b), sh))


def add32(a, b) -> np.ndarray:
    """Saturating int32 addition."""
    return sat32(i64(a) + i64(b))


def sub32(a, b) -> np.ndarray:
    """Saturating int32 subtraction."""
    return sat32(i64(a) - i64(b))


def clip32(x, lo: int, hi: int) -> np.ndarray:
    """Clamp to ``[lo, hi]``."""
    return _clamp(i64(x), lo, hi)


def requant32(x, frm: int, to: int) -> np.ndarray:
    """Move from ``frm`` to ``to`` fractional bits (rounded when dropping bits, saturated)."""
    if to >= frm:
        return sat32(i64(x) * (np.int64(1) << np.int64(to - frm)))
    return sat32(rshr64(x, frm - to))


def from_raw(raw, m: int, c: int, sh: int) -> np.ndarray:
    """Raw uint16 -> Q value: ``sat32(rshr64(raw * m + c, sh))``."""
    return sat32(rshr64(i64(raw) * np.int64(m) + np.int64(c), sh))


def to_raw(v, m: int, c: int, sh: int, lo: int, hi: int) -> np.ndarray:
    """Q value -> raw uint16, clipped to ``[lo, hi]``."""
    return _clamp(rshr64(i64(v) * np.int64(m) + np.int64(c), sh), lo, hi)


class Observer:
    """Running min/max of named intermediates (raw integers), for the simulation check."""

    def __init__(self):
        self.ranges: dict[str, tuple[int, int]] = {}

    def see(self, name: str, q) -> None:
        """Record the values ``q`` took."""
        lo, hi = int(np.min(q)), int(np.max(q))
        if name in self.ranges:
            plo, phi = self.ranges[name]
            lo, hi = min(lo, plo), max(hi, phi)
        self.ranges[name] = (lo, hi)


def raw_from_num(num, sh: int, lo: int, hi: int) -> np.ndarray:
    """Interpolation numerator scaled by ``2**sh`` -> raw, rounded and clipped."""
    return _clamp(rshr64(num, sh), lo, hi)


def lerp_q15(a, b, frac) -> np.ndarray:
    """``a * (32768 - frac) + b * frac`` (the interpolation numerator, scaled by 2**15)."""
    f = i64(frac)
    return i64(a) * (np.int64(32768) - f) + i64(b) * f


def prelookup_even(pos_q15, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Index and Q15 fraction from a position (in breakpoint steps, Q15), clipped to the table."""
    pos = _clamp(i64(pos_q15), 0, (n - 1) << 15)
    idx = pos >> 15
    frac = pos & 0x7FFF
    last = idx >= n - 1
    return np.where(last, n - 2, idx), np.where(last, 32768, frac)


def prelookup_explicit(raw, bps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index and Q15 fraction on explicit raw breakpoints (linear search from the start)."""
    bps = i64(bps)
    x = _clamp(i64(raw), bps[0], bps[-1])
    idx = np.zeros_like(x)
    for k in range(1, len(bps) - 1):   # the C walks up while x >= bp[i + 1]
        idx = np.where(x >= bps[k], k, idx)
    lo = bps[idx]
    frac = ((x - lo) << np.int64(15)) // (bps[idx + 1] - lo)
    return idx, frac
