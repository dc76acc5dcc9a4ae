# Fixed-point design and bit-exact model of PI controllers with anti-windup.
"""PI loop in physical Q units.

The control error ``e = sp - meas`` is formed in Q``F_E`` from both raw inputs
(each converted to physical units first, so set-point and measurement may
have different raw scalings); the integrator and the command are in the
output's physical units, Q``F_U``. The integrator is clamped to the output
range, so its state is bounded by construction.
"""

from __future__ import annotations

import numpy as np

from . import intmodel as im
from .design import Calibration, Design, StateField
from .fixpt import Q, Report, add, const, frac_for, mul
from .ports import input_conversion, output_conversion


def design(ctrl) -> Design:
    """Fixed-point design of a :class:`~dyncal_gen.controllers.PIController`."""
    sp, meas = ctrl.inputs
    out = ctrl.output
    e_lo, e_hi = sp.lo - meas.hi, sp.hi - meas.lo
    f_e = min(28, frac_for(e_lo, e_hi, headroom_bits=2))
    c_sp = input_conversion("sp", sp.signal, sp.lo, sp.hi, 1.0, 0.0, f_e)
    c_meas = input_conversion("meas", meas.signal, meas.lo, meas.hi, 1.0, 0.0, f_e)
    e = Q.value("e", e_lo, e_hi, f_e, c_sp.q.err + c_meas.q.err, note="control error")
    p_abs = abs(ctrl.kp) * max(abs(e_lo), abs(e_hi))
    u_abs = max(abs(out.lo), abs(out.hi))
    f_u = min(28, frac_for(-(p_abs + 2 * u_abs), p_abs + 2 * u_abs, headroom_bits=1))
    kp = const("kp", ctrl.kp)
    kp = const("kp", ctrl.kp, frac=max(kp.frac, f_u - f_e))
    kits = const("ki_ts", ctrl.ki * ctrl.sample_time_s)
    kits = const("ki_ts", ctrl.ki * ctrl.sample_time_s, frac=max(kits.frac, f_u - f_e))
    p = mul("p", e, kp, f_u)
    di = mul("di", e, kits, f_u)
    integ = Q.value("i", out.lo, out.hi, f_u, 0.0, note="integrator state, clamped")
    u = add("u", p, integ)
    rep = Report(ctrl.name)
    rep.add(c_sp.q, c_meas.q, e, kp, kits, p, di, integ, u)
    rep.notes.append("the integrator's rounding error can accumulate (at most "
                     f"{di.err:.3g} output units per step) until saturation resets it; the reported "
                     "bound covers the proportional path and one integration step")
    oc = output_conversion(out.signal, out.lo, out.hi, 1.0, 0.0, f_u, u_abs)
    report = rep.to_dict(p.err + di.err + oc.err, out.range, "one_step")
    lo_q, hi_q = int(round(out.lo * 2**f_u)), int(round(out.hi * 2**f_u))
    ctx = {"f_e": f_e, "f_u": f_u, "sp": c_sp, "meas": c_meas, "sh_p": f_e + kp.frac - f_u,
           "sh_i": f_e + kits.frac - f_u, "u_lo": lo_q, "u_hi": hi_q,
           "i0": int(round(ctrl.initial * 2**f_u)), "initial": ctrl.initial,
           "kp_sym": f"dyncal_{ctrl.name}_kp", "ki_sym": f"dyncal_{ctrl.name}_ki_ts",
           "kp": kp.raw, "ki": kits.raw, "output_signal": out.signal}
    calib = [Calibration(ctx["kp_sym"], "int32_t", (), kp.raw, f"proportional gain {ctrl.kp:g} (Q{kp.frac})",
                         "VALUE", 2.0**-kp.frac),
             Calibration(ctx["ki_sym"], "int32_t", (), kits.raw,
                         f"integral gain x period {ctrl.ki * ctrl.sample_time_s:g} (Q{kits.frac})", "VALUE",
                         2.0**-kits.frac)]
    fields = [StateField("int32_t", "integrator", 0, f"integrator, {out.signal} units, Q{f_u}")]

    def factory():
        return PIModel(ctx, oc)

    return Design(ctrl.name, ctrl.kind, ctrl, [c_sp, c_meas], oc, "c/pi.c.j2", ctx, fields, report,
                  calib, factory)


class PIModel:
    """Bit-exact model of the generated PI controller (lanes allowed)."""

    def __init__(self, ctx, oc):
        self.ctx, self.oc = ctx, oc
        self.init()

    def init(self) -> None:
        """Integrator back to its start value."""
        self.i = None
        self.observer = im.Observer()

    def step(self, raw: dict) -> np.ndarray:
        """Raw inputs -> raw output, exactly as the C computes it."""
        c = self.ctx
        e = im.sub32(c["sp"].model(raw[c["sp"].signal]), c["meas"].model(raw[c["meas"].signal]))
        if self.i is None:
            self.i = np.full(e.shape, c["i0"], np.int64)
        self.observer.see("e", e)
        p = im.mul32(e, c["kp"], c["sh_p"])
        di = im.mul32(e, c["ki"], c["sh_i"])
        cand = im.add32(self.i, di)
        down = np.maximum(cand, np.minimum(self.i, im.sub32(c["u_lo"], p)))
        up = np.minimum(cand, np.maximum(self.i, im.sub32(c["u_hi"], p)))
        i_new = np.where(di < 0, down, np.where(di > 0, up, cand))
        self.i = im.clip32(i_new, c["u_lo"], c["u_hi"])
        u_sum = im.add32(p, self.i)
        self.observer.see("u", u_sum)
        u = im.clip32(u_sum, c["u_lo"], c["u_hi"])
        return self.oc.model(u)
