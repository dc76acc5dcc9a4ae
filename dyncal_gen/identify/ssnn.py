# State space neural network (thesis eq. 5.3/5.4 and 6.2/6.3): x(t+1) = f(x(t), u(t)), y = x1.
"""State space neural network (SSNN).

On normalised signals, with ``n`` states and a hidden layer of ``l`` units per
state whose activations are chosen from ``tansig`` (tanh), ``logsig``
(1 / (1 + exp(-a))) and ``purelin`` (a)::

    z(t)       = [x_1(t), u_1(t), ..., u_m(t)]
    g_i(t)     = C_i . phi(W_i z(t) + b_i)            i = 1..n  (b_i only if ``bias``)
    x_i(t+1)   = x_{i+1}(t) + g_i(t)                  i = 1..n-1
    x_n(t+1)   = g_n(t)
    y(t)       = x_1(t)                               (normalised; physical y = x_1 * scale + offset)

Unrolled, ``y(t) = sum_i g_i(z(t-i))``: the input-output form of eq. 5.3 / 6.2,
which is how the one-step (series-parallel) warm start is fitted. The thesis
models (3 units tansig, purelin, logsig, no bias) have ``n * 3 * (m + 2)``
weights: 90 for 5 states and 4 inputs.

A free run starts at rest: ``x_1(0) = y(0)`` and
``x_k(0) = sum_{i >= k} g_i(y(0), u(0))`` for ``k >= 2``
(see :meth:`SsnnModel.initial_state`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import UserInputError
from .base import DynamicModel
from .optim import lbfgs, levenberg_marquardt

ACTIVATIONS = ("tansig", "logsig", "purelin")


@dataclass(frozen=True)
class SsnnSettings:
    """Settings of a state space neural network."""

    n_states: int = 5
    """Number of states (model order), 2 to 5 in the thesis."""
    activations: tuple = ("tansig", "purelin", "logsig")
    """Hidden units of each state's layer, one activation name per unit."""
    bias: bool = False
    """Give each hidden unit a bias (the thesis's networks have none)."""
    direct: bool = False
    """Feed-through: the update takes the inputs of the sample it produces, x(t+1) = f(x(t), u(t+1)),
    for plants whose output reacts within one sample at this rate (``step`` then takes u(t+1))."""
    epochs: int = 100
    """Free-run training iterations."""
    warm_start_epochs: int = 30
    """One-step (input-output form) iterations before the free-run training; 0 to skip."""
    optimizer: str = "lm"
    """``lm`` (Levenberg-Marquardt) or ``lbfgs``."""
    regularisation: float = 1e-6
    """L2 weight penalty added to 0.5 * sum of squared normalised errors."""
    patience: int = 20
    """Early stop after this many iterations without a better validation fit."""
    seed: int = 0
    """Seed of the initial weights."""
    normalisation: str = "minmax"
    """Signal normalisation: ``minmax`` to [-1, 1] or ``standard``."""

    def __post_init__(self):
        object.__setattr__(self, "activations", tuple(str(a) for a in self.activations))
        if not 1 <= int(self.n_states) <= 20:
            raise UserInputError(f"n_states {self.n_states}: expected 1..20 (the thesis uses 2-5)",
                                 field="n_states")
        bad = [a for a in self.activations if a not in ACTIVATIONS]
        if bad or not self.activations:
            raise UserInputError(f"activations {list(self.activations)}: expected names from {ACTIVATIONS}",
                                 field="activations")
        if self.optimizer not in ("lm", "lbfgs"):
            raise UserInputError(f"unknown optimizer '{self.optimizer}'; expected lm or lbfgs", field="optimizer")


def _act_np(a, kinds):
    out = a.copy()
    t, lg = kinds == 0, kinds == 1
    out[..., t] = np.tanh(a[..., t])
    out[..., lg] = 0.5 + 0.5 * np.tanh(0.5 * a[..., lg])
    return out


def _act_torch(a, kinds):
    import torch  # imported when training: simulating or loading a model needs no torch

    return torch.where(kinds == 0, torch.tanh(a), torch.where(kinds == 1, torch.sigmoid(a), a))


class SsnnModel(DynamicModel):
    """State space neural network (see module docstring)."""

    structure = "ssnn"
    Settings = SsnnSettings

    def __init__(self, settings=None):
        super().__init__(settings)
        self.theta = np.empty(0)

    @property
    def max_lag(self) -> int:
        return 1

    def _n_regressors(self, n_inputs: int) -> int:
        return self.settings.n_states

    @property
    def n_params(self) -> int:
        return int(self.theta.size)

    # ---- parameter layout: per state W_i (l x d, row-major), b_i (l, if bias), C_i (l) --------------
    def _dims(self, n_inputs):
        return self.settings.n_states, len(self.settings.activations), 1 + n_inputs

    def _size(self, n_inputs) -> int:
        n, l, d = self._dims(n_inputs)
        return n * (l * d + l * (2 if self.settings.bias else 1))

    def _unpack(self, theta, n_inputs):
        """Stacked ``W`` (n*l x d), ``b`` (n*l) and ``C`` (n x l) from the flat vector (numpy or torch)."""
        n, l, d = self._dims(n_inputs)
        Ws, bs, Cs, i = [], [], [], 0
        for _ in range(n):
            Ws.append(theta[i:i + l * d].reshape(l, d))
            i += l * d
            if self.settings.bias:
                bs.append(theta[i:i + l])
                i += l
            Cs.append(theta[i:i + l])
            i += l
        if isinstance(theta, np.ndarray):
            cat, stack = np.concatenate, np.stack
        else:
            import torch

            cat, stack = torch.cat, torch.stack
        W = cat(Ws, 0)
        b = cat(bs, 0) if bs else W[:, 0] * 0.0
        return W, b, stack(Cs, 0)

    def _kinds(self, as_torch=False):
        k = np.array([ACTIVATIONS.index(a) for a in self.settings.activations] * self.settings.n_states)
        if as_torch:
            import torch

            return torch.from_numpy(k)
        return k

    # ---- numpy simulation ------------------------------------------------------------------------
    def _g(self, theta, x1, un):
        """g_i for rows of (x1, u): shape (N, n)."""
        W, b, C = self._unpack(theta, un.shape[1])
        Z = np.column_stack([x1, un])
        phi = _act_np(Z @ W.T + b, self._kinds())
        n, l = C.shape
        return (phi.reshape(-1, n, l) * C).sum(-1)

    def _x0(self, theta, y0n, u0n):
        g = self._g(theta, np.array([y0n]), u0n[None, :])[0]
        x = np.cumsum(g[::-1])[::-1].copy()
        x[0] = y0n
        return x

    def _states(self, theta, un, y0n) -> np.ndarray:
        """State trajectory (N x n) of a free run from rest at (y0, u0)."""
        W, b, C = self._unpack(theta, un.shape[1])
        n, l = C.shape
        kinds = self._kinds()
        Au = un @ W[:, 1:].T + b  # input part of every unit, all samples at once
        # The recursion runs on Python floats: with a few dozen units that is faster than
        # numpy's per-call overhead. logsig(a) is evaluated as (1 + tanh(a/2)) / 2.
        au, wx, c = Au.tolist(), W[:, 0].tolist(), C.ravel().tolist()
        kinds = kinds.tolist()
        tanh = math.tanh
        x = self._x0(theta, y0n, un[0]).tolist()
        X = [x]
        for t in range(un.shape[0] - 1):
            a_t, x1, xn, k = au[t], x[0], [0.0] * n, 0
            for i in range(n):
                acc = x[i + 1] if i < n - 1 else 0.0
                for _ in range(l):
                    a = a_t[k] + wx[k] * x1
                    kd = kinds[k]
                    if kd == 0:
                        acc += c[k] * tanh(a)
                    elif kd == 1:
                        acc += c[k] * (0.5 + 0.5 * tanh(0.5 * a))
                    else:
                        acc += c[k] * a
                    k += 1
                if not abs(acc) < 1e12:  # diverged: stop before floats overflow
                    acc = math.nan
                xn[i] = acc
            x = xn
            X.append(x)
        return np.array(X)

    def _advance(self, un):
        """Inputs as the state update sees them: u(t+1) at row t with ``direct`` (last row held)."""
        return np.vstack([un[1:], un[-1:]]) if self.settings.direct else un

    def _inputs(self, u) -> np.ndarray:
        return self._advance(super()._inputs(u))

    def _simulate_n(self, un, yn_hist) -> np.ndarray:
        return self._states(self.theta, un, float(yn_hist[0]))[:, 0]

    def _io_matrix(self, un, yn):
        """One-step prediction of the input-output form for t >= n from measured y."""
        n = self.settings.n_states
        N = un.shape[0]
        G = self._g(self.theta, yn, un)  # g_i(z(s)) for every s
        out = yn.copy()
        for t in range(n, N):
            out[t] = sum(G[t - 1 - i, i] for i in range(n))
        return out

    def _predict_n(self, un, yn) -> np.ndarray:
        return self._io_matrix(un, yn)

    # ---- public state-space form -------------------------------------------------------------------
    def state_space(self) -> dict:
        """Weights and activations to rebuild ``f`` exactly (see the module docstring).

        Returns
        -------
        dict
            ``n_states``, ``activations`` (per unit of each state's layer),
            ``W`` (list of n arrays l x (1 + n_u), columns ``[x_1, u_1..u_m]``),
            ``b`` (list of n arrays or None), ``C`` (list of n arrays of l),
            ``inputs``, ``output``, ``u_scaling``, ``y_scaling`` (states are in
            normalised output units) and ``direct`` (True: the update takes u(t+1)).
        """
        W, b, C = self._unpack(self.theta, len(self.input_names))
        n, l = C.shape
        return {"n_states": n, "activations": list(self.settings.activations),
                "W": [W[i * l:(i + 1) * l].copy() for i in range(n)],
                "b": [b[i * l:(i + 1) * l].copy() for i in range(n)] if self.settings.bias else None,
                "C": [C[i].copy() for i in range(n)], "inputs": list(self.input_names),
                "direct": bool(self.settings.direct),
                "output": self.output_name, "u_scaling": self.u_scaling, "y_scaling": self.y_scaling}

    def step(self, x, u) -> np.ndarray:
        """``x(t+1) = f(x(t), u(t))``: normalised state ``x`` (n,), physical inputs ``u`` (n_u,)."""
        self._check_fitted()
        un = self.u_scaling.apply(np.asarray(u, dtype=np.float64).reshape(1, -1))
        x = np.asarray(x, dtype=np.float64)
        g = self._g(self.theta, x[:1], un)[0]
        return np.r_[x[1:], 0.0] + g

    def output(self, x) -> float:
        """Physical output of normalised state ``x``: ``x_1 * scale + offset``."""
        return float(self.y_scaling.invert(np.asarray(x, dtype=np.float64)[:1])[0])

    def initial_state(self, y0: float, u0) -> np.ndarray:
        """Normalised state at rest with output ``y0`` and inputs ``u0`` (physical)."""
        self._check_fitted()
        un = self.u_scaling.apply(np.asarray(u0, dtype=np.float64).reshape(1, -1))[0]
        return self._x0(self.theta, float(self.y_scaling.apply(np.array([y0]))[0]), un)

    # ---- training ----------------------------------------------------------------------------------
    def _torch_parts(self, n_inputs):
        import torch

        kinds = self._kinds(as_torch=True)
        n = self.settings.n_states

        def g(theta, x1, u):
            W, b, C = self._unpack(theta, n_inputs)
            z = torch.cat([x1.reshape(1), u])
            phi = _act_torch(W @ z + b, kinds)
            return (phi.reshape(n, -1) * C).sum(1)

        def step(theta, x, u):
            return torch.cat([x[1:], x[:1] * 0.0]) + g(theta, x[0], u)

        def x0(theta, y0, u0):
            gg = g(theta, y0, u0)
            tail = torch.flip(torch.cumsum(torch.flip(gg, [0]), 0), [0])[1:]
            return torch.cat([y0.reshape(1), tail])

        def io(theta, zwin):
            # zwin[i] = z(t-1-i): y(t) = sum_i g_i(z(t-i))
            gs = torch.stack([g(theta, zwin[i, 0], zwin[i, 1:])[i] for i in range(n)])
            return gs.sum()

        return step, x0, io

    def _free_run_jacobian(self, theta, data):
        import torch

        n_u = data[0][0].shape[1]
        step, x0, _ = self._torch_parts(n_u)
        jstep = torch.func.vmap(torch.func.jacrev(step, argnums=(0, 1)), in_dims=(None, 0, 0))
        jx0 = torch.func.jacrev(x0, argnums=0)
        th = torch.from_numpy(theta)
        rs, Js = [], []
        for un, yn in data:
            X = self._states(theta, un, float(yn[0]))
            with torch.no_grad():
                Ft, Fx = jstep(th, torch.from_numpy(X[:-1]), torch.from_numpy(un[:-1]))
                S0 = jx0(th, torch.tensor(float(yn[0]), dtype=torch.float64), torch.from_numpy(un[0]))
            Ft, Fx, S = Ft.numpy(), Fx.numpy(), S0.numpy()
            J = np.empty((un.shape[0] - 1, theta.size))
            for t in range(un.shape[0] - 1):
                S = Fx[t] @ S + Ft[t]
                J[t] = S[0]
            rs.append(X[1:, 0] - yn[1:])
            Js.append(J)
        return np.concatenate(rs), np.vstack(Js)

    def _free_run_residuals(self, theta, data):
        with np.errstate(all="ignore"):
            return np.concatenate([self._states(theta, un, float(yn[0]))[1:, 0] - yn[1:] for un, yn in data])

    def _fit_n(self, train, validation) -> None:
        import torch

        train = [(self._advance(un), yn) for un, yn in train]
        validation = [(self._advance(un), yn) for un, yn in validation]
        s = self.settings
        n_u = train[0][0].shape[1]
        n, l, d = self._dims(n_u)
        rng = np.random.default_rng(s.seed)
        lim = np.sqrt(6.0 / (d + l))
        parts = []
        for _ in range(n):
            parts.append(rng.uniform(-lim, lim, l * d))
            if s.bias:
                parts.append(rng.uniform(-0.1, 0.1, l))
            parts.append(rng.uniform(-0.3, 0.3, l) / n)
        theta = np.concatenate(parts)
        optimise = levenberg_marquardt if s.optimizer == "lm" else lbfgs
        info = {"optimizer": s.optimizer}
        if s.warm_start_epochs:
            _, _, io = self._torch_parts(n_u)
            wins, ys = [], []
            for un, yn in train:
                Z = np.column_stack([yn, un])
                idx = np.arange(n, un.shape[0])
                wins.append(np.stack([Z[idx - 1 - i] for i in range(n)], axis=1))
                ys.append(yn[n:])
            Zw = torch.from_numpy(np.concatenate(wins))
            ysp = np.concatenate(ys)
            f_io = torch.func.vmap(io, in_dims=(None, 0))
            g_io = torch.func.vmap(torch.func.grad(io), in_dims=(None, 0))

            def res(th):
                with torch.no_grad():
                    return f_io(torch.from_numpy(th), Zw).numpy() - ysp

            def jac(th):
                with torch.no_grad():
                    return res(th), g_io(torch.from_numpy(th), Zw).numpy()

            r = optimise(res, jac, theta, s.warm_start_epochs, l2=s.regularisation,
                         what="SSNN one-step training")
            info["warm_start_iterations"] = r.iterations
            # A one-step fit can be unstable in free run; then the free-run training starts
            # from the initial weights instead (small output weights: a stable start).
            fr_warm = self._free_run_residuals(r.theta, train)
            fr_init = self._free_run_residuals(theta, train)
            if np.all(np.isfinite(fr_warm)) and (fr_warm @ fr_warm <= fr_init @ fr_init
                                                 or not np.all(np.isfinite(fr_init))):
                theta = r.theta
            else:
                info["warm_start_rejected"] = True
        val = None
        if validation:
            def val(th):
                r = self._free_run_residuals(th, validation)
                return float(r @ r) if np.all(np.isfinite(r)) else np.inf
        if s.epochs:
            r = optimise(lambda th: self._free_run_residuals(th, train),
                         lambda th: self._free_run_jacobian(th, train), theta, s.epochs,
                         l2=s.regularisation, validation=val, patience=s.patience,
                         what="SSNN free-run training")
            theta = r.theta
            info.update(iterations=r.iterations, stop_reason=r.stop_reason, loss=r.loss)
        self.theta = theta
        self.fit_info = info

    # ---- JSON --------------------------------------------------------------------------------------
    def _params_to_dict(self) -> dict:
        ss = self.state_space()
        return {"W": [w.tolist() for w in ss["W"]], "b": [v.tolist() for v in ss["b"]] if ss["b"] else None,
                "C": [c.tolist() for c in ss["C"]]}

    def _params_from_dict(self, d: dict) -> None:
        n, l, dd = self._dims(len(self.input_names))
        W = [np.asarray(w, dtype=np.float64) for w in d["W"]]
        C = [np.asarray(c, dtype=np.float64) for c in d["C"]]
        b = [np.asarray(v, dtype=np.float64) for v in d["b"]] if self.settings.bias else [None] * n
        if len(W) != n or len(C) != n or len(b) != n:
            raise ValueError(f"expected weights of {n} states")
        parts = []
        for w, bi, c in zip(W, b, C):
            if w.shape != (l, dd) or c.shape != (l,) or (bi is not None and bi.shape != (l,)):
                raise ValueError(f"state weights {w.shape}/{c.shape}, expected {(l, dd)}/{(l,)}")
            parts += [w.ravel()] + ([bi] if bi is not None else []) + [c]
        self.theta = np.concatenate(parts)
