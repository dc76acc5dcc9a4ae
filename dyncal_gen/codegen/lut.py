# Fixed-point design and bit-exact model of 1-D curves and 2-D maps (prelookup + interpolation).
"""Look-up tables on raw integers.

Breakpoints and values are stored in the raw units of their signals (uint16),
so the A2L shows them with the same COMPU_METHOD as the signal itself. A
prelookup gives a segment index and a Q15 fraction: for explicit breakpoints by
walking up the axis and one unsigned division, for evenly spaced ones by an
affine conversion of the raw input to "position in steps". Interpolation is a
convex combination of table values formed in int64, so it cannot leave the
table's value range, and one rounding shift gives the raw output.
"""

from __future__ import annotations

import numpy as np

from ..errors import UserInputError
from . import intmodel as im
from .design import Calibration, Design, StateField
from .fixpt import Q, Report, io_scaling
from .ports import input_conversion, output_conversion


def design(lut) -> Design:
    """Fixed-point design of a :class:`~dyncal_gen.controllers.LookupMap`."""
    out = lut.output
    oio = io_scaling(out.signal)
    from ..signals import SIGNALS
    rep = Report(lut.name)
    axes = []
    calib = []
    frac_err = []
    for k, (port, axis) in enumerate(zip(lut.inputs, lut.axes)):
        io = io_scaling(port.signal)
        rlo, rhi = io.raw_range(port.lo, port.hi)
        bps = np.asarray(axis.breakpoints)
        n = len(bps)
        ax = {"signal": port.signal, "n": n, "raw_lo": rlo, "raw_hi": rhi, "even": axis.even}
        if axis.even:
            step = (bps[-1] - bps[0]) / (n - 1)
            conv = input_conversion(f"{port.signal}_pos", port.signal, port.lo, port.hi, 1.0 / step,
                                    -bps[0] / step, frac=15)
            ax.update(m=conv.m, c=conv.c, sh=conv.sh, conv=conv)
            rep.add(conv.q)
            frac_err.append(conv.q.err + 2.0**-15)
            ax["fix"] = [io.raw_of(b) for b in bps]
        else:
            raw_bps = [io.raw_of(b) for b in bps]
            if any(b2 <= b1 for b1, b2 in zip(raw_bps, raw_bps[1:])):
                raise UserInputError(f"breakpoints closer than the raw resolution of {port.signal} "
                                     f"({io.scale:g} {SIGNALS[port.signal].unit}) collapse",
                                     source=lut.name, field=f"axes[{k}]")
            sym = f"dyncal_{lut.name}_bp_{port.signal}"
            ax.update(bps=raw_bps, sym=sym)
            calib.append(Calibration(sym, "uint16_t", (n,), raw_bps,
                                     f"breakpoints of {port.signal}, raw", "AXIS_PTS", io.scale,
                                     io.offset, SIGNALS[port.signal].unit, axis_names=(port.signal,)))
            min_gap = float(np.min(np.diff(bps)))
            frac_err.append(2.0**-15 + io.scale / min_gap)
        axes.append(ax)
    vals = np.asarray(lut.values, dtype=np.float64)
    raw_vals = np.vectorize(oio.raw_of)(vals).astype(np.int64)
    rlo, rhi = io_scaling(out.signal).raw_range(out.lo, out.hi)
    # worst-case error: stored values (half an LSB), the fraction errors times the largest step
    # between neighbouring values along each axis, and the final rounding (half an LSB)
    steps = [float(np.max(np.abs(np.diff(vals, axis=a)), initial=0.0)) for a in range(vals.ndim)]
    err = oio.scale + sum(s * e for s, e in zip(steps, frac_err))
    rep.add(Q("values", float(vals.min()), float(vals.max()), oio.frac, 0.5 * oio.scale, word=16,
              note=f"uint16 raw {out.signal}"))
    rep.notes.append("interpolation is a convex combination of stored values formed in int64: "
                     "no intermediate can overflow")
    report = rep.to_dict(err, out.range)
    sym = f"dyncal_{lut.name}_values"
    ax_desc = tuple({"signal": a["signal"], "ref": a["sym"]} if not a["even"]
                    else {"signal": a["signal"], "fix": a["fix"]} for a in axes)
    calib.append(Calibration(sym, "uint16_t", raw_vals.shape, raw_vals.tolist(),
                             f"{out.signal} table, raw", "CURVE" if vals.ndim == 1 else "MAP",
                             oio.scale, oio.offset, SIGNALS[out.signal].unit, ax_desc,
                             tuple(a["signal"] for a in axes)))
    ctx = {"axes": axes, "values_sym": sym, "out_lo": rlo, "out_hi": rhi,
           "output_signal": out.signal}
    oc = output_conversion(out.signal, out.lo, out.hi, 1.0, 0.0, 0, 1.0)
    convs = [input_conversion(p.signal, p.signal, p.lo, p.hi, 1.0, 0.0, 0) for p in lut.inputs]

    def factory():
        return LookupModel(axes, raw_vals, rlo, rhi)

    return Design(lut.name, lut.kind, lut, convs, oc, "c/lookup.c.j2", ctx, [], report, calib, factory)


class LookupModel:
    """Bit-exact model of the generated look-up (stateless)."""

    def __init__(self, axes, raw_vals, out_lo, out_hi):
        self.axes, self.vals, self.lo, self.hi = axes, raw_vals, out_lo, out_hi

    def init(self) -> None:
        """Nothing to reset (the interpolation is convex: nothing to observe)."""
        self.observer = im.Observer()

    def step(self, raw: dict) -> np.ndarray:
        """Raw inputs -> raw output, exactly as the C computes it."""
        pre = []
        for a in self.axes:
            x = im.clip32(raw[a["signal"]], a["raw_lo"], a["raw_hi"])
            if a["even"]:
                pre.append(im.prelookup_even(im.from_raw(x, a["m"], a["c"], a["sh"]), a["n"]))
            else:
                pre.append(im.prelookup_explicit(x, np.asarray(a["bps"])))
        v = self.vals
        if len(pre) == 1:
            (i, f), = pre
            return im.raw_from_num(im.lerp_q15(v[i], v[i + 1], f), 15, self.lo, self.hi)
        (i, fx), (j, fy) = pre
        r0 = im.lerp_q15(v[i, j], v[i, j + 1], fy)
        r1 = im.lerp_q15(v[i + 1, j], v[i + 1, j + 1], fy)
        return im.raw_from_num(im.lerp_q15(r0, r1, fx), 30, self.lo, self.hi)
