# Fixed-point design and bit-exact model of recurrent polynomial (Volterra) controllers.
"""Polynomial controller in int32 Q arithmetic.

All regressors (normalised inputs, clipped fed-back output) share one binary
point ``F_R``; each coefficient has its own, chosen for precision; the terms
are summed in an accumulator of binary point ``F_A`` sized by interval analysis
of the whole sum. The accumulator is clipped to the normalised output range,
converted to the raw output and fed back (at ``F_R``) as the next ``y(t-1)``.

The recurrence's error bound: one step adds at most ``A`` (conversions, roundings,
coefficient quantisation) and amplifies the fed-back error by at most ``L``
(interval bound of |d y(t) / d y(t-1)|); if ``L < 1`` the error stays below
``A / (1 - L)`` for ever, which is the figure reported.
"""

from __future__ import annotations

import numpy as np

from . import intmodel as im
from .design import Calibration, Design, StateField
from .fixpt import Q, Report, add, choose_word, clip, const, frac_for, io_scaling, mul
from .ports import input_conversion, output_conversion


def _analyse(ctrl, convs, f_r: int, e_y: float):
    """Propagate intervals and errors through the polynomial with fed-back error ``e_y``."""
    out = ctrl.output
    ylo, yhi = sorted((out.normalise(out.lo), out.normalise(out.hi)))
    regs = []
    for r in ctrl.regressors:
        if r.signal == out.signal:
            regs.append(Q.value(f"{r.signal}_{r.lag}", ylo, yhi, f_r, e_y, note="fed-back output"))
        else:
            c = convs[r.signal].q
            regs.append(Q.value(f"{r.signal}_{r.lag}", c.lo, c.hi, f_r, c.err, note="input"))
    monos = []
    for k, t in enumerate(ctrl.terms):
        factors = [regs[i] for i, p in enumerate(t.powers) for _ in range(p)]
        m = factors[0] if factors else None
        for j, fac in enumerate(factors[1:]):
            m = mul(f"m{k}_{j}", m, fac, f_r)
        monos.append(m)
    return regs, monos, (ylo, yhi)


def design(ctrl) -> Design:
    """Fixed-point design of a :class:`~dyncal_gen.controllers.PolynomialController`."""
    out = ctrl.output
    # regressors: every normalised input and output value, with room for the monomials
    bounds = [max(abs(p.normalise(p.lo)), abs(p.normalise(p.hi))) for p in (*ctrl.inputs, out)]
    deg = max(sum(t.powers) for t in ctrl.terms)
    r_max = max(bounds)
    f_r = min(28, frac_for(-(r_max ** max(deg, 1)), r_max ** max(deg, 1)))
    convs = {p.signal: input_conversion(p.signal, p.signal, p.lo, p.hi, 1.0 / p.scale,
                                        -p.center / p.scale, f_r) for p in ctrl.inputs}
    regs, monos, (ylo, yhi) = _analyse(ctrl, convs, f_r, 0.0)
    # accumulator: interval sum of coefficient * monomial
    t_lo = [min(t.coefficient * m.lo, t.coefficient * m.hi) if m else t.coefficient
            for t, m in zip(ctrl.terms, monos)]
    t_hi = [max(t.coefficient * m.lo, t.coefficient * m.hi) if m else t.coefficient
            for t, m in zip(ctrl.terms, monos)]
    f_a = min(28, frac_for(min(sum(t_lo), ylo), max(sum(t_hi), yhi)))
    # word length per coefficient: int16 when its rounding costs under 1/16 of an output LSB
    # shared over all terms, int32 otherwise
    budget = io_scaling(out.signal).scale / out.scale / (16 * len(ctrl.terms))
    coefs = []
    for k, t in enumerate(ctrl.terms):
        if monos[k] is None:
            coefs.append(const(f"K{k}", t.coefficient, frac=f_a))
        else:
            coefs.append(choose_word(f"K{k}", t.coefficient, monos[k].maxabs, budget, f_a - f_r))

    def step_error(e_y: float):
        _, ms, _ = _analyse(ctrl, convs, f_r, e_y)
        terms = [mul(f"t{k}", m, c, f_a) if m else c for k, (m, c) in enumerate(zip(ms, coefs))]
        return add("acc", *terms), terms, ms

    acc0, terms, monos = step_error(0.0)
    a = acc0.err
    lipschitz = (step_error(1e-6)[0].err - a) / 1e-6
    rep = Report(ctrl.name)
    rep.add(*(c.q for c in convs.values()))
    rep.add(*[m for t, m in zip(ctrl.terms, monos) if sum(t.powers) >= 2], *coefs, *terms)
    if lipschitz < 1.0:
        e_ss = a / (1.0 - lipschitz)
        for _ in range(5):   # include the (tiny) quadratic part of the propagation
            e_ss = step_error(e_ss)[0].err
        rep.notes.append(f"recurrence contracts errors (|dy/dy_prev| <= {lipschitz:.4f}); "
                         f"steady worst-case normalised error {e_ss:.3g}")
    else:
        e_ss = a
        rep.notes.append(f"recurrence does not provably contract errors (|dy/dy_prev| bound "
                         f"{lipschitz:.3f} >= 1): the bound given holds for one step from an exact state "
                         "only; errors can accumulate over steps (bound_kind = one_step)")
    acc = add("acc", *terms)
    acc.err = e_ss
    y = clip("y", acc, ylo, yhi)
    oc = output_conversion(out.signal, out.lo, out.hi, out.scale, out.center, f_a, max(abs(ylo), abs(yhi)))
    rep.add(acc, y)
    out_err = e_ss * out.scale + oc.err
    report = rep.to_dict(out_err, out.range, "all_steps" if lipschitz < 1.0 else "one_step")

    depth = {p.signal: max([r.lag for r in ctrl.regressors if r.signal == p.signal], default=0)
             for p in (*ctrl.inputs, out)}
    y_lo_q, y_hi_q = int(round(ylo * 2**f_a)), int(round(yhi * 2**f_a))
    y0_q = int(round(out.normalise(ctrl.initial) * 2**f_r))
    term_ctx = []
    for k, (t, c) in enumerate(zip(ctrl.terms, coefs)):
        factors = [f"{ctrl.regressors[i].signal}_{ctrl.regressors[i].lag}"
                   for i, p in enumerate(t.powers) for _ in range(p)]
        label = " * ".join(factors) if factors else "1"
        term_ctx.append({"index": k, "factors": factors, "k": c.raw, "k_frac": c.frac, "word": c.word,
                         "coefficient": t.coefficient, "label": label,
                         "shift": (c.frac + f_r - f_a) if factors else 0})
    ctx = {"f_r": f_r, "f_a": f_a, "terms": term_ctx, "y_lo": y_lo_q, "y_hi": y_hi_q, "y0": y0_q,
           "depth": depth, "output_signal": out.signal, "initial_output": ctrl.initial,
           "regressors": [{"var": f"{r.signal}_{r.lag}", "signal": r.signal, "lag": r.lag}
                          for r in ctrl.regressors],
           "lipschitz": lipschitz}
    for t in term_ctx:
        t["sym"] = f"dyncal_{ctrl.name}_k{t['index']}"
    calib = [Calibration(t["sym"], f"int{t['word']}_t", (), t["k"],
                         f"{t['coefficient']:.6g} * {t['label']} (Q{t['k_frac']})", "VALUE",
                         2.0 ** -t["k_frac"]) for t in term_ctx]
    ctx["multiplies"] = any(len(t["factors"]) >= 2 for t in term_ctx)
    ctx["depth_max"] = max(depth.values())
    used = {f for t in term_ctx for f in t["factors"]}
    ctx["regressors"] = [r for r in ctx["regressors"] if r["var"] in used]
    fields = [StateField("uint8_t", "primed", 0, "0 until the first step has filled the histories")]
    for sig, d in depth.items():
        if d:
            what = "clipped output" if sig == out.signal else "normalised input"
            lags = f"{sig}(t-1)" if d == 1 else f"{sig}(t-1) .. {sig}(t-{d})"
            fields.append(StateField("int32_t", f"{sig}_hist", d, f"{lags}, {what}, Q{f_r}"))
    conv_list = [convs[p.signal] for p in ctrl.inputs]

    def factory():
        return PolynomialModel(ctrl, conv_list, oc, ctx)

    return Design(ctrl.name, ctrl.kind, ctrl, conv_list, oc, "c/polynomial.c.j2", ctx, fields,
                  report, calib, factory)


class PolynomialModel:
    """Bit-exact model of the generated polynomial controller (int64 numpy, lanes allowed)."""

    def __init__(self, ctrl, convs, oc, ctx):
        self.ctrl, self.convs, self.oc, self.ctx = ctrl, convs, oc, ctx
        self.init()

    def init(self) -> None:
        """Back to the un-primed state."""
        self.hist = None
        self.observer = im.Observer()

    def step(self, raw: dict) -> np.ndarray:
        """Raw inputs (uint16 values) -> raw output, exactly as the C computes it."""
        ctx = self.ctx
        f_r, f_a = ctx["f_r"], ctx["f_a"]
        now = {c.signal: c.model(raw[c.signal]) for c in self.convs}
        shape = np.broadcast(*now.values()).shape
        if self.hist is None:
            self.hist = {}
            for sig, d in ctx["depth"].items():
                fill = np.full(shape, ctx["y0"], dtype=np.int64) if sig == ctx["output_signal"] \
                    else np.broadcast_to(now[sig], shape)
                self.hist[sig] = [fill] * d
        vals = {}
        for r in ctx["regressors"]:
            vals[r["var"]] = now[r["signal"]] if r["lag"] == 0 else self.hist[r["signal"]][r["lag"] - 1]
        acc = np.zeros(shape, dtype=np.int64)
        for t in ctx["terms"]:
            if not t["factors"]:
                acc = im.add32(acc, t["k"])
                continue
            m = vals[t["factors"][0]]
            for fac in t["factors"][1:]:
                m = im.mul32(m, vals[fac], f_r)
            acc = im.add32(acc, im.mul32(m, t["k"], t["shift"]))
        self.observer.see("acc", acc)
        y = im.clip32(acc, ctx["y_lo"], ctx["y_hi"])
        for sig, d in ctx["depth"].items():
            if not d:
                continue
            newest = im.requant32(y, f_a, f_r) if sig == ctx["output_signal"] else now[sig]
            self.hist[sig] = [np.broadcast_to(newest, shape)] + self.hist[sig][:-1]
        return self.oc.model(y)
