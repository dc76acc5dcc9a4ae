# Hammerstein-Wiener feedforward controllers (thesis table 6.2): JSON format and float reference.
"""Hammerstein-Wiener controllers: sigmoid input networks, linear blocks, PWL output.

For each input ``i`` (normalised, clipped to its range)::

    v_i(t) = offset_i + linear_i * x_i(t) + sum_k a_ik * sigmoid(w_ik * x_i(t) + b_ik)
    z_i(t) = sum_{j=0}^{nb-1} B_ij * v_i(t - nk_i - j) - sum_{j=1}^{nf} F_ij * z_i(t - j)

with ``sigmoid(s) = 1 / (1 + exp(-s))``; then ``x(t) = sum_i z_i(t)`` goes
through a piecewise-linear output map (``breakpoints`` ascending in ``x``,
``values`` in normalised output units, flat beyond the ends), and the result is
denormalised and clipped to the output range. File format
(``kind = "hammerstein_wiener"``)::

    {..., "inputs": [PORT, ...], "output": PORT,
     "input_nonlinearity": [{"weights": [..n], "biases": [..n], "output_weights": [..n],
                             "linear": 0.0, "offset": 0.0}, ...one per input],
     "linear_block": [{"b": [..nb], "f": [..nf], "nk": 1}, ...one per input],
     "output_nonlinearity": {"breakpoints": [...], "values": [...]}}

``f`` holds F(q) = 1 + f1 q^-1 + ... + f_nf q^-nf without the leading 1; the
loader refuses an unstable F (a pole on or outside the unit circle). The
linear blocks start from rest (zero history).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .common import Checker, Port, header, read_header, read_port

KIND = "hammerstein_wiener"
MAX_UNITS = 32
MAX_ORDER = 4
SIGMOID_SPAN = 8.0
"""Sigmoid arguments are clipped to +-SIGMOID_SPAN in both the float reference and the C
(sigmoid(8) = 0.99966), so the fixed-point table covers the whole domain the reference uses."""


@dataclass(frozen=True)
class InputNonlinearity:
    """Sigmoid network on one normalised input."""

    weights: tuple[float, ...]
    """Input weight of each sigmoid unit."""
    biases: tuple[float, ...]
    """Bias of each unit (added before the sigmoid)."""
    output_weights: tuple[float, ...]
    """Weight of each unit's output in the sum."""
    linear: float = 0.0
    """Linear pass-through coefficient."""
    offset: float = 0.0
    """Constant added to the sum."""


@dataclass(frozen=True)
class LinearBlock:
    """B(q)/F(q) with input delay nk."""

    b: tuple[float, ...]
    """Numerator coefficients B_0..B_{nb-1}."""
    f: tuple[float, ...]
    """Denominator F_1..F_nf (F_0 = 1 implied)."""
    nk: int = 1
    """Input delay in samples."""


@dataclass(frozen=True)
class HammersteinWienerController:
    """A Hammerstein-Wiener controller (see the module docstring for the file format)."""

    name: str
    """C-safe name."""
    inputs: tuple[Port, ...]
    """Input ports."""
    output: Port
    """Output port."""
    input_nonlinearity: tuple[InputNonlinearity, ...]
    """One sigmoid network per input."""
    linear_block: tuple[LinearBlock, ...]
    """One linear block per input."""
    pwl_breakpoints: tuple[float, ...]
    """Output nonlinearity breakpoints (on the summed linear-block output)."""
    pwl_values: tuple[float, ...]
    """Output nonlinearity values (normalised output units)."""
    sample_time_s: float = 0.1
    """Controller period."""
    provenance: dict = field(default_factory=dict)
    """Free-form record of how the controller was made."""

    kind = KIND

    def to_dict(self) -> dict:
        """JSON form (the file format)."""
        doc = header(KIND, self.name, self.sample_time_s)
        doc.update({
            "inputs": [p.to_dict() for p in self.inputs], "output": self.output.to_dict(),
            "input_nonlinearity": [{"weights": list(n.weights), "biases": list(n.biases),
                                    "output_weights": list(n.output_weights), "linear": n.linear,
                                    "offset": n.offset} for n in self.input_nonlinearity],
            "linear_block": [{"b": list(l.b), "f": list(l.f), "nk": l.nk} for l in self.linear_block],
            "output_nonlinearity": {"breakpoints": list(self.pwl_breakpoints),
                                    "values": list(self.pwl_values)},
            "provenance": self.provenance})
        return doc

    def reference(self) -> "HammersteinWienerReference":
        """Float64 reference implementation with ``init()`` / ``step()``."""
        return HammersteinWienerReference(self)


def parse(doc: dict, source: str | None) -> HammersteinWienerController:
    """Validate a ``hammerstein_wiener`` document; refuse anything malformed with UserInputError."""
    chk = Checker(source)
    name, ts = read_header(chk, doc, KIND)
    raw_inputs = chk.get(doc, "inputs", "", kind=list)
    if not 1 <= len(raw_inputs) <= 4:
        raise chk.fail("inputs", "1..4 input ports", f"{len(raw_inputs)} ports")
    inputs = tuple(read_port(chk, p, f"inputs[{i}]") for i, p in enumerate(raw_inputs))
    output = read_port(chk, chk.get(doc, "output", ""), "output", roles=("actuator", "setpoint"))
    nls_raw = chk.get(doc, "input_nonlinearity", "", kind=list)
    lbs_raw = chk.get(doc, "linear_block", "", kind=list)
    for key, lst in (("input_nonlinearity", nls_raw), ("linear_block", lbs_raw)):
        if len(lst) != len(inputs):
            raise chk.fail(key, f"{len(inputs)} entries (one per input)", f"{len(lst)} entries")
    nls = []
    for i, n in enumerate(nls_raw):
        f = f"input_nonlinearity[{i}]"
        w = chk.numbers(chk.get(n, "weights", f), f"{f}.weights", 0, MAX_UNITS, -1e3, 1e3)
        b = chk.numbers(chk.get(n, "biases", f), f"{f}.biases", len(w), len(w), -1e3, 1e3)
        a = chk.numbers(chk.get(n, "output_weights", f), f"{f}.output_weights", len(w), len(w), -1e3, 1e3)
        lin = chk.number(n.get("linear", 0.0), f"{f}.linear", -1e3, 1e3)
        off = chk.number(n.get("offset", 0.0), f"{f}.offset", -1e3, 1e3)
        nls.append(InputNonlinearity(tuple(w), tuple(b), tuple(a), lin, off))
    lbs = []
    for i, lb in enumerate(lbs_raw):
        f = f"linear_block[{i}]"
        bb = chk.numbers(chk.get(lb, "b", f), f"{f}.b", 1, MAX_ORDER + 1, -1e3, 1e3)
        ff = chk.numbers(chk.get(lb, "f", f), f"{f}.f", 0, MAX_ORDER, -1e3, 1e3)
        nk = chk.integer(lb.get("nk", 1), f"{f}.nk", 0, 8)
        if ff:
            poles = np.roots([1.0, *ff])
            if np.max(np.abs(poles)) >= 0.999:
                raise chk.fail(f"{f}.f", "a stable F(q) (all poles inside the unit circle, |p| < 0.999)",
                               ff)
        lbs.append(LinearBlock(tuple(bb), tuple(ff), nk))
    onl = chk.get(doc, "output_nonlinearity", "", kind=dict)
    bps = chk.ascending(chk.numbers(chk.get(onl, "breakpoints", "output_nonlinearity"),
                                    "output_nonlinearity.breakpoints", 2, 64, -1e4, 1e4),
                        "output_nonlinearity.breakpoints")
    vals = chk.numbers(chk.get(onl, "values", "output_nonlinearity"), "output_nonlinearity.values",
                       len(bps), len(bps), -1e3, 1e3)
    prov = chk.get(doc, "provenance", "", default={}, kind=dict)
    return HammersteinWienerController(name, inputs, output, tuple(nls), tuple(lbs), tuple(bps),
                                       tuple(vals), ts, prov)


def sigmoid(s):
    """Logistic function on an argument clipped to +-SIGMOID_SPAN."""
    s = np.clip(s, -SIGMOID_SPAN, SIGMOID_SPAN)
    return 1.0 / (1.0 + np.exp(-s))


def pwl(bps, vals, x):
    """Piecewise-linear map, flat beyond the first and last breakpoint."""
    bps = np.asarray(bps, dtype=np.float64)
    vals = np.asarray(vals, dtype=np.float64)
    x = np.clip(x, bps[0], bps[-1])
    k = np.clip(np.searchsorted(bps, x, side="right") - 1, 0, len(bps) - 2)
    slope = (vals[k + 1] - vals[k]) / (bps[k + 1] - bps[k])
    return vals[k] + slope * (x - bps[k])


class HammersteinWienerReference:
    """Float64 step function of a :class:`HammersteinWienerController` (lanes allowed)."""

    def __init__(self, ctrl: HammersteinWienerController):
        self.ctrl = ctrl
        self.init()

    def init(self) -> None:
        """Linear blocks at rest."""
        self._v: list[list] | None = None
        self._z: list[list] | None = None

    def step(self, inputs: dict) -> dict:
        """``{signal: phys}`` in, ``{output_signal: phys}`` out."""
        c = self.ctrl
        xs = [p.normalise(np.clip(np.asarray(inputs[p.signal], dtype=np.float64), p.lo, p.hi))
              for p in c.inputs]
        shape = np.broadcast(*xs).shape
        if self._v is None:
            self._v = [[np.zeros(shape)] * (lb.nk + len(lb.b) - 1) for lb in c.linear_block]
            self._z = [[np.zeros(shape)] * len(lb.f) for lb in c.linear_block]
        total = np.zeros(shape)
        for i, (x, nl, lb) in enumerate(zip(xs, c.input_nonlinearity, c.linear_block)):
            v = nl.offset + nl.linear * x
            if nl.weights:   # all units at once: rows = units
                col = (-1,) + (1,) * np.ndim(x)
                w, b, a = (np.reshape(np.asarray(q, dtype=np.float64), col)
                           for q in (nl.weights, nl.biases, nl.output_weights))
                v = v + np.sum(a * sigmoid(w * x + b), axis=0)
            vh = [v] + self._v[i]            # vh[d] = v(t - d)
            z = sum(bj * vh[lb.nk + j] for j, bj in enumerate(lb.b))
            z = z - sum(fj * self._z[i][j] for j, fj in enumerate(lb.f))
            z = np.broadcast_to(np.asarray(z, dtype=np.float64), shape)
            self._v[i] = vh[:len(self._v[i])]
            self._z[i] = ([z] + self._z[i])[:len(lb.f)]
            total = total + z
        yn = pwl(c.pwl_breakpoints, c.pwl_values, total)
        y = np.clip(c.output.denormalise(yn), c.output.lo, c.output.hi)
        return {c.output.signal: y}
