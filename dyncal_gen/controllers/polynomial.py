# Polynomial (Volterra, thesis eq. 3.14) feedforward controllers: JSON format and float reference.
"""Recurrent polynomial controllers over lagged, normalised regressors.

The thesis's inverse controller (eq. 3.14) is the second-order Volterra
polynomial in ``u1 = tq_dem(t-1)``, ``u2 = n_eng(t-1)`` and ``y = y(t-1)``
without ``y^2``. The file format generalises it to any list of monomials::

    {"format": "dyncal.controller", "version": 1, "kind": "polynomial",
     "name": "m_inj_volterra", "sample_time_s": 0.1,
     "inputs": [PORT(tq_dem), PORT(n_eng)], "output": PORT(m_inj),
     "initial_output": 0.0,
     "regressors": [{"signal": "tq_dem", "lag": 1}, {"signal": "n_eng", "lag": 1},
                    {"signal": "m_inj", "lag": 1}],
     "terms": [{"coefficient": 0.1, "powers": [0, 0, 0]}, ...]}

Each regressor is an input (lag 0..8) or the output (lag 1..8), in the
normalised units of its port; inputs are clipped to their declared range
before normalising. A term is ``coefficient * prod(regressor_i ** powers[i])``
(total degree at most 3). The sum is the normalised output, which is
denormalised and clipped to the output range; the clipped value is what the
recurrence feeds back. At the first step after ``init()`` the input history is
filled with the current inputs and the output history with ``initial_output``
(so a controller started mid-cycle does not see a jump from zero).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .common import Checker, Port, header, read_header, read_port

KIND = "polynomial"
MAX_LAG = 8
MAX_DEGREE = 3
MAX_TERMS = 64

VOLTERRA_EQ314_POWERS: tuple[tuple[int, int, int], ...] = (
    (0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (2, 0, 0), (1, 1, 0), (1, 0, 1), (0, 2, 0), (0, 1, 1))
"""Monomials of eq. 3.14 over (u1, u2, y): 1, u1, u2, y, u1^2, u1*u2, u1*y, u2^2, u2*y."""


@dataclass(frozen=True)
class Regressor:
    """One lagged signal entering the polynomial."""

    signal: str
    """An input's signal or the output's signal (recurrence)."""
    lag: int
    """Samples of delay: value at ``t - lag``."""


@dataclass(frozen=True)
class Term:
    """One monomial of the polynomial."""

    coefficient: float
    """Multiplier in normalised output units."""
    powers: tuple[int, ...]
    """Exponent of each regressor, in the order of ``regressors``."""


@dataclass(frozen=True)
class PolynomialController:
    """A recurrent polynomial controller (see the module docstring for the file format)."""

    name: str
    """C-safe name; becomes ``dyncal_<name>_step``."""
    inputs: tuple[Port, ...]
    """Input ports (e.g. tq_dem, n_eng)."""
    output: Port
    """Output port (one actuator)."""
    regressors: tuple[Regressor, ...]
    """Lagged regressors the terms refer to."""
    terms: tuple[Term, ...]
    """Monomials and coefficients."""
    sample_time_s: float = 0.1
    """Controller period."""
    initial_output: float | None = None
    """Physical output assumed before the first step (default: the output's norm centre)."""
    provenance: dict = field(default_factory=dict)
    """Free-form record of how the controller was made (fit metrics, data files)."""

    kind = KIND

    @property
    def initial(self) -> float:
        """The physical start value of the output history, inside the output range."""
        val = self.output.center if self.initial_output is None else self.initial_output
        return float(min(max(val, self.output.lo), self.output.hi))

    def to_dict(self) -> dict:
        """JSON form (the file format)."""
        doc = header(KIND, self.name, self.sample_time_s)
        doc.update({
            "inputs": [p.to_dict() for p in self.inputs], "output": self.output.to_dict(),
            "initial_output": self.initial,
            "regressors": [{"signal": r.signal, "lag": r.lag} for r in self.regressors],
            "terms": [{"coefficient": t.coefficient, "powers": list(t.powers)} for t in self.terms],
            "provenance": self.provenance})
        return doc

    def reference(self) -> "PolynomialReference":
        """Float64 reference implementation with ``init()`` / ``step()``."""
        return PolynomialReference(self)


def volterra_eq314(name: str, output: Port, theta, tq_dem: Port | None = None,
                   n_eng: Port | None = None, **kw) -> PolynomialController:
    """The thesis's 9-parameter Volterra controller (eq. 3.14) in normalised units.

    >>> c = volterra_eq314("m_inj_v", Port.make("m_inj"), [0.1, 0.5, 0, 0.3, 0, 0, 0, 0, 0])
    >>> len(c.terms), c.regressors[2].signal
    (9, 'm_inj')
    """
    theta = [float(t) for t in theta]
    if len(theta) != 9:
        raise ValueError("eq. 3.14 has 9 parameters")
    u1 = tq_dem or Port.make("tq_dem")
    u2 = n_eng or Port.make("n_eng")
    regs = (Regressor(u1.signal, 1), Regressor(u2.signal, 1), Regressor(output.signal, 1))
    terms = tuple(Term(t, p) for t, p in zip(theta, VOLTERRA_EQ314_POWERS))
    return PolynomialController(name, (u1, u2), output, regs, terms, **kw)


def parse(doc: dict, source: str | None) -> PolynomialController:
    """Validate a ``polynomial`` document; refuse anything malformed with UserInputError."""
    chk = Checker(source)
    name, ts = read_header(chk, doc, KIND)
    raw_inputs = chk.get(doc, "inputs", "", kind=list)
    if not 1 <= len(raw_inputs) <= 4:
        raise chk.fail("inputs", "1..4 input ports", f"{len(raw_inputs)} ports")
    inputs = tuple(read_port(chk, p, f"inputs[{i}]") for i, p in enumerate(raw_inputs))
    output = read_port(chk, chk.get(doc, "output", ""), "output", roles=("actuator", "setpoint"))
    sigs = [p.signal for p in inputs]
    if len(set(sigs)) != len(sigs) or output.signal in sigs:
        raise chk.fail("inputs", "distinct input signals, none equal to the output", sigs)
    init = doc.get("initial_output")
    init = None if init is None else chk.number(init, "initial_output", output.lo, output.hi)
    regs = []
    for i, r in enumerate(chk.get(doc, "regressors", "", kind=list)):
        f = f"regressors[{i}]"
        sig = chk.get(r, "signal", f, kind=str)
        if sig == output.signal:
            lag = chk.integer(chk.get(r, "lag", f), f"{f}.lag", 1, MAX_LAG)
        elif sig in sigs:
            lag = chk.integer(chk.get(r, "lag", f), f"{f}.lag", 0, MAX_LAG)
        else:
            raise chk.fail(f"{f}.signal", f"one of the inputs {sigs} or the output '{output.signal}'", sig)
        regs.append(Regressor(sig, lag))
    if not regs or len(set(regs)) != len(regs):
        raise chk.fail("regressors", "a non-empty list of distinct (signal, lag) pairs")
    unused = [s for s in sigs if s not in {r.signal for r in regs}]
    if unused:
        raise chk.fail("regressors", f"every input used by a regressor (unused: {', '.join(unused)})")
    raw_terms = chk.get(doc, "terms", "", kind=list)
    if not 1 <= len(raw_terms) <= MAX_TERMS:
        raise chk.fail("terms", f"1..{MAX_TERMS} terms", f"{len(raw_terms)} terms")
    terms, seen = [], set()
    for i, t in enumerate(raw_terms):
        f = f"terms[{i}]"
        coef = chk.number(chk.get(t, "coefficient", f), f"{f}.coefficient", -1e6, 1e6)
        pw = chk.get(t, "powers", f, kind=list)
        if len(pw) != len(regs):
            raise chk.fail(f"{f}.powers", f"{len(regs)} exponents (one per regressor)", pw)
        pw = tuple(chk.integer(p, f"{f}.powers[{j}]", 0, MAX_DEGREE) for j, p in enumerate(pw))
        if sum(pw) > MAX_DEGREE:
            raise chk.fail(f"{f}.powers", f"total degree at most {MAX_DEGREE}", list(pw))
        if pw in seen:
            raise chk.fail(f"{f}.powers", "each monomial once", list(pw))
        seen.add(pw)
        terms.append(Term(coef, pw))
    idle = [f"{r.signal}(t-{r.lag})" for i, r in enumerate(regs) if all(t.powers[i] == 0 for t in terms)]
    if idle:
        raise chk.fail("terms", f"every regressor used by some term (unused: {', '.join(idle)})")
    prov = chk.get(doc, "provenance", "", default={}, kind=dict)
    return PolynomialController(name, inputs, output, tuple(regs), tuple(terms), ts, init, prov)


class PolynomialReference:
    """Float64 step function of a :class:`PolynomialController`.

    Inputs may be scalars or equal-shape numpy arrays (independent lanes, e.g.
    many random test sequences at once).

    >>> from dyncal_gen.controllers.common import Port
    >>> c = volterra_eq314("m", Port.make("m_inj"), [0, 0.5, 0, 0.5, 0, 0, 0, 0, 0])
    >>> r = c.reference(); r.init()
    >>> round(float(r.step({"tq_dem": 500.0, "n_eng": 2500.0})["m_inj"]), 3)
    60.0
    """

    def __init__(self, ctrl: PolynomialController):
        self.ctrl = ctrl
        self._ports = {p.signal: p for p in ctrl.inputs}
        self._depth = {p.signal: max([r.lag for r in ctrl.regressors if r.signal == p.signal], default=0)
                       for p in (*ctrl.inputs, ctrl.output)}
        self.init()

    def init(self) -> None:
        """Forget all history; the next step primes it."""
        self._hist: dict[str, list] | None = None

    def step(self, inputs: dict) -> dict:
        """One controller period: ``{signal: phys}`` in, ``{output_signal: phys}`` out."""
        c = self.ctrl
        now = {}
        for sig, port in self._ports.items():
            x = np.clip(np.asarray(inputs[sig], dtype=np.float64), port.lo, port.hi)
            now[sig] = port.normalise(x)
        if self._hist is None:  # prime: inputs held at their present value, output at its start value
            shape = np.broadcast(*now.values()).shape
            y0 = c.output.normalise(c.initial)
            self._hist = {s: [np.broadcast_to(now[s], shape).copy()] * self._depth[s] for s in now}
            self._hist[c.output.signal] = [np.full(shape, y0)] * self._depth[c.output.signal]
        hist = self._hist
        regs = []
        for r in c.regressors:
            regs.append(now[r.signal] if r.lag == 0 else hist[r.signal][r.lag - 1])
        acc = 0.0
        for t in c.terms:
            m = t.coefficient
            for v, p in zip(regs, t.powers):
                for _ in range(p):
                    m = m * v
            acc = acc + m
        ylo, yhi = sorted((c.output.normalise(c.output.lo), c.output.normalise(c.output.hi)))
        yn = np.clip(acc, ylo, yhi)
        for s in now:
            hist[s] = [now[s]] + hist[s][:-1] if self._depth[s] else []
        if self._depth[c.output.signal]:
            hist[c.output.signal] = [yn] + hist[c.output.signal][:-1]
        y = np.clip(c.output.denormalise(yn), c.output.lo, c.output.hi)
        return {c.output.signal: y}
