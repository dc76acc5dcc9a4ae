# Fixed-point design: raw I/O scalings, Q-format choice, and interval range/error analysis.
"""Word lengths, binary points and worst-case errors of every intermediate.

Raw I/O (the ABI, the A2L and the DBC share it): every signal travels as an
unsigned raw integer with ``phys = raw * 2**-frac + offset``, ``offset`` the
signal table's minimum and ``frac`` the largest that fits the span in the raw
width (13 bits for commands, so four fit one CAN frame with an alive counter
and a CRC; 16 bits otherwise).

Internally every value is an ``int32`` in Q format (``value = q * 2**-frac``).
:class:`Q` carries a value's interval (range analysis) and its worst-case
absolute error against the float64 reference; the ``mul``/``add``/... helpers
choose shifts and propagate both, so a controller design is a short program of
such calls and its report lists every intermediate.

>>> io = io_scaling("m_inj")
>>> io.bits, io.frac, io.scale, io.offset
(13, 6, 0.015625, 0.0)
>>> x = Q.value("x", -1.0, 1.0, 28)
>>> y = mul("y", x, const("k", 0.75), 28)
>>> (y.lo, y.hi, y.frac)
(-0.75, 0.75, 28)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import UserInputError
from ..signals import SIGNALS

INT32_MAX = 2**31 - 1
INT32_MIN = -(2**31)
COMMAND_BITS = 13
"""Raw width of actuator and set-point commands (4 x 13 + 4 + 8 = 64 bits: one classic CAN frame)."""
SIGNAL_BITS = 16
"""Raw width of every other signal."""
MAX_FRAC = 30
"""Never more fractional bits than this (keeps shifts small and constants readable)."""


@dataclass(frozen=True)
class IoScaling:
    """Raw <-> physical scaling of one signal at the ECU boundary."""

    signal: str
    """Canonical signal name."""
    bits: int
    """Raw width (raw in 0 .. 2**bits - 1)."""
    frac: int
    """Binary point: ``scale = 2**-frac``."""
    offset: float
    """Physical value at raw 0 (the signal table's minimum)."""

    @property
    def scale(self) -> float:
        """Physical units per raw count."""
        return 2.0 ** -self.frac

    @property
    def raw_max(self) -> int:
        """Largest raw value."""
        return 2**self.bits - 1

    def raw_of(self, phys: float, rounding=round) -> int:
        """Physical -> raw (rounded, clipped to the raw width)."""
        r = int(rounding((phys - self.offset) * 2.0**self.frac))
        return min(max(r, 0), self.raw_max)

    def phys_of(self, raw):
        """Raw -> physical."""
        return raw * self.scale + self.offset

    def raw_range(self, lo: float, hi: float) -> tuple[int, int]:
        """The raw values whose physical value lies inside ``[lo, hi]`` (clip limits)."""
        rlo = self.raw_of(lo, lambda v: math.ceil(v - 1e-9))
        rhi = self.raw_of(hi, lambda v: math.floor(v + 1e-9))
        return rlo, rhi


def io_scaling(name: str) -> IoScaling:
    """The ABI scaling of a canonical signal (commands 13 bits, others 16 bits)."""
    sig = SIGNALS[name]
    bits = COMMAND_BITS if sig.role in ("actuator", "setpoint") else SIGNAL_BITS
    span = sig.maximum - sig.minimum
    frac = int(math.floor(math.log2((2**bits - 1) / span)))
    return IoScaling(name, bits, frac, sig.minimum)


def frac_for(lo: float, hi: float, word: int = 32, headroom_bits: int = 1, cap: int = MAX_FRAC) -> int:
    """Fractional bits so ``[lo, hi]`` fits a signed ``word`` with ``headroom_bits`` to spare."""
    maxabs = max(abs(lo), abs(hi), 2.0**-20)
    f = word - 1 - headroom_bits - int(math.ceil(math.log2(maxabs)))
    if maxabs * 2.0**f >= 2.0 ** (word - 1 - headroom_bits):  # exact powers of two
        f -= 1
    return min(f, cap)


@dataclass
class Q:
    """A fixed-point quantity at design time: interval, binary point and error bound."""

    name: str
    """Name in the report (matches the C variable or constant)."""
    lo: float
    """Lower end of the real value's interval."""
    hi: float
    """Upper end of the real value's interval."""
    frac: int
    """Fractional bits of the int32 representation."""
    err: float = 0.0
    """Worst-case absolute difference from the float64 reference value."""
    raw: int | None = None
    """For constants: the stored integer."""
    word: int = 32
    """Word length in bits."""
    note: str = ""
    """Remark in the report (e.g. 'clipped', 'state')."""

    @classmethod
    def value(cls, name, lo, hi, frac, err=0.0, note="") -> "Q":
        """A runtime value with a known interval."""
        return cls(name, float(lo), float(hi), int(frac), float(err), note=note)

    @property
    def maxabs(self) -> float:
        """Largest magnitude in the interval."""
        return max(abs(self.lo), abs(self.hi))

    @property
    def safe(self) -> bool:
        """True if range analysis proves the int representation cannot saturate."""
        lim = 2.0 ** (self.word - 1)
        return -lim <= math.floor(self.lo * 2.0**self.frac) - 1 and math.ceil(self.hi * 2.0**self.frac) + 1 < lim

    def report(self) -> dict:
        """Row of the fixed-point report."""
        row = {"name": self.name, "word": f"int{self.word}", "frac_bits": self.frac,
               "lsb": 2.0**-self.frac, "range": [self.lo, self.hi], "max_error": self.err,
               "saturation_possible": not self.safe}
        if self.raw is not None:
            row["stored"] = self.raw
        if self.note:
            row["note"] = self.note
        return row


def const(name: str, value: float, frac: int | None = None, word: int = 32) -> Q:
    """A constant stored as ``round(value * 2**frac)`` (``frac`` chosen for precision if omitted)."""
    if frac is None:
        frac = frac_for(value, value, word, headroom_bits=1)
    raw = int(round(value * 2.0**frac))
    lim = 2 ** (word - 1)
    if not -lim <= raw < lim:
        raise UserInputError(f"constant {name} = {value:g} does not fit int{word} at Q{frac}")
    q = raw * 2.0**-frac
    return Q(name, q, q, frac, abs(q - value), raw=raw, word=word)


def choose_word(name: str, value: float, magnitude: float, budget: float, min_frac: int) -> Q:
    """Store ``value`` as int16 if that is precise enough, else as int32.

    ``magnitude`` bounds what the constant multiplies and ``budget`` is the error
    its quantisation may add to the product; ``min_frac`` is the smallest binary
    point the consuming shift allows.
    """
    f16 = frac_for(value, value, word=16, headroom_bits=1)
    if f16 >= min_frac:
        q16 = const(name, value, frac=f16, word=16)
        if q16.err * magnitude <= budget:
            return q16
    return const(name, value, frac=max(frac_for(value, value), min_frac))


def mul(name: str, a: Q, b: Q, frac: int) -> Q:
    """``a * b`` rounded to ``frac`` bits (C: ``dc_mul32(a, b, a.frac + b.frac - frac)``)."""
    shift = a.frac + b.frac - frac
    if not 0 <= shift <= 62:
        raise ValueError(f"{name}: shift {shift} out of range")
    cands = [a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi]
    rounding = 0.5 * 2.0**-frac if shift > 0 else 0.0
    err = a.maxabs * b.err + b.maxabs * a.err + a.err * b.err + rounding
    return Q(name, min(cands), max(cands), frac, err)


def shift_of(a: Q, b: Q, out: Q) -> int:
    """The right shift of ``dc_mul32`` for ``out = a * b``."""
    return a.frac + b.frac - out.frac


def add(name: str, *terms: Q) -> Q:
    """Sum of terms of the same binary point (C: chain of ``dc_add32``)."""
    fr = {t.frac for t in terms}
    if len(fr) != 1:
        raise ValueError(f"{name}: terms have different binary points {fr}")
    return Q(name, sum(t.lo for t in terms), sum(t.hi for t in terms), fr.pop(),
             sum(t.err for t in terms))


def clip(name: str, a: Q, lo: float, hi: float) -> Q:
    """``a`` clipped to ``[lo, hi]`` (clipping never increases the error)."""
    return Q(name, min(max(a.lo, lo), hi), max(min(a.hi, hi), lo), a.frac, a.err, note="clipped")


def requant(name: str, a: Q, frac: int) -> Q:
    """``a`` moved to another binary point (rounding if bits are dropped)."""
    rounding = 0.5 * 2.0**-frac if frac < a.frac else 0.0
    return Q(name, a.lo, a.hi, frac, a.err + rounding)


@dataclass
class Report:
    """The fixed-point report of one element: every intermediate and the output error bound."""

    element: str
    """Element name."""
    rows: list = field(default_factory=list)
    """Report rows, in computation order."""
    notes: list = field(default_factory=list)
    """Free-text remarks (contraction of recurrences, table resolutions, ...)."""

    def add(self, *qs: Q) -> None:
        """Record quantities."""
        for q in qs:
            self.rows.append(q.report())

    def to_dict(self, output_error_phys: float, output_range: tuple[float, float],
                bound_kind: str = "all_steps") -> dict:
        """JSON form; ``bound_kind`` is ``all_steps`` (holds for ever) or ``one_step`` (from an exact state)."""
        span = output_range[1] - output_range[0]
        return {"element": self.element, "intermediates": self.rows, "notes": self.notes,
                "bound_kind": bound_kind,
                "worst_case_output_error": output_error_phys,
                "worst_case_output_error_percent_of_range": 100.0 * output_error_phys / span,
                "all_saturation_proven_impossible": all(not r["saturation_possible"] for r in self.rows)}
