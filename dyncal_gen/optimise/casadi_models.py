# Identified models (NN-NARX, polynomial NARX, SSNN) rebuilt as CasADi expression graphs with exact derivatives.
"""CasADi forms of the identification library's structures.

Input-output models (``narx``, ``polynomial``/``volterra``) become a function of one
regressor vector ``r`` (normalised), with :attr:`IOModel.regressors` saying what each
entry is: ``("u", j, lag)`` or ``("y", 0, lag)``. State-space models (``ssnn``) become
``x(t+1) = f(x(t), u_n(t))`` with ``y = x_1``. The weights are carried over from the
model JSON unchanged, so a CasADi free run reproduces the library's own simulation to
rounding.

Examples
--------
>>> from dyncal_gen.identify.registry import load_model          # doctest: +SKIP
>>> cm = from_model(load_model("tq_brk.json"))                     # doctest: +SKIP
>>> y = cm.simulate(u, y[:cm.max_lag])                             # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import UserInputError


@dataclass
class IOModel:
    """Input-output model: y_n(t) = f(r(t))."""

    inputs: tuple
    """Input signal names (model order)."""
    output: str
    """Output signal name."""
    regressors: list
    """(kind, index, lag) per entry of r: kind 'u' (input index) or 'y'."""
    f: ca.Function
    """r (n_r x 1) -> y_n (1 x 1)."""
    u_offset: np.ndarray
    u_scale: np.ndarray
    y_offset: float
    y_scale: float
    max_lag: int
    input_ranges: dict
    layers: list | None = None
    """For networks: [(W, b, activation)] per layer, so a transcription can lift the
    pre-activations into variables (a diagonal Hessian instead of a dense one per step)."""

    kind = "io"

    def simulate(self, u: np.ndarray, y_hist) -> np.ndarray:
        """Free run in physical units, evaluated through the CasADi function."""
        un = (np.asarray(u, float) - self.u_offset) / self.u_scale
        n = un.shape[0]
        y = np.empty(n)
        y[: self.max_lag] = (np.asarray(y_hist, float)[: self.max_lag] - self.y_offset) / self.y_scale
        for t in range(self.max_lag, n):
            r = [un[t - lag, j] if kind == "u" else y[t - lag] for kind, j, lag in self.regressors]
            y[t] = float(self.f(r))
        return y * self.y_scale + self.y_offset


@dataclass
class StateModel:
    """State-space model: x(t+1) = step(x(t), u_n(t)), y_n = x_1."""

    inputs: tuple
    output: str
    n_states: int
    step: ca.Function
    """(x (n x 1), u_n (m x 1)) -> x_next (n x 1)."""
    u_offset: np.ndarray
    u_scale: np.ndarray
    y_offset: float
    y_scale: float
    input_ranges: dict
    x0: object
    """Callable (y0 physical, u0 physical) -> normalised state at rest."""

    kind = "ss"
    max_lag = 1

    def simulate(self, u: np.ndarray, y0: float) -> np.ndarray:
        un = (np.asarray(u, float) - self.u_offset) / self.u_scale
        x = np.asarray(self.x0(y0, u[0]), float)
        y = np.empty(un.shape[0])
        for t in range(un.shape[0]):
            y[t] = x[0]
            x = np.asarray(self.step(x, un[t])).ravel()
        return y * self.y_scale + self.y_offset


def _scalings(model):
    return (np.asarray(model.u_scaling.offset, float), np.asarray(model.u_scaling.scale, float),
            float(np.ravel(model.y_scaling.offset)[0]), float(np.ravel(model.y_scaling.scale)[0]))


def _nnarx(model) -> IOModel:
    net = model.network()
    s = model.settings
    regs = [("u", j, s.input_delay_start + i) for j in range(len(model.input_names)) for i in range(s.input_delays)]
    regs += [("y", 0, 1 + i) for i in range(s.output_delays)]
    r = ca.SX.sym("r", len(regs))
    h = r
    for layer in net["layers"]:
        W, b = ca.DM(layer["W"]), ca.DM(layer["b"])
        h = ca.mtimes(W, h) + b
        if layer["activation"] == "tanh":
            h = ca.tanh(h)
        elif layer["activation"] != "linear":
            raise UserInputError(f"unsupported activation {layer['activation']!r} in the NN-NARX model")
    f = ca.Function(f"{model.output_name}_narx", [r], [h])
    layers = [(np.asarray(L["W"], float), np.asarray(L["b"], float), L["activation"]) for L in net["layers"]]
    return IOModel(tuple(model.input_names), model.output_name, regs, f, *_scalings(model),
                   max_lag=model.max_lag, input_ranges=dict(model.input_ranges), layers=layers)


def _polynomial(model) -> IOModel:
    factors = sorted({(k, j, lag) for term in model.terms for k, j, lag in term})
    index = {fac: i for i, fac in enumerate(factors)}
    r = ca.SX.sym("r", max(1, len(factors)))
    expr = 0
    for th, term in zip(model.theta, model.terms):
        p = ca.SX(float(th))
        for fac in term:
            p = p * r[index[fac]]
        expr = expr + p
    f = ca.Function(f"{model.output_name}_poly", [r], [expr])
    regs = factors if factors else [("y", 0, 1)]
    return IOModel(tuple(model.input_names), model.output_name, regs, f, *_scalings(model),
                   max_lag=model.max_lag, input_ranges=dict(model.input_ranges))


def _ssnn(model) -> StateModel:
    ss = model.state_space()
    n, m = ss["n_states"], len(ss["inputs"])
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u", m)
    z = ca.vertcat(x[0], u)
    acts = ss["activations"]
    g = []
    for i in range(n):
        a = ca.mtimes(ca.DM(ss["W"][i]), z)
        if ss["b"] is not None:
            a = a + ca.DM(ss["b"][i])
        units = []
        for k, kind in enumerate(acts):
            if kind == "tansig":
                units.append(ca.tanh(a[k]))
            elif kind == "logsig":
                units.append(0.5 + 0.5 * ca.tanh(0.5 * a[k]))   # the library's exact form
            elif kind == "purelin":
                units.append(a[k])
            else:
                raise UserInputError(f"unsupported SSNN activation {kind!r}")
        g.append(ca.dot(ca.DM(ss["C"][i]), ca.vertcat(*units)))
    nxt = ca.vertcat(*[x[i + 1] + g[i] for i in range(n - 1)], g[n - 1])
    step = ca.Function(f"{model.output_name}_ssnn", [x, u], [nxt])
    return StateModel(tuple(model.input_names), model.output_name, n, step, *_scalings(model),
                      input_ranges=dict(model.input_ranges), x0=model.initial_state)


_EXPORTERS = {"narx": _nnarx, "polynomial": _polynomial, "volterra": _polynomial, "ssnn": _ssnn}


def from_model(model):
    """CasADi form of an identified model (see the module docstring)."""
    exporter = _EXPORTERS.get(model.structure)
    if exporter is None:
        raise UserInputError(f"a '{model.structure}' model cannot be used by the optimiser; "
                             f"expected one of {', '.join(_EXPORTERS)}")
    return exporter(model)
