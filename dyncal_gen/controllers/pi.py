# PI controllers with anti-windup (air-path loops): JSON format and float reference.
"""Discrete PI loop with conditional integration and a clamped integrator.

File format (``kind = "pi"``)::

    {..., "inputs": [PORT(set-point, e.g. p_boost_sp), PORT(measured, e.g. p_boost)],
     "output": PORT(e.g. vgt_pos), "kp": -0.2, "ki": -0.5, "initial_integrator": 60.0}

Per step, with ``e = sp - meas`` (both clipped to their ranges, physical units)::

    p = kp * e;  di = ki * Ts * e
    if di < 0: i_new = max(i + di, min(i, out_lo - p))   # integrate down until the command
    if di > 0: i_new = min(i + di, max(i, out_hi - p))   # reaches its limit, never beyond
    i = clip(i_new, out_lo, out_hi)    # integrator never leaves the actuator range
    u = clip(p + i, out_lo, out_hi)

``kp`` is in output units per error unit, ``ki`` in output units per error unit
and second. Set-point and measurement must have the same unit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..signals import SIGNALS
from .common import Checker, Port, header, read_header, read_port

KIND = "pi"


@dataclass(frozen=True)
class PIController:
    """A PI loop with anti-windup (see the module docstring)."""

    name: str
    """C-safe name."""
    inputs: tuple[Port, Port]
    """(set-point, measured)."""
    output: Port
    """Actuator command."""
    kp: float
    """Proportional gain, output unit per error unit."""
    ki: float
    """Integral gain, output unit per (error unit * s)."""
    sample_time_s: float = 0.1
    """Loop period."""
    initial_integrator: float | None = None
    """Integrator start value (physical output units; default the output's range centre)."""
    provenance: dict = field(default_factory=dict)
    """Free-form notes."""

    kind = KIND

    @property
    def initial(self) -> float:
        """Integrator start value inside the output range."""
        v = 0.5 * (self.output.lo + self.output.hi) if self.initial_integrator is None \
            else self.initial_integrator
        return float(min(max(v, self.output.lo), self.output.hi))

    def to_dict(self) -> dict:
        """JSON form (the file format)."""
        doc = header(KIND, self.name, self.sample_time_s)
        doc.update({"inputs": [p.to_dict() for p in self.inputs], "output": self.output.to_dict(),
                    "kp": self.kp, "ki": self.ki, "initial_integrator": self.initial,
                    "provenance": self.provenance})
        return doc

    def reference(self) -> "PIReference":
        """Float64 reference implementation."""
        return PIReference(self)


def parse(doc: dict, source: str | None) -> PIController:
    """Validate a ``pi`` document; refuse anything malformed with UserInputError."""
    chk = Checker(source)
    name, ts = read_header(chk, doc, KIND)
    raw_inputs = chk.get(doc, "inputs", "", kind=list)
    if len(raw_inputs) != 2:
        raise chk.fail("inputs", "2 ports: [set-point, measured]", f"{len(raw_inputs)} ports")
    sp, meas = (read_port(chk, p, f"inputs[{i}]") for i, p in enumerate(raw_inputs))
    if SIGNALS[sp.signal].unit != SIGNALS[meas.signal].unit or sp.signal == meas.signal:
        raise chk.fail("inputs", "a set-point and a different measured signal of the same unit",
                       [sp.signal, meas.signal])
    output = read_port(chk, chk.get(doc, "output", ""), "output", roles=("actuator", "setpoint"))
    kp = chk.number(chk.get(doc, "kp", ""), "kp", -1e4, 1e4)
    ki = chk.number(chk.get(doc, "ki", ""), "ki", -1e4, 1e4)
    init = doc.get("initial_integrator")
    init = None if init is None else chk.number(init, "initial_integrator", output.lo, output.hi)
    prov = chk.get(doc, "provenance", "", default={}, kind=dict)
    return PIController(name, (sp, meas), output, kp, ki, ts, init, prov)


class PIReference:
    """Float64 PI step (lanes allowed)."""

    def __init__(self, ctrl: PIController):
        self.ctrl = ctrl
        self.init()

    def init(self) -> None:
        """Integrator back to its start value."""
        self._i = None

    def step(self, inputs: dict) -> dict:
        """``{signal: phys}`` in, ``{output_signal: phys}`` out."""
        c = self.ctrl
        sp, meas = c.inputs
        e = (np.clip(np.asarray(inputs[sp.signal], dtype=np.float64), sp.lo, sp.hi)
             - np.clip(np.asarray(inputs[meas.signal], dtype=np.float64), meas.lo, meas.hi))
        if self._i is None:
            self._i = np.full(np.shape(e), c.initial)
        lo, hi = c.output.lo, c.output.hi
        p = c.kp * e
        di = c.ki * c.sample_time_s * e
        cand = self._i + di
        down = np.maximum(cand, np.minimum(self._i, lo - p))
        up = np.minimum(cand, np.maximum(self._i, hi - p))
        i_new = np.where(di < 0, down, np.where(di > 0, up, cand))
        self._i = np.clip(i_new, lo, hi)
        u = np.clip(p + self._i, lo, hi)
        return {c.output.signal: u}
