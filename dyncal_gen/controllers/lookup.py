# Static look-up maps (1-D curves, 2-D maps over speed x torque): JSON format and float reference.
"""Production-style look-up tables.

File format (``kind = "lookup"``)::

    {"format": "dyncal.controller", "version": 1, "kind": "lookup",
     "name": "soi_map", "sample_time_s": 0.1,
     "inputs": [PORT(n_eng), PORT(tq_dem)], "output": PORT(soi),
     "axes": [{"breakpoints": [800, 1200, ...]},
              {"even": {"start": -50, "step": 25, "count": 16}}],
     "values": [[...], ...]}

One axis per input (1 or 2 inputs); an axis is either explicit ascending
``breakpoints`` or ``even`` spacing. ``values`` is ``[len(axis0)]`` for a curve
and ``[len(axis0)][len(axis1)]`` for a map (first index = first input). Inputs
outside the first/last breakpoint are clipped to it (the map is flat beyond its
ends, as ECUs do); between breakpoints the look-up is linear / bilinear. Every
value must lie inside the output's declared range; breakpoints inside the
input's signal range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .common import Checker, Port, header, read_header, read_port

KIND = "lookup"
MAX_POINTS = 64


@dataclass(frozen=True)
class Axis:
    """Breakpoints of one input."""

    breakpoints: tuple[float, ...]
    """Strictly ascending physical breakpoints."""
    even: bool = False
    """True if written as even spacing (lets the C compute the index without searching)."""

    def to_dict(self) -> dict:
        """JSON form."""
        if self.even:
            b = self.breakpoints
            return {"even": {"start": b[0], "step": (b[-1] - b[0]) / (len(b) - 1), "count": len(b)}}
        return {"breakpoints": list(self.breakpoints)}

    @classmethod
    def evenly(cls, start: float, stop: float, count: int) -> "Axis":
        """``count`` evenly spaced breakpoints from ``start`` to ``stop``."""
        return cls(tuple(float(v) for v in np.linspace(start, stop, count)), even=True)


@dataclass(frozen=True)
class LookupMap:
    """A 1-D curve or 2-D map (see the module docstring for the file format)."""

    name: str
    """C-safe name; becomes ``dyncal_<name>_step``."""
    inputs: tuple[Port, ...]
    """One port per axis (n_eng, tq_dem for the speed x torque maps)."""
    output: Port
    """The actuator the map commands."""
    axes: tuple[Axis, ...]
    """Breakpoints per input."""
    values: np.ndarray
    """Table values (physical output units), shape = breakpoints per axis."""
    sample_time_s: float = 0.1
    """Period at which the ECU evaluates the map."""
    provenance: dict = field(default_factory=dict)
    """Free-form record of how the map was made (grid, variant, filled cells)."""

    kind = KIND

    def to_dict(self) -> dict:
        """JSON form (the file format)."""
        doc = header(KIND, self.name, self.sample_time_s)
        doc.update({"inputs": [p.to_dict() for p in self.inputs], "output": self.output.to_dict(),
                    "axes": [a.to_dict() for a in self.axes],
                    "values": np.asarray(self.values, dtype=float).tolist(),
                    "provenance": self.provenance})
        return doc

    def reference(self) -> "LookupReference":
        """Float64 reference implementation with ``init()`` / ``step()``."""
        return LookupReference(self)


def _read_axis(chk: Checker, obj, field: str, port: Port) -> Axis:
    if not isinstance(obj, dict) or ("breakpoints" in obj) == ("even" in obj):
        raise chk.fail(field, "an object with either 'breakpoints' or 'even'", obj)
    if "breakpoints" in obj:
        bps = chk.numbers(obj["breakpoints"], f"{field}.breakpoints", 2, MAX_POINTS)
        axis = Axis(tuple(chk.ascending(bps, f"{field}.breakpoints")))
    else:
        ev = obj["even"]
        start = chk.number(chk.get(ev, "start", f"{field}.even"), f"{field}.even.start")
        step = chk.number(chk.get(ev, "step", f"{field}.even"), f"{field}.even.step", 1e-9)
        count = chk.integer(chk.get(ev, "count", f"{field}.even"), f"{field}.even.count", 2, MAX_POINTS)
        axis = Axis.evenly(start, start + step * (count - 1), count)
    from ..signals import SIGNALS
    sig = SIGNALS[port.signal]
    if axis.breakpoints[0] < sig.minimum or axis.breakpoints[-1] > sig.maximum:
        raise chk.fail(field, f"breakpoints inside {port.signal}'s range [{sig.minimum:g}, {sig.maximum:g}]",
                       [axis.breakpoints[0], axis.breakpoints[-1]])
    return axis


def parse(doc: dict, source: str | None) -> LookupMap:
    """Validate a ``lookup`` document; refuse anything malformed with UserInputError."""
    chk = Checker(source)
    name, ts = read_header(chk, doc, KIND)
    raw_inputs = chk.get(doc, "inputs", "", kind=list)
    if not 1 <= len(raw_inputs) <= 2:
        raise chk.fail("inputs", "1 or 2 input ports (curve or map)", f"{len(raw_inputs)} ports")
    inputs = tuple(read_port(chk, p, f"inputs[{i}]") for i, p in enumerate(raw_inputs))
    if len({p.signal for p in inputs}) != len(inputs):
        raise chk.fail("inputs", "distinct input signals", [p.signal for p in inputs])
    output = read_port(chk, chk.get(doc, "output", ""), "output", roles=("actuator", "setpoint"))
    raw_axes = chk.get(doc, "axes", "", kind=list)
    if len(raw_axes) != len(inputs):
        raise chk.fail("axes", f"{len(inputs)} axes (one per input)", f"{len(raw_axes)} axes")
    axes = tuple(_read_axis(chk, a, f"axes[{i}]", p) for i, (a, p) in enumerate(zip(raw_axes, inputs)))
    shape = tuple(len(a.breakpoints) for a in axes)
    vals = chk.get(doc, "values", "", kind=list)
    rows = [vals] if len(shape) == 1 else vals
    if len(rows) != (1 if len(shape) == 1 else shape[0]):
        raise chk.fail("values", f"{shape[0]} rows (one per breakpoint of axis 0)", f"{len(rows)} rows")
    table = []
    for i, row in enumerate(rows):
        f = "values" if len(shape) == 1 else f"values[{i}]"
        table.append(chk.numbers(row, f, shape[-1], shape[-1], output.lo, output.hi))
    arr = np.array(table[0] if len(shape) == 1 else table, dtype=np.float64)
    prov = chk.get(doc, "provenance", "", default={}, kind=dict)
    return LookupMap(name, inputs, output, axes, arr, ts, prov)


def prelookup(bps: np.ndarray, x) -> tuple[np.ndarray, np.ndarray]:
    """Segment index and fraction of ``x`` on ascending ``bps``, clipped at both ends.

    >>> i, f = prelookup(np.array([0.0, 10.0, 30.0]), np.array([-5.0, 5.0, 20.0, 99.0]))
    >>> i.tolist(), f.tolist()
    ([0, 0, 1, 1], [0.0, 0.5, 0.5, 1.0])
    """
    x = np.clip(np.asarray(x, dtype=np.float64), bps[0], bps[-1])
    i = np.clip(np.searchsorted(bps, x, side="right") - 1, 0, len(bps) - 2)
    frac = (x - bps[i]) / (bps[i + 1] - bps[i])
    return i, frac


class LookupReference:
    """Float64 look-up (linear / bilinear, clipped at the ends); stateless.

    >>> from dyncal_gen.controllers.common import Port
    >>> m = LookupMap("c", (Port.make("tq_dem"),), Port.make("m_inj"),
    ...               (Axis((0.0, 400.0)),), np.array([0.0, 80.0]))
    >>> float(m.reference().step({"tq_dem": 100.0})["m_inj"])
    20.0
    """

    def __init__(self, lut: LookupMap):
        self.lut = lut
        self._bps = [np.asarray(a.breakpoints) for a in lut.axes]

    def init(self) -> None:
        """Maps have no state; present for the common controller interface."""

    def step(self, inputs: dict) -> dict:
        """``{signal: phys}`` in, ``{output_signal: phys}`` out."""
        m = self.lut
        idx = []
        for port, bps in zip(m.inputs, self._bps):
            x = np.clip(np.asarray(inputs[port.signal], dtype=np.float64), port.lo, port.hi)
            idx.append(prelookup(bps, x))
        v = m.values
        if len(idx) == 1:
            (i, f), = idx
            y = v[i] * (1 - f) + v[i + 1] * f
        else:
            (i, fx), (j, fy) = idx
            r0 = v[i, j] * (1 - fy) + v[i, j + 1] * fy
            r1 = v[i + 1, j] * (1 - fy) + v[i + 1, j + 1] * fy
            y = r0 * (1 - fx) + r1 * fx
        return {m.output.signal: np.clip(y, m.output.lo, m.output.hi)}
