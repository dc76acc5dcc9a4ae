# Neural-network NARX (tanh hidden layers, linear output) trained in parallel (free-run) mode.
"""NN-NARX model, the thesis's chapter 3 / 5 structure.

Forward pass on normalised signals (``x_n = (x - offset) / scale``, offsets and
scales in ``u_scaling`` / ``y_scaling``)::

    r(t) = [u_1(t-k) .. u_1(t-k-nu+1), ..., u_m(t-k) .. u_m(t-k-nu+1), y(t-1) .. y(t-ny)]
    h_1  = tanh(W_1 r(t) + b_1)
    h_2  = tanh(W_2 h_1 + b_2)            (only with two hidden layers)
    y(t) = W_o h_last + b_o               (linear output, one unit)

with ``k = input_delay_start``, ``nu = input_delays``, ``ny = output_delays``
(:meth:`NnarxModel.regressor_names` lists ``r`` in that order). In free run the
``y`` entries of ``r`` are the model's own past outputs.

Training minimises the free-run output error. Each Levenberg-Marquardt step
needs the Jacobian of the *simulated* output: after a numpy simulation, torch
(``torch.func.vmap`` of ``grad``, float64) gives every sample's direct
derivative with respect to the weights and to the fed-back outputs, and the
output sensitivities are then propagated along the recursion
``S(t) = G(t) + sum_l a_l(t) S(t-l)``. A series-parallel (one-step) fit warms
the weights up first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UserInputError
from .base import DynamicModel
from .data import lagged
from .optim import lbfgs, levenberg_marquardt

OPTIMISERS = ("auto", "lm", "lbfgs")
LM_MAX_PARAMS = 1200  # above this many weights "auto" uses L-BFGS (the LM normal matrix gets costly)


@dataclass(frozen=True)
class NnarxSettings:
    """Settings of an NN-NARX model."""

    input_delays: int = 5
    """Lags per input, u(t-k) .. u(t-k-input_delays+1) (the thesis: 5)."""
    output_delays: int = 1
    """Fed-back output lags y(t-1) .. y(t-output_delays) (the thesis: 1)."""
    hidden: tuple = (10,)
    """Neurons per tanh hidden layer, one or two layers (the thesis: 10)."""
    input_delay_start: int = 1
    """Smallest input lag k."""
    epochs: int = 100
    """Free-run (parallel) training iterations."""
    warm_start_epochs: int = 30
    """Series-parallel (one-step-ahead) iterations before the free-run training; 0 to skip."""
    optimizer: str = "auto"
    """``lm`` (Levenberg-Marquardt), ``lbfgs``, or ``auto`` (LM up to 1200 weights, else L-BFGS)."""
    regularisation: float = 1e-6
    """L2 weight penalty added to 0.5 * sum of squared normalised errors."""
    patience: int = 20
    """Early stop after this many iterations without a better validation fit."""
    seed: int = 0
    """Seed of the initial weights."""
    normalisation: str = "minmax"
    """Signal normalisation: ``minmax`` to [-1, 1] (thesis) or ``standard``."""

    def __post_init__(self):
        hidden = tuple(int(h) for h in self.hidden)
        object.__setattr__(self, "hidden", hidden)
        if not 1 <= len(hidden) <= 2 or min(hidden) < 1:
            raise UserInputError(f"hidden layers {list(hidden)}: expected one or two layers of >= 1 neuron",
                                 field="hidden")
        for name in ("input_delays", "output_delays"):
            if int(getattr(self, name)) < 1:
                raise UserInputError(f"{name} must be at least 1", field=name)
        if self.optimizer not in OPTIMISERS:
            raise UserInputError(f"unknown optimizer '{self.optimizer}'; expected one of {OPTIMISERS}",
                                 field="optimizer")
        if self.epochs < 0 or self.warm_start_epochs < 0:
            raise UserInputError("epochs must be >= 0", field="epochs")


def layer_shapes(n_regressors: int, hidden: tuple) -> list[tuple[int, int]]:
    """(outputs, inputs) of each layer, hidden layers then the linear output unit."""
    sizes = [n_regressors, *hidden, 1]
    return [(sizes[i + 1], sizes[i]) for i in range(len(sizes) - 1)]


def unpack(theta, shapes):
    """Split the flat weight vector into ``[(W, b), ...]``; W row-major, each W then its b."""
    out, i = [], 0
    for n_out, n_in in shapes:
        W = theta[i:i + n_out * n_in].reshape(n_out, n_in)
        i += n_out * n_in
        out.append((W, theta[i:i + n_out]))
        i += n_out
    return out


def forward(theta: np.ndarray, R: np.ndarray, shapes) -> np.ndarray:
    """Network output for each row of the regressor matrix ``R`` (numpy float64)."""
    layers = unpack(theta, shapes)
    h = R
    for W, b in layers[:-1]:
        h = np.tanh(h @ W.T + b)
    W, b = layers[-1]
    return h @ W[0] + b[0]


def _torch_net(shapes):
    """One-sample network ``f(theta, r) -> scalar`` in torch, for per-sample gradients."""
    import torch  # imported when training: fitting or loading other structures needs no torch

    def f(theta, r):
        layers = unpack(theta, shapes)
        h = r
        for W, b in layers[:-1]:
            h = torch.tanh(W @ h + b)
        W, b = layers[-1]
        return W[0] @ h + b[0]
    return f


def per_sample_gradients(theta: np.ndarray, R: np.ndarray, shapes) -> tuple[np.ndarray, np.ndarray]:
    """d f / d theta (N x P) and d f / d r (N x n_r) for every row of ``R`` (torch.func, float64)."""
    import torch

    f = _torch_net(shapes)
    g = torch.func.vmap(torch.func.grad(f, argnums=(0, 1)), in_dims=(None, 0))
    with torch.no_grad():
        gt, gr = g(torch.from_numpy(theta), torch.from_numpy(np.ascontiguousarray(R)))
    return gt.numpy(), gr.numpy()


class NnarxModel(DynamicModel):
    """NN-NARX trained in parallel mode (see module docstring)."""

    structure = "narx"
    Settings = NnarxSettings

    def __init__(self, settings=None):
        super().__init__(settings)
        self.theta = np.empty(0)

    # ---- structure --------------------------------------------------------------------------
    @property
    def max_lag(self) -> int:
        s = self.settings
        return max(s.output_delays, s.input_delay_start + s.input_delays - 1)

    def _n_regressors(self, n_inputs: int) -> int:
        return n_inputs * self.settings.input_delays + self.settings.output_delays

    def _shapes(self, n_inputs: int):
        return layer_shapes(self._n_regressors(n_inputs), self.settings.hidden)

    @property
    def n_params(self) -> int:
        return int(self.theta.size)

    def regressor_names(self) -> list[str]:
        """Names of the network inputs in order, e.g. ``['m_inj(t-1)', ..., 'tq_brk(t-1)']``."""
        s = self.settings
        lag = ["t" if k == 0 else f"t-{k}" for k in range(s.input_delay_start, s.input_delay_start + s.input_delays)]
        names = [f"{n}({k})" for n in self.input_names for k in lag]
        return names + [f"{self.output_name}(t-{1 + i})" for i in range(s.output_delays)]

    def network(self) -> dict:
        """Everything needed to rebuild the forward pass elsewhere (e.g. CasADi).

        Returns ``{"regressors", "input_lags", "output_lags", "layers": [{"W", "b", "activation"}],
        "u_scaling", "y_scaling"}``
        with numpy float64 arrays; activations are ``tanh`` for hidden layers and
        ``linear`` for the output layer.
        """
        layers = unpack(self.theta, self._shapes(len(self.input_names)))
        acts = ["tanh"] * (len(layers) - 1) + ["linear"]
        s = self.settings
        return {"regressors": self.regressor_names(),
                "input_lags": list(range(s.input_delay_start, s.input_delay_start + s.input_delays)),
                "output_lags": list(range(1, s.output_delays + 1)),
                "layers": [{"W": W.copy(), "b": b.copy(), "activation": a} for (W, b), a in zip(layers, acts)],
                "u_scaling": self.u_scaling, "y_scaling": self.y_scaling}

    # ---- regressors and simulation ------------------------------------------------------------
    def _input_regressors(self, un: np.ndarray) -> np.ndarray:
        s = self.settings
        lags = [s.input_delay_start + i for i in range(s.input_delays)]
        start = self.max_lag
        return np.hstack([lagged(un[:, j], lags, start) for j in range(un.shape[1])])

    def _output_regressors(self, yn: np.ndarray) -> np.ndarray:
        return lagged(yn, [1 + i for i in range(self.settings.output_delays)], self.max_lag)

    def _run(self, theta, un, yn_hist) -> tuple[np.ndarray, np.ndarray]:
        """Free-run simulation for weights ``theta``; returns (y, regressor matrix used)."""
        shapes = self._shapes(un.shape[1])
        layers = unpack(theta, shapes)
        Ru = self._input_regressors(un)
        nru = Ru.shape[1]
        W1, b1 = layers[0]
        A = Ru @ W1[:, :nru].T + b1  # input part of the first layer, all samples at once
        W1y = W1[:, nru:]
        inner = layers[1:-1]
        wo, bo = layers[-1][0][0], float(layers[-1][1][0])
        ny, start, n = self.settings.output_delays, self.max_lag, un.shape[0]
        y = np.empty(n)
        y[:start] = yn_hist[:start]
        for t in range(start, n):
            h = np.tanh(A[t - start] + W1y @ y[t - ny:t][::-1])
            for W, b in inner:
                h = np.tanh(W @ h + b)
            y[t] = wo @ h + bo
        return y, np.hstack([Ru, self._output_regressors(y)])

    def _simulate_n(self, un, yn_hist) -> np.ndarray:
        return self._run(self.theta, un, yn_hist)[0]

    def _predict_n(self, un, yn) -> np.ndarray:
        out = yn.copy()
        R = np.hstack([self._input_regressors(un), self._output_regressors(yn)])
        out[self.max_lag:] = forward(self.theta, R, self._shapes(un.shape[1]))
        return out

    # ---- training -----------------------------------------------------------------------------
    def _init_theta(self, n_inputs: int) -> np.ndarray:
        rng = np.random.default_rng(self.settings.seed)
        parts = []
        for n_out, n_in in self._shapes(n_inputs):
            lim = np.sqrt(6.0 / (n_in + n_out))
            parts.append(rng.uniform(-lim, lim, n_out * n_in))
            parts.append(rng.uniform(-0.1, 0.1, n_out))
        return np.concatenate(parts)

    def _free_run_jacobian(self, theta, data):
        shapes = self._shapes(data[0][0].shape[1])
        start, ny = self.max_lag, self.settings.output_delays
        rs, Js = [], []
        for un, yn in data:
            y, R = self._run(theta, un, yn)
            G, dR = per_sample_gradients(theta, R, shapes)
            a = dR[:, -ny:]
            S = np.zeros((y.size, theta.size))
            for t in range(start, y.size):
                S[t] = G[t - start] + a[t - start] @ S[t - ny:t][::-1]
            rs.append(y[start:] - yn[start:])
            Js.append(S[start:])
        return np.concatenate(rs), np.vstack(Js)

    def _free_run_residuals(self, theta, data):
        start = self.max_lag
        return np.concatenate([self._run(theta, un, yn)[0][start:] - yn[start:] for un, yn in data])

    def _fit_n(self, train, validation) -> None:
        s = self.settings
        shapes = self._shapes(train[0][0].shape[1])
        theta = self._init_theta(train[0][0].shape[1])
        start = self.max_lag
        R_sp = np.vstack([np.hstack([self._input_regressors(un), self._output_regressors(yn)])
                          for un, yn in train])
        y_sp = np.concatenate([yn[start:] for _, yn in train])
        optimise = levenberg_marquardt
        if s.optimizer == "lbfgs" or (s.optimizer == "auto" and theta.size > LM_MAX_PARAMS):
            optimise = lbfgs
        info = {"optimizer": "lm" if optimise is levenberg_marquardt else "lbfgs"}
        if s.warm_start_epochs:
            res = optimise(lambda th: forward(th, R_sp, shapes) - y_sp,
                           lambda th: (forward(th, R_sp, shapes) - y_sp, per_sample_gradients(th, R_sp, shapes)[0]),
                           theta, s.warm_start_epochs, l2=s.regularisation, what="NN-NARX series-parallel training")
            info["warm_start_iterations"] = res.iterations
            # Keep the one-step weights only if they simulate better than the initial ones.
            fr_warm = self._free_run_residuals(res.theta, train)
            fr_init = self._free_run_residuals(theta, train)
            if np.all(np.isfinite(fr_warm)) and fr_warm @ fr_warm <= fr_init @ fr_init:
                theta = res.theta
            else:
                info["warm_start_rejected"] = True
        val = None
        if validation:
            def val(th):
                r = self._free_run_residuals(th, validation)
                return float(r @ r) if np.all(np.isfinite(r)) else np.inf
        if s.epochs:
            res = optimise(lambda th: self._free_run_residuals(th, train),
                           lambda th: self._free_run_jacobian(th, train),
                           theta, s.epochs, l2=s.regularisation, validation=val, patience=s.patience,
                           what="NN-NARX free-run training")
            theta = res.theta
            info.update(iterations=res.iterations, stop_reason=res.stop_reason, loss=res.loss)
        self.theta = theta
        self.fit_info = info

    # ---- JSON ---------------------------------------------------------------------------------
    def _params_to_dict(self) -> dict:
        net = self.network()
        return {"regressors": net["regressors"],
                "layers": [{"W": L["W"].tolist(), "b": L["b"].tolist(), "activation": L["activation"]}
                           for L in net["layers"]]}

    def _params_from_dict(self, d: dict) -> None:
        shapes = self._shapes(len(self.input_names))
        layers = d["layers"]
        if len(layers) != len(shapes):
            raise ValueError(f"{len(layers)} layers stored, settings give {len(shapes)}")
        parts = []
        for L, (n_out, n_in) in zip(layers, shapes):
            W = np.asarray(L["W"], dtype=np.float64)
            b = np.asarray(L["b"], dtype=np.float64)
            if W.shape != (n_out, n_in) or b.shape != (n_out,):
                raise ValueError(f"layer weights {W.shape}/{b.shape}, expected {(n_out, n_in)}/{(n_out,)}")
            parts += [W.ravel(), b]
        self.theta = np.concatenate(parts)
