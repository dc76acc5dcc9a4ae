# Fixed-point design of the ECU boundary: raw input -> Q value, Q value -> raw output.
"""Conversions between the raw ABI integers and internal Q values.

An input conversion computes ``q = round((raw * m + c) / 2**sh)`` for the Q
value of ``gain * phys + bias`` (normalisation or plain physical units); its
worst-case error is found by evaluating every raw value in the clipped range
(at most 65536), so the figure in the report is exact, not a bound. An output
conversion is the reverse with clipping to the declared range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import intmodel as im
from .fixpt import IoScaling, Q, frac_for, io_scaling


def _scale_constants(gain_per_raw: float, bias: float, frac: int) -> tuple[int, int, int]:
    """``(m, c, sh)`` with ``m ~ 2**30`` so that ``(raw*m + c) >> sh ~ (gain*raw + bias) * 2**frac``."""
    g = abs(gain_per_raw) * 2.0**frac
    sh = 30 - int(math.ceil(math.log2(g))) if g > 0 else 0
    sh = max(0, min(sh, 61))
    m = int(round(gain_per_raw * 2.0 ** (frac + sh)))
    c = int(round(bias * 2.0 ** (frac + sh)))
    while abs(c) >= 2**60 and sh > 0:   # keep raw*m + c well inside int64
        sh -= 1
        m = int(round(gain_per_raw * 2.0 ** (frac + sh)))
        c = int(round(bias * 2.0 ** (frac + sh)))
    return m, c, sh


@dataclass(frozen=True)
class InputConversion:
    """Raw input -> clipped raw -> Q value of ``gain * phys + bias``."""

    signal: str
    """Canonical input signal."""
    io: IoScaling
    """ABI scaling of the raw value."""
    raw_lo: int
    """Clip limit (raw) for the declared range's lower end."""
    raw_hi: int
    """Clip limit (raw) for the declared range's upper end."""
    m: int
    """Multiplier."""
    c: int
    """Offset (already scaled by 2**sh)."""
    sh: int
    """Rounding right shift."""
    q: Q
    """The resulting quantity (interval and exact worst-case error)."""

    def model(self, raw) -> np.ndarray:
        """Bit-exact conversion."""
        r = im.clip32(raw, self.raw_lo, self.raw_hi)
        return im.from_raw(r, self.m, self.c, self.sh)


def input_conversion(name: str, signal: str, lo: float, hi: float, gain: float, bias: float,
                     frac: int | None = None) -> InputConversion:
    """Design the conversion of ``signal`` clipped to ``[lo, hi]`` into Q(``gain*phys + bias``).

    The error is measured against the float reference, which clips the physical
    value at exactly ``lo``/``hi`` and applies ``gain*phys + bias``.
    """
    io = io_scaling(signal)
    rlo, rhi = io.raw_range(lo, hi)
    vals = sorted((gain * lo + bias, gain * hi + bias))
    if frac is None:
        frac = min(frac_for(*vals), 28)
    m, c, sh = _scale_constants(gain * io.scale, gain * io.offset + bias, frac)
    conv = InputConversion(signal, io, rlo, rhi, m, c, sh, Q.value(name, *vals, frac))
    raws = np.arange(0, io.raw_max + 1, dtype=np.int64)
    got = conv.model(raws) * 2.0**-frac
    want = gain * np.clip(io.phys_of(raws), lo, hi) + bias
    err = float(np.max(np.abs(got - want)))
    qlo, qhi = float(np.min(got)), float(np.max(got))
    return InputConversion(signal, io, rlo, rhi, m, c, sh,
                           Q.value(name, min(qlo, vals[0]), max(qhi, vals[1]), frac, err,
                                   note=f"from raw {signal}"))


@dataclass(frozen=True)
class OutputConversion:
    """Q value of ``(phys - bias) / gain`` -> raw output clipped to the declared range."""

    signal: str
    """Canonical output signal."""
    io: IoScaling
    """ABI scaling."""
    raw_lo: int
    """Clip limit (raw) of the declared range's lower end."""
    raw_hi: int
    """Clip limit (raw) of the declared range's upper end."""
    m: int
    """Multiplier."""
    c: int
    """Offset (scaled by 2**sh)."""
    sh: int
    """Rounding right shift."""
    frac: int
    """Binary point of the Q value converted."""
    err: float
    """Worst-case error added by the conversion (physical units; half an LSB plus constant rounding)."""

    def model(self, v) -> np.ndarray:
        """Bit-exact conversion."""
        return im.to_raw(v, self.m, self.c, self.sh, self.raw_lo, self.raw_hi)


def output_conversion(signal: str, lo: float, hi: float, scale: float, center: float, frac: int,
                      vmax: float) -> OutputConversion:
    """Design ``raw = clip(round((v*scale + center - offset) / lsb))`` for a Q(``frac``) value ``v``.

    ``vmax`` bounds ``|v|`` (for the error of the rounded multiplier).
    """
    io = io_scaling(signal)
    rlo, rhi = io.raw_range(lo, hi)
    m, c, sh = _scale_constants(scale * 2.0**io.frac * 2.0**-frac, (center - io.offset) * 2.0**io.frac, 0)
    # m, c are computed for a Q0 result from a Q(frac) input: (v * m + c) >> sh
    k_err = abs(m * 2.0**-sh - scale * 2.0**io.frac * 2.0**-frac) * vmax * 2.0**frac \
        + abs(c * 2.0**-sh - (center - io.offset) * 2.0**io.frac)
    # clipping to [rlo, rhi] instead of exactly [lo, hi] can move the value by < 1 LSB
    err = (0.5 + k_err) * io.scale + max(io.phys_of(rlo) - lo, hi - io.phys_of(rhi), 0.0)
    return OutputConversion(signal, io, rlo, rhi, m, c, sh, frac, err)
