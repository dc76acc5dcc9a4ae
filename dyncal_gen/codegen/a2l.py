# The ASAP2 (A2L) description of a generated ECU image: characteristics, axes, measurements.
"""A2L for a set of element designs.

* one COMPU_METHOD per signal scaling (``LINEAR``, ``phys = a * raw + b`` with
  the same ``a = 2**-frac`` and ``b = offset`` as the C and the DBC) and one per
  Q format used by controller constants;
* every :class:`~dyncal_gen.codegen.design.Calibration` as a CHARACTERISTIC
  (VALUE, VAL_BLK, CURVE, MAP) or AXIS_PTS, with ``SYMBOL_LINK`` to its C
  symbol; maps use COM_AXIS (stored breakpoints) or FIX_AXIS (even spacing);
* the ECU inputs and outputs as MEASUREMENTs of ``dyncal_ecu_meas_in/out``.

Addresses are written as 0: they are filled from the linker map by the usual
post-build address update, the SYMBOL_LINKs name what to look up.
"""

from __future__ import annotations

import math

from templates import render

from ..signals import SIGNALS
from .fixpt import io_scaling
from .names import check_symbol

_DTYPES = {"uint16_t": ("UWORD", 2), "int16_t": ("SWORD", 2), "int32_t": ("SLONG", 4)}


def _num(v: float) -> str:
    return repr(float(v))


def signal_compu(signal: str) -> dict:
    """COMPU_METHOD of a signal's raw scaling."""
    io = io_scaling(signal)
    return {"name": f"CM_{signal}", "comment": f"{signal} raw scaling", "unit": SIGNALS[signal].unit,
            "a": _num(io.scale), "b": _num(io.offset)}


def _q_compu(factor: float, unit: str = "-") -> dict:
    frac = round(-math.log2(factor))
    return {"name": f"CM_Q{frac}", "comment": f"Q{frac} fixed point", "unit": unit,
            "a": _num(factor), "b": "0"}


def render_a2l(module: str, designs: list, measurements: dict, banner: str) -> str:
    """A2L text for ``designs``; ``measurements`` maps ``"in"/"out"`` to signal lists of the ECU wrapper."""
    compus, layouts, chars, axis_pts = {}, {}, [], []
    for d in designs:
        for c in d.calibration:
            check_symbol(c.symbol)
            dtype, size = _DTYPES[c.ctype]
            sig = None
            if c.a2l_kind in ("CURVE", "MAP") and d.kind == "lookup":
                sig = d.element.output.signal
            elif c.a2l_kind == "AXIS_PTS" and d.kind == "lookup":
                sig = c.axis_names[0]
            cm = signal_compu(sig) if sig else _q_compu(c.factor)
            compus[cm["name"]] = cm
            flat = c.values if not c.shape else (
                [v for row in c.values for v in row] if len(c.shape) == 2 else c.values)
            flat = flat if isinstance(flat, list) else [flat]
            lo = min(flat) * c.factor + c.offset
            hi = max(flat) * c.factor + c.offset
            if sig:
                lo, hi = min(lo, SIGNALS[sig].minimum), max(hi, SIGNALS[sig].maximum)
            lo, hi = min(lo, hi), max(lo, hi)
            entry = {"name": c.symbol, "comment": c.comment, "kind": c.a2l_kind, "compu": cm["name"],
                     "lo": _num(lo), "hi": _num(hi), "shape": list(c.shape), "symbol": c.symbol}
            if c.a2l_kind == "AXIS_PTS":
                rl = f"RL_AXIS_{dtype}"
                layouts[rl] = {"name": rl, "kind": "axis", "dtype": dtype}
                entry.update(layout=rl, count=c.shape[0],
                             input=c.axis_names[0] if c.axis_names and c.axis_names[0] else "NO_INPUT_QUANTITY")
                axis_pts.append(entry)
                continue
            rl = f"RL_VALUES_{dtype}"
            layouts[rl] = {"name": rl, "kind": "values", "dtype": dtype}
            entry["layout"] = rl
            if c.a2l_kind == "VAL_BLK":
                entry["count"] = c.shape[0]
            axes = []
            for k, ax in enumerate(c.axes):
                ax_sig = ax.get("signal")
                acm = signal_compu(ax_sig) if ax_sig else _q_compu(
                    next(x.factor for x in d.calibration if x.symbol == ax["ref"]))
                compus[acm["name"]] = acm
                a_lo = SIGNALS[ax_sig].minimum if ax_sig else -1e6
                a_hi = SIGNALS[ax_sig].maximum if ax_sig else 1e6
                axes.append({"input": ax_sig or "NO_INPUT_QUANTITY", "compu": acm["name"],
                             "count": c.shape[k], "lo": _num(a_lo), "hi": _num(a_hi),
                             "ref": ax.get("ref"), "fix": ax.get("fix")})
            entry["axes"] = axes
            chars.append(entry)
    meas = []
    for direction, sigs in measurements.items():
        for k, s in enumerate(sigs):
            cm = signal_compu(s)
            compus[cm["name"]] = cm
            meas.append({"name": s if direction == "in" else f"{s}_cmd", "comment": SIGNALS[s].description,
                         "compu": cm["name"], "lo": _num(SIGNALS[s].minimum), "hi": _num(SIGNALS[s].maximum),
                         "symbol": f"dyncal_ecu_meas_{direction}", "offset": 2 * k})
    return render("a2l/ecu.a2l.j2", banner=banner, module=module, compus=sorted(compus.values(),
                  key=lambda c: c["name"]), layouts=sorted(layouts.values(), key=lambda r: r["name"]),
                  characteristics=chars, axis_pts=axis_pts, measurements=meas)
