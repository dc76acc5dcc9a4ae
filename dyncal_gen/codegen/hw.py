# Fixed-point design and bit-exact model of Hammerstein-Wiener controllers.
"""Hammerstein-Wiener controller in int32 Q arithmetic.

* sigmoid units: argument ``w*x + b`` in Q24, clipped to +-8, then a 129-point
  Q15 table of the logistic function (step 1/8) interpolated linearly to Q30;
* linear blocks: the difference equation with every product rounded to the
  block's binary point and saturating sums; the range of ``z`` comes from the
  block's impulse response (its sum of positive and negative parts), the error
  from the L1 norms of ``B/F`` (input error) and ``1/F`` (rounding per step);
* output: piecewise-linear with per-segment slopes (no division at run time).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from ..errors import UserInputError
from ..controllers.hammerstein import SIGMOID_SPAN, sigmoid
from . import intmodel as im
from .design import Calibration, Design, StateField
from .fixpt import Q, Report, clip, const, frac_for, io_scaling
from .ports import input_conversion, output_conversion

F_S = 24
"""Binary point of sigmoid arguments."""
SIG_POINTS = 129
"""Sigmoid table size: -8 .. 8 in steps of 1/8."""
SIG_TABLE = np.round(sigmoid(np.linspace(-SIGMOID_SPAN, SIGMOID_SPAN, SIG_POINTS)) * 32768).astype(np.int64)
SIG_TABLE = np.minimum(SIG_TABLE, 32767)


def sigmoid_q30(s_q24) -> np.ndarray:
    """Bit-exact table sigmoid: Q24 argument (already clipped to +-8) -> Q30 value."""
    pos = im.i64(s_q24) + (8 << F_S)
    idx = pos >> 21
    frac = (pos >> 6) & 0x7FFF
    last = idx >= SIG_POINTS - 1
    idx = np.where(last, SIG_POINTS - 2, idx)
    frac = np.where(last, 32768, frac)
    return SIG_TABLE[idx] * (32768 - frac) + SIG_TABLE[idx + 1] * frac


def _sigmoid_error() -> float:
    s = np.linspace(-SIGMOID_SPAN, SIGMOID_SPAN, 2**18 + 1)
    got = sigmoid_q30(np.round(s * 2**F_S).astype(np.int64)) * 2.0**-30
    # plus the argument's truncation to the table's fraction (2^-18 in s) times max slope 1/4
    return float(np.max(np.abs(got - sigmoid(s)))) + 0.25 * 2.0**-18


def _impulse(b, f, nk, n=4000) -> np.ndarray:
    imp = np.zeros(n)
    imp[0] = 1.0
    return lfilter(np.concatenate([np.zeros(nk), b]), np.concatenate([[1.0], f]), imp)


def _pick_word(values: np.ndarray, sensitivity: np.ndarray, budget: float) -> tuple[int, np.ndarray, int]:
    """Binary point, stored integers and word length (16 or 32) of a weight array.

    int16 is chosen when ``sum(|rounding error| * sensitivity) <= budget``.
    """
    m = float(np.max(np.abs(values), initial=1e-3))
    f16 = frac_for(-m, m, word=16)
    q16 = np.round(values * 2.0**f16).astype(np.int64)
    if len(values) and float(np.sum(np.abs(q16 * 2.0**-f16 - values) * sensitivity)) <= budget:
        return f16, q16, 16
    f32 = frac_for(-m, m)
    return f32, np.round(values * 2.0**f32).astype(np.int64), 32


def design(ctrl) -> Design:
    """Fixed-point design of a :class:`~dyncal_gen.controllers.HammersteinWienerController`."""
    out = ctrl.output
    rep = Report(ctrl.name)
    sig_err = _sigmoid_error()
    rep.notes.append(f"sigmoid: {SIG_POINTS}-point Q15 table on [-8, 8], worst-case error {sig_err:.2e}")
    ins = []
    # word length of the weight arrays: int16 when its rounding, carried through the linear block
    # and the output map, costs under 1/32 of an output LSB per array, else int32
    max_slope_pwl = float(np.max(np.abs(np.diff(ctrl.pwl_values) / np.diff(ctrl.pwl_breakpoints))))
    lsb_n = io_scaling(out.signal).scale / out.scale
    for i, (port, nl, lb) in enumerate(zip(ctrl.inputs, ctrl.input_nonlinearity, ctrl.linear_block)):
        h = _impulse(lb.b, lb.f, lb.nk)
        budget = lsb_n / (32 * len(ctrl.inputs) * max(float(np.sum(np.abs(h))) * max_slope_pwl, 1e-9))
        lo_n, hi_n = sorted((port.normalise(port.lo), port.normalise(port.hi)))
        f_x = min(28, frac_for(lo_n, hi_n))
        conv = input_conversion(f"x{i}", port.signal, port.lo, port.hi, 1.0 / port.scale,
                                -port.center / port.scale, f_x)
        x = conv.q
        w = np.asarray(nl.weights)
        span = np.abs(w) * max(abs(x.lo), abs(x.hi)) + np.abs(np.asarray(nl.biases))
        if np.any(span >= 120.0):
            raise UserInputError(f"sigmoid argument |w*x + b| reaches {float(np.max(span)):.4g}; the "
                                 "fixed-point argument (Q24) holds |w*x + b| < 120",
                                 source=ctrl.name, field=f"input_nonlinearity[{i}]")
        a = np.asarray(nl.output_weights)
        xmax = max(abs(x.lo), abs(x.hi))
        fw, wq, w_word = _pick_word(w, 0.25 * np.abs(a) * xmax, budget)
        bq = np.round(np.asarray(nl.biases) * 2.0**F_S).astype(np.int64)
        bq = np.clip(bq, -(2**31), 2**31 - 1)
        fa, aq, a_word = _pick_word(a, np.ones_like(a), budget)
        # v interval and error
        v_lo = nl.offset + min(nl.linear * x.lo, nl.linear * x.hi)
        v_hi = nl.offset + max(nl.linear * x.lo, nl.linear * x.hi)
        v_err = abs(nl.linear) * x.err
        for wk, bk, ak, wqk, aqk in zip(w, nl.biases, a, wq, aq):
            s_lo, s_hi = sorted((wk * x.lo + bk, wk * x.hi + bk))
            sg = sorted((float(sigmoid(s_lo)), float(sigmoid(s_hi))))
            v_lo += min(ak * sg[0], ak * sg[1])
            v_hi += max(ak * sg[0], ak * sg[1])
            s_err = abs(wk) * x.err + abs(wqk * 2.0**-fw - wk) + 2.0**-F_S
            v_err += abs(ak) * (sig_err + 0.25 * s_err) + abs(aqk * 2.0**-fa - ak)
        f_v = min(28, frac_for(v_lo, v_hi, headroom_bits=2))
        off = const(f"off{i}", nl.offset, f_v)
        lin = const(f"lin{i}", nl.linear)
        v_err += off.err + lin.err + (len(w) + 1) * 0.5 * 2.0**-f_v
        v = Q.value(f"v{i}", v_lo, v_hi, f_v, v_err, note="sigmoid network output")
        g = _impulse([1.0], lb.f, 0)
        # the block starts from rest: past inputs are 0 until the history fills, so the
        # interval of the inputs it sums is v's interval widened to contain 0
        v_lo0, v_hi0 = min(v.lo, 0.0), max(v.hi, 0.0)
        z_lo = float(np.sum(np.minimum(h * v_lo0, h * v_hi0)))
        z_hi = float(np.sum(np.maximum(h * v_lo0, h * v_hi0)))
        ins.append(dict(port=port, conv=conv, nl=nl, lb=lb, fw=fw, wq=wq, bq=bq, fa=fa, aq=aq,
                        w_word=w_word, a_word=a_word, off=off, lin=lin, v=v, h=h, g=g, z=(z_lo, z_hi)))
        rep.add(x)
        for key, arr, q, fr, word in (("w", w, wq, fw, w_word), ("a", a, aq, fa, a_word)):
            if len(arr):
                rep.add(Q(f"{key}{i}", float(arr.min()), float(arr.max()), fr,
                          float(np.max(np.abs(q * 2.0**-fr - arr))), word=word, note="weight array"))
        rep.add(v)
    zmax = max(max(abs(d["z"][0]), abs(d["z"][1])) for d in ins)
    f_z = min(28, frac_for(-zmax * 1.25 * len(ins), zmax * 1.25 * len(ins), headroom_bits=2))
    x_lo = x_hi = x_err = 0.0
    for i, d in enumerate(ins):
        lb = d["lb"]
        fb = frac_for(-max(abs(c) for c in lb.b), max(abs(c) for c in lb.b))
        ff = frac_for(-max([abs(c) for c in lb.f], default=1.0), max([abs(c) for c in lb.f], default=1.0))
        bq = np.round(np.asarray(lb.b) * 2.0**fb).astype(np.int64)
        fq = np.round(np.asarray(lb.f) * 2.0**ff).astype(np.int64)
        z_abs = max(abs(d["z"][0]), abs(d["z"][1]))
        step_err = (len(lb.b) + len(lb.f)) * 0.5 * 2.0**-f_z \
            + float(np.sum(np.abs(bq * 2.0**-fb - lb.b))) * d["v"].maxabs \
            + float(np.sum(np.abs(fq * 2.0**-ff - lb.f))) * z_abs
        z_err = float(np.sum(np.abs(d["h"]))) * d["v"].err + float(np.sum(np.abs(d["g"]))) * step_err
        z = Q.value(f"z{i}", d["z"][0] - z_err, d["z"][1] + z_err, f_z, z_err, note="linear block output")
        d.update(fb=fb, ff=ff, bq_lin=bq, fq_lin=fq, zq=z)
        rep.add(z)
        x_lo, x_hi, x_err = x_lo + z.lo, x_hi + z.hi, x_err + z_err
    xs = Q.value("x", x_lo, x_hi, f_z, x_err, note="sum of the linear blocks")
    bps = np.asarray(ctrl.pwl_breakpoints)
    vals = np.asarray(ctrl.pwl_values)
    slopes = np.diff(vals) / np.diff(bps)
    f_y = min(28, frac_for(float(vals.min()), float(vals.max()), headroom_bits=2))
    ylo, yhi = sorted((out.normalise(out.lo), out.normalise(out.hi)))
    f_y = min(f_y, frac_for(ylo, yhi, headroom_bits=2))
    fs = frac_for(-float(np.max(np.abs(slopes))), float(np.max(np.abs(slopes))))
    fs = max(fs, f_y - f_z)
    bp_q = np.clip(np.round(bps * 2.0**f_z), -(2**31) + 1, 2**31 - 1).astype(np.int64)
    v_q = np.round(vals * 2.0**f_y).astype(np.int64)
    s_q = np.round(slopes * 2.0**fs).astype(np.int64)
    max_slope = float(np.max(np.abs(slopes)))
    y_err = max_slope * (x_err + 0.5 * 2.0**-f_z) + 0.5 * 2.0**-f_y + 0.5 * 2.0**-f_y \
        + float(np.max(np.abs(s_q * 2.0**-fs - slopes))) * float(np.max(np.diff(bps))) + 2.0**-f_y
    y = clip("y", Q.value("y", float(vals.min()), float(vals.max()), f_y, y_err), ylo, yhi)
    rep.add(xs, y)
    oc = output_conversion(out.signal, out.lo, out.hi, out.scale, out.center, f_y, max(abs(ylo), abs(yhi)))
    report = rep.to_dict(y_err * out.scale + oc.err, out.range)

    n = ctrl.name
    calib, fields, inputs_ctx = [], [], []
    for i, d in enumerate(ins):
        lb, sig = d["lb"], d["port"].signal
        hist = lb.nk + len(lb.b) - 1
        taps = [{"coef": int(c), "src": "v" if lb.nk + j == 0 else f"s->v{i}_hist[{lb.nk + j - 1}]"}
                for j, c in enumerate(d["bq_lin"])]
        inputs_ctx.append({"i": i, "signal": sig, "conv": d["conv"], "n_units": len(d["wq"]),
                           "fw": d["fw"], "fa": d["fa"], "f_x": d["conv"].q.frac, "f_v": d["v"].frac,
                           "off": d["off"].raw, "lin": d["lin"].raw, "lin_frac": d["lin"].frac,
                           "sh_w": d["conv"].q.frac + d["fw"] - F_S,
                           "sh_a": 30 + d["fa"] - d["v"].frac,
                           "sh_lin": d["conv"].q.frac + d["lin"].frac - d["v"].frac,
                           "fb": d["fb"], "ff": d["ff"], "taps": taps, "f": [int(c) for c in d["fq_lin"]],
                           "sh_b": d["fb"] + d["v"].frac - f_z, "sh_f": d["ff"],
                           "hist": hist, "nf": len(lb.f), "nk": lb.nk})
        for key, arr, fr, what, word in (("w", d["wq"], d["fw"], "sigmoid input weights", d["w_word"]),
                                         ("b", d["bq"], F_S, "sigmoid biases", 32),
                                         ("a", d["aq"], d["fa"], "sigmoid output weights", d["a_word"])):
            if len(arr):
                calib.append(Calibration(f"dyncal_{n}_{key}{i}", f"int{word}_t", (len(arr),),
                                         [int(v) for v in arr], f"{what} of {sig} (Q{fr})", "VAL_BLK",
                                         2.0**-fr))
        calib.append(Calibration(f"dyncal_{n}_nb{i}", "int32_t", (len(taps),), [t["coef"] for t in taps],
                                 f"B(q) of the {sig} linear block (Q{d['fb']})", "VAL_BLK", 2.0**-d["fb"]))
        if lb.f:
            calib.append(Calibration(f"dyncal_{n}_nf{i}", "int32_t", (len(lb.f),),
                                     [int(c) for c in d["fq_lin"]],
                                     f"F(q) of the {sig} linear block without the leading 1 (Q{d['ff']})",
                                     "VAL_BLK", 2.0**-d["ff"]))
        if hist:
            fields.append(StateField("int32_t", f"v{i}_hist", hist,
                                     f"sigmoid network output of {sig}, v(t-1) .. v(t-{hist}), Q{d['v'].frac}"))
        if lb.f:
            fields.append(StateField("int32_t", f"z{i}_hist", len(lb.f),
                                     f"linear block output of {sig}, z(t-1) .. z(t-{len(lb.f)}), Q{f_z}"))
    calib.append(Calibration(f"dyncal_{n}_pwl_x", "int32_t", (len(bp_q),), [int(v) for v in bp_q],
                             f"output nonlinearity breakpoints (Q{f_z})", "AXIS_PTS", 2.0**-f_z))
    calib.append(Calibration(f"dyncal_{n}_pwl_y", "int32_t", (len(v_q),), [int(v) for v in v_q],
                             f"output nonlinearity values, normalised (Q{f_y})", "CURVE", 2.0**-f_y,
                             axes=({"signal": None, "ref": f"dyncal_{n}_pwl_x"},)))
    calib.append(Calibration(f"dyncal_{n}_pwl_slope", "int32_t", (len(s_q),), [int(v) for v in s_q],
                             f"output nonlinearity slopes (Q{fs})", "VAL_BLK", 2.0**-fs))
    ctx = {"inputs_hw": inputs_ctx, "f_z": f_z, "f_y": f_y, "fs": fs, "n_pwl": len(bp_q),
           "sh_pwl": f_z + fs - f_y, "y_lo": int(round(ylo * 2**f_y)), "y_hi": int(round(yhi * 2**f_y)),
           "sig_table": [int(v) for v in SIG_TABLE], "output_signal": out.signal,
           "pwl_x": [int(v) for v in bp_q], "pwl_y": [int(v) for v in v_q], "pwl_s": [int(v) for v in s_q],
           "calib_prefix": f"dyncal_{n}"}
    for d, c in zip(ins, inputs_ctx):
        c.update(wq=[int(v) for v in d["wq"]], bq=[int(v) for v in d["bq"]], aq=[int(v) for v in d["aq"]])
    convs = [d["conv"] for d in ins]

    def factory():
        return HammersteinWienerModel(ctx, oc)

    return Design(n, ctrl.kind, ctrl, convs, oc, "c/hammerstein_wiener.c.j2", ctx, fields, report,
                  calib, factory)


class HammersteinWienerModel:
    """Bit-exact model of the generated Hammerstein-Wiener controller (lanes allowed)."""

    def __init__(self, ctx, oc):
        self.ctx, self.oc = ctx, oc
        self.init()

    def init(self) -> None:
        """Linear blocks at rest."""
        self.vh = None
        self.zh = None
        self.observer = im.Observer()

    def step(self, raw: dict) -> np.ndarray:
        """Raw inputs -> raw output, exactly as the C computes it."""
        ctx = self.ctx
        xs = [c["conv"].model(raw[c["signal"]]) for c in ctx["inputs_hw"]]
        shape = np.broadcast(*xs).shape
        if self.vh is None:
            self.vh = [[np.zeros(shape, np.int64)] * c["hist"] for c in ctx["inputs_hw"]]
            self.zh = [[np.zeros(shape, np.int64)] * c["nf"] for c in ctx["inputs_hw"]]
        total = np.zeros(shape, np.int64)
        smax = 8 << F_S
        for c, x in zip(ctx["inputs_hw"], xs):
            i = c["i"]
            v = im.add32(np.full(shape, c["off"], np.int64), im.mul32(x, c["lin"], c["sh_lin"]))
            if c["wq"]:
                # every unit at once (rows), then the C's sequential saturating sum over units
                wq, bq, aq = (np.asarray(c[k], np.int64).reshape((-1,) + (1,) * x.ndim)
                              for k in ("wq", "bq", "aq"))
                s = im.clip32(im.add32(im.mul32(x[None], wq, c["sh_w"]), bq), -smax, smax)
                terms = im.mul32(sigmoid_q30(s), aq, c["sh_a"])
                for t in terms:
                    v = im.add32(v, t)
            self.observer.see(f"v{i}", v)
            hist = [v] + self.vh[i]          # hist[d] = v(t - d)
            z = np.zeros(shape, np.int64)
            for j, t in enumerate(c["taps"]):
                z = im.add32(z, im.mul32(hist[c["nk"] + j], t["coef"], c["sh_b"]))
            for j, fc in enumerate(c["f"]):
                z = im.sub32(z, im.mul32(self.zh[i][j], fc, c["sh_f"]))
            self.vh[i] = hist[:c["hist"]]
            self.zh[i] = ([z] + self.zh[i])[:c["nf"]]
            self.observer.see(f"z{i}", z)
            total = im.add32(total, z)
        bx, by, bs = ctx["pwl_x"], ctx["pwl_y"], ctx["pwl_s"]
        self.observer.see("x", total)
        xq = im.clip32(total, bx[0], bx[-1])
        k = np.zeros(shape, np.int64)
        for j in range(1, len(bx) - 1):
            k = np.where(xq >= bx[j], j, k)
        bx_a, by_a, bs_a = (np.asarray(a, np.int64) for a in (bx, by, bs))
        y = im.add32(by_a[k], im.mul32(im.sub32(xq, bx_a[k]), bs_a[k], ctx["sh_pwl"]))
        y = im.clip32(y, ctx["y_lo"], ctx["y_hi"])
        return self.oc.model(y)
