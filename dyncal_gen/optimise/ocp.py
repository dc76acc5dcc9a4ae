# Optimal control problems over a trajectory, transcribed into one sparse NLP for IPOPT.
"""Whole-horizon NLPs on identified models (thesis eq. 3.5-3.12 and 6.4-6.6).

Transcription: every model output sample is a decision variable tied to its model by
an equality constraint (input-output NARX: ``y(t) = f(r(t))`` with lagged inputs and
outputs inside ``r``; state-space SSNN: multiple shooting ``x(t+1) = f(x(t), u(t))``,
the simultaneous form of the thesis's chapter 6). The problem is built directly as
CasADi SX (each step's model inlined), which keeps both building it and evaluating its
exact Hessian cheap for thousands of steps. Decision inputs are normalised to [-1, 1]
over their calibration bounds; model outputs are decision variables in the model's own
normalised units.

Examples
--------
>>> nlp = NLP()
>>> x = nlp.variable("x", 2, lb=-1.0, ub=1.0, init=0.0)
>>> nlp.constrain("sum", x[0] + x[1], 1.0, 1.0)
>>> nlp.minimise((x[0] - 1) ** 2 + x[1] ** 2)
>>> sol = nlp.solve()
>>> bool(sol.success), [round(v, 6) for v in sol.x[:2]]
(True, [1.0, 0.0])
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import UserInputError
from .casadi_models import IOModel, StateModel


@dataclass
class NLPResult:
    """Raw outcome of :meth:`NLP.solve`."""

    success: bool
    status: str
    seconds: float
    iterations: int
    x: np.ndarray
    objective: float
    lam_g: np.ndarray
    lam_x: np.ndarray


class NLP:
    """A small builder for one sparse NLP: variables with bounds, constraints, objective."""

    def __init__(self, sym=ca.MX):
        self.sym = sym
        self._x, self._lbx, self._ubx, self._x0 = [], [], [], []
        self._g, self._lbg, self._ubg = [], [], []
        self._f = sym(0)
        self._names: dict = {}
        self._offset = 0
        self._g_blocks: dict = {}
        self._g_offset = 0
        self._hessian_terms: list = []
        self.structured_hessian = False
        self.function_options: dict = {}
        """Options of the generated functions (e.g. JIT compilation with the host gcc)."""
        """True: the transcription declared every nonlinearity through
        :meth:`add_hessian_term`, and IPOPT gets that Hessian instead of CasADi's."""

    def variable(self, name: str, rows: int, cols: int = 1, lb=-np.inf, ub=np.inf, init=0.0) -> ca.SX:
        """A (rows x cols) block of decision variables."""
        v = self.sym.sym(name, rows, cols)
        n = rows * cols
        self._x.append(ca.vec(v))
        self._lbx.append(np.broadcast_to(np.asarray(lb, float).reshape(-1, order="F") if np.ndim(lb) else lb, (n,)))
        self._ubx.append(np.broadcast_to(np.asarray(ub, float).reshape(-1, order="F") if np.ndim(ub) else ub, (n,)))
        self._x0.append(np.broadcast_to(np.asarray(init, float).reshape(-1, order="F") if np.ndim(init) else init, (n,)))
        self._names[name] = (self._offset, rows, cols)
        self._offset += n
        return v

    def set_initial(self, name: str, value) -> None:
        """Replace the initial guess of a variable block."""
        i = list(self._names).index(name)
        n = self._names[name][1] * self._names[name][2]
        self._x0[i] = np.broadcast_to(np.asarray(value, float).reshape(-1, order="F") if np.ndim(value) else value, (n,))

    def value(self, x: np.ndarray, name: str) -> np.ndarray:
        """The block ``name`` of a solution vector, in its (rows, cols) shape."""
        off, r, c = self._names[name]
        return np.asarray(x[off:off + r * c]).reshape((r, c), order="F")

    def constrain(self, name: str, expr, lb, ub) -> None:
        """lb <= expr <= ub (element-wise; scalars broadcast)."""
        e = ca.vec(expr if isinstance(expr, self.sym) else self.sym(expr))
        n = e.numel()
        self._g_blocks[name] = (self._g_offset, n)
        self._g_offset += n
        self._g.append(e)
        self._lbg.append(np.broadcast_to(np.asarray(lb, float).reshape(-1, order="F") if np.ndim(lb) else lb, (n,)))
        self._ubg.append(np.broadcast_to(np.asarray(ub, float).reshape(-1, order="F") if np.ndim(ub) else ub, (n,)))

    def add_hessian_term(self, block: str, R, f_small: ca.Function) -> None:
        """Declare constraints ``block`` = ``y - f_small(R[:, t])`` (one per column of ``R``), with
        ``R`` affine in the decision variables: their Lagrangian Hessian is
        ``-sum_t lam_t A_t' H_f(r_t) A_t``, assembled from the small function's own Hessian."""
        self._hessian_terms.append((block, R, f_small))

    def _objective_hessian(self, x) -> ca.DM:
        """Upper triangle of the objective's Hessian, which must be constant (linear or quadratic
        objective, e.g. fuel plus rate penalties); refused otherwise."""
        h = ca.Function("hf", [x], [ca.triu(ca.hessian(self._f, x)[0])])
        rng = np.random.default_rng(0)
        a, b = h(rng.standard_normal(x.numel())), h(rng.standard_normal(x.numel()))
        if float(ca.norm_inf(a - b)) > 1e-9 * (1.0 + float(ca.norm_inf(a))):
            raise ValueError("structured Hessian: the objective is not quadratic")
        return ca.DM(a)

    def _hessian_function(self, x) -> ca.Function:
        """Upper-triangular Lagrangian Hessian from the declared terms plus the objective's constant
        Hessian (every other constraint must be linear)."""
        import scipy.sparse as sps

        lam_f = self.sym.sym("lam_f")
        lam_g = self.sym.sym("lam_g", self._g_offset)
        p = self.sym.sym("p", 0)
        rows, cols, parts, n_local = [], [], [], 0
        locals_ = []
        for block, R, f_small in self._hessian_terms:
            n_r, M = R.shape
            # R = A x + c: each regressor is one scaled decision variable or a constant
            A = ca.Function("A", [x], [ca.jacobian(ca.vec(R), x)])(np.zeros(x.numel()))
            A = _dm_to_scipy(A)
            var = np.full(n_r * M, -1)
            coef = np.zeros(n_r * M)
            Acsr = A.tocsr()
            for k in range(n_r * M):
                lo, hi = Acsr.indptr[k], Acsr.indptr[k + 1]
                if hi - lo > 1:
                    raise ValueError("structured Hessian: a regressor mixes several variables")
                if hi > lo:
                    var[k], coef[k] = Acsr.indices[lo], Acsr.data[lo]
            r = ca.SX.sym("r", n_r)
            lam = ca.SX.sym("lam")
            Hs = ca.hessian(f_small(r), r)[0]
            iu = [(i, j) for j in range(n_r) for i in range(j + 1)]
            hf = ca.Function("hf", [r, lam], [ca.vertcat(*[-lam * Hs[i, j] for i, j in iu])])
            off, n = self._g_blocks[block]
            if n != M:
                raise ValueError(f"structured Hessian: block {block} has {n} rows for {M} regressor columns")
            HF = hf.map(M)(R, ca.reshape(lam_g[off:off + n], 1, n))
            parts.append(ca.vec(HF))
            I = np.array([i for i, _ in iu])
            J = np.array([j for _, j in iu])
            k_i = (np.arange(M)[:, None] * n_r + I[None, :]).ravel()     # regressor index of each entry
            k_j = (np.arange(M)[:, None] * n_r + J[None, :]).ravel()
            gi, gj = var[k_i], var[k_j]
            keep = (gi >= 0) & (gj >= 0)
            local = n_local + np.arange(M * len(iu))
            rows.extend(zip(np.minimum(gi, gj)[keep].tolist(), np.maximum(gi, gj)[keep].tolist()))
            cols.extend(local[keep].tolist())
            locals_.extend((coef[k_i] * coef[k_j])[keep].tolist())
            n_local += M * len(iu)
        entries = sorted(set(rows), key=lambda rc: (rc[1], rc[0]))   # column-major, as CasADi stores
        index = {rc: k for k, rc in enumerate(entries)}
        P = sps.csr_matrix((locals_, ([index[rc] for rc in rows], cols)), shape=(len(entries), n_local))
        nz = ca.mtimes(_scipy_to_dm(P), ca.vertcat(*parts))
        sp = ca.Sparsity.triplet(x.numel(), x.numel(), [rc[0] for rc in entries], [rc[1] for rc in entries])
        H = self.sym(sp, nz) + lam_f * self._objective_hessian(x)
        return ca.Function("hess_lag", [x, p, lam_f, lam_g], [H],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"], self.function_options)

    def minimise(self, f) -> None:
        self._f = f if isinstance(f, self.sym) else self.sym(f)

    @property
    def n_variables(self) -> int:
        return self._offset

    @property
    def n_constraints(self) -> int:
        return int(sum(g.numel() for g in self._g))

    def solve(self, max_iter: int = 1000, print_level: int = 0, tol: float = 1e-6,
              warm: "NLPResult | None" = None) -> NLPResult:
        """Solve with IPOPT (exact Hessian, MUMPS); ``warm`` gives a primal-dual warm start."""
        x = ca.vertcat(*self._x)
        g = ca.vertcat(*self._g) if self._g else self.sym(0, 1)
        opts = {"print_time": print_level > 0, "ipopt": {"print_level": print_level, "sb": "yes", "max_iter": max_iter,
                                               "tol": tol, "acceptable_tol": 1e-4, "mu_strategy": "adaptive"}}
        args = dict(x0=np.concatenate(self._x0), lbx=np.concatenate(self._lbx), ubx=np.concatenate(self._ubx),
                    lbg=np.concatenate(self._lbg) if self._g else [], ubg=np.concatenate(self._ubg) if self._g else [])
        if warm is not None:
            opts["ipopt"].update(warm_start_init_point="yes", warm_start_bound_push=1e-6,
                                 warm_start_mult_bound_push=1e-6, mu_init=1e-4)
            args.update(x0=warm.x, lam_g0=warm.lam_g, lam_x0=warm.lam_x)
        opts.update(self.function_options)
        with _InTempDir():
            if self.structured_hessian:
                opts["hess_lag"] = self._hessian_function(x)
            solver = ca.nlpsol("ocp", "ipopt", {"x": x, "f": self._f, "g": g}, opts)
        t0 = time.perf_counter()
        res = solver(**args)
        seconds = time.perf_counter() - t0
        st = solver.stats()
        return NLPResult(bool(st.get("success", False)), str(st.get("return_status", "unknown")), seconds,
                         int(st.get("iter_count", -1)), np.ravel(np.asarray(res["x"])), float(res["f"]),
                         np.ravel(np.asarray(res["lam_g"])), np.ravel(np.asarray(res["lam_x"])))


def jit_options() -> dict:
    """Compile the NLP's functions with the host C compiler when there is one: the MX virtual
    machine costs ~7x more per Hessian evaluation than the compiled code."""
    import shutil
    import tempfile

    if shutil.which("gcc") is None:
        return {}
    tmp = tempfile.gettempdir()
    return {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "compiler": "gcc", "directory": tmp}}


class _InTempDir:
    """Run the NLP build in a private temporary folder: CasADi's JIT writes its C sources to the
    working directory, and a killed run must not leave them in the user's folder."""

    def __enter__(self):
        import os
        import tempfile

        self._old = os.getcwd()
        self._tmp = tempfile.TemporaryDirectory(prefix="dyncal-jit-")
        os.chdir(self._tmp.name)
        return self

    def __exit__(self, *exc):
        import os

        os.chdir(self._old)
        self._tmp.cleanup()


def _dm_to_scipy(m):
    import scipy.sparse as sps

    m = ca.DM(m)
    sp = m.sparsity()
    colind, row = np.asarray(sp.colind()), np.asarray(sp.row())
    return sps.csc_matrix((np.asarray(m.nonzeros()), row, colind), shape=m.shape)


def _scipy_to_dm(a):
    a = a.tocsc()
    sp = ca.Sparsity(a.shape[0], a.shape[1], a.indptr.tolist(), a.indices.tolist())
    return ca.DM(sp, a.data.tolist())


@dataclass(frozen=True)
class InputSpec:
    """Which model inputs the optimiser chooses (with bounds) and which follow a profile.

    >>> InputSpec(free={"soi": (-12.0, 0.0)}, fixed={"n_eng": [1500.0] * 10}).free_names
    ('soi',)
    """

    free: dict
    """Name -> (lower, upper) physical bounds of each decision input."""
    fixed: dict
    """Name -> array (one value per step) of each imposed input (n_eng, or m_inj in air-path)."""

    @property
    def free_names(self) -> tuple:
        return tuple(self.free)


@dataclass
class Transcription:
    """The symbolic pieces of one horizon."""

    nlp: NLP
    phys: dict
    """Input name -> physical expression (1 x N SX) or array."""
    outputs: dict
    """Output name -> physical expression (1 x N SX)."""
    n_steps: int
    output_blocks: dict = field(default_factory=dict)
    """Output name -> NLP variable block name."""


def _row(v, N):
    if isinstance(v, (ca.SX, ca.MX)):
        return v
    return ca.DM(np.asarray(v, float).reshape(1, N))


def _lagged(row, lag: int, start: int, N: int):
    """row[t - lag] for t = start .. N-1, held at row[0] before t = 0."""
    lo = start - lag
    if lo >= 0:
        return row[:, lo:N - lag]
    return ca.horzcat(ca.repmat(row[:, 0], 1, -lo), row[:, 0:N - lag])


def _io_output(tr: Transcription, name: str, model: IOModel, y_init, guess) -> ca.SX:
    N, start = tr.n_steps, model.max_lag
    un = [(_row(tr.phys[n], N) - model.u_offset[j]) / model.u_scale[j] for j, n in enumerate(model.inputs)]
    g = np.zeros(N - start) if guess is None else (np.asarray(guess, float)[start:] - model.y_offset) / model.y_scale
    block = f"y_{name}"
    yv = tr.nlp.variable(block, 1, N - start, init=g.reshape(1, -1))
    hist = ((np.asarray(y_init, float)[:start] - model.y_offset) / model.y_scale).reshape(1, start)
    yn = ca.horzcat(ca.DM(hist), yv)
    R = ca.vertcat(*[_lagged(un[j] if kind == "u" else yn, lag, start, N) for kind, j, lag in model.regressors])
    if model.layers is None or tr.nlp.structured_hessian:
        tr.nlp.constrain(f"model_{name}", yv - model.f.map(N - start)(R), 0.0, 0.0)
        if tr.nlp.structured_hessian:
            tr.nlp.add_hessian_term(f"model_{name}", R, model.f)
    else:
        _lifted_network(tr.nlp, name, model.layers, R, yv)
    tr.output_blocks[name] = block
    return yn * model.y_scale + model.y_offset


def _lifted_network(nlp: NLP, name: str, layers, R, yv) -> None:
    """y = W_o tanh(... tanh(W_1 R + b_1) ...) + b_o with every pre-activation a variable.

    Each nonlinearity then acts on one variable, so the Hessian of the Lagrangian is
    diagonal in the lifted variables and building it stays cheap for any horizon; the
    price is linear constraints with the weights, which are sparse across time.
    """
    M = R.shape[1]
    h_num = np.asarray(ca.Function("guess", [ca.vertcat(*nlp._x)], [R])(np.concatenate(nlp._x0)), float)
    h = R
    for k, (W, b, act) in enumerate(layers[:-1]):
        a_num = W @ h_num + b[:, None]
        A = nlp.variable(f"a{k}_{name}", W.shape[0], M, init=a_num)
        nlp.constrain(f"layer{k}_{name}", A - (ca.mtimes(ca.DM(W), h) + ca.repmat(ca.DM(b), 1, M)), 0.0, 0.0)
        h, h_num = ca.tanh(A), np.tanh(a_num)
    W, b, _ = layers[-1]
    nlp.constrain(f"model_{name}", yv - (ca.mtimes(ca.DM(W), h) + float(b[0])), 0.0, 0.0)


def _ss_output(tr: Transcription, name: str, model: StateModel, y0: float, guess_x) -> ca.SX:
    N, n = tr.n_steps, model.n_states
    un = ca.vertcat(*[(_row(tr.phys[nm], N) - model.u_offset[j]) / model.u_scale[j]
                      for j, nm in enumerate(model.inputs)])
    block = f"x_{name}"
    X = tr.nlp.variable(block, n, N, init=0.0 if guess_x is None else guess_x)
    tr.nlp.constrain(f"shooting_{name}", X[:, 1:] - model.step.map(N - 1)(X[:, :-1], un[:, :-1]), 0.0, 0.0)
    y0n = (y0 - model.y_offset) / model.y_scale
    tr.nlp.constrain(f"start_{name}", X[0, 0], y0n, y0n)
    tr.output_blocks[name] = block
    return X[0, :] * model.y_scale + model.y_offset


def transcribe(models: dict, spec: InputSpec, n_steps: int, y_init: dict,
               input_guess: dict | None = None, output_guess: dict | None = None,
               state_guess: dict | None = None, structured_hessian: bool = True) -> Transcription:
    """Decision inputs, model outputs and model constraints of one horizon.

    With ``structured_hessian`` (input-output models only, every other expression of the
    problem linear) IPOPT's Hessian is assembled from each model's small per-step Hessian,
    which keeps the KKT system as narrow-banded as the lag window and its evaluation cheap.
    """
    nlp = NLP()
    nlp.structured_hessian = structured_hessian and all(isinstance(m, IOModel) for m in models.values())
    nlp.function_options = jit_options()
    phys = {}
    for name, (lo, hi) in spec.free.items():
        g = 0.0
        if input_guess and name in input_guess:
            g = np.clip((np.asarray(input_guess[name], float) - lo) / (0.5 * (hi - lo)) - 1.0, -1, 1).reshape(1, -1)
        z = nlp.variable(f"u_{name}", 1, n_steps, lb=-1.0, ub=1.0, init=g)
        phys[name] = lo + (z + 1.0) * (0.5 * (hi - lo))
    for name, arr in spec.fixed.items():
        arr = np.asarray(arr, float)
        if arr.shape != (n_steps,):
            raise UserInputError(f"profile of {name} has {arr.size} samples, expected {n_steps}")
        phys[name] = arr
    tr = Transcription(nlp, phys, {}, n_steps)
    for out_name, model in models.items():
        missing = [n for n in model.inputs if n not in phys]
        if missing:
            raise UserInputError(f"model of {out_name} takes {', '.join(missing)}, which the problem neither "
                                 "optimises nor imposes")
        if isinstance(model, IOModel):
            guess = None if output_guess is None else output_guess.get(out_name)
            tr.outputs[out_name] = _io_output(tr, out_name, model, y_init[out_name], guess)
        else:
            guess = None if state_guess is None else state_guess.get(out_name)
            tr.outputs[out_name] = _ss_output(tr, out_name, model, float(np.ravel(y_init[out_name])[0]), guess)
    return tr


@dataclass
class Solution:
    """What an optimisation returns."""

    status: str
    success: bool
    seconds: float
    iterations: int
    n_variables: int
    n_constraints: int
    objective: float
    inputs: dict
    outputs: dict
    constraints: dict
    """Name -> {value, limit, margin} at the solution."""
    raw: NLPResult | None = None


def solve(tr: Transcription, objective, constraints: dict, max_iter: int = 1000, print_level: int = 0,
          warm: NLPResult | None = None) -> Solution:
    """Add the reported ``constraints`` (name -> (expression, upper limit)), solve, evaluate everything."""
    nlp = tr.nlp
    for name, (expr, limit) in constraints.items():
        nlp.constrain(name, expr, -np.inf, limit)
    nlp.minimise(objective)
    res = nlp.solve(max_iter=max_iter, print_level=print_level, warm=warm)
    x = ca.vertcat(*nlp._x)
    names = [("in", k) for k, v in tr.phys.items() if isinstance(v, (ca.SX, ca.MX))]
    exprs = [tr.phys[k] for _, k in names]
    names += [("out", k) for k in tr.outputs]
    exprs += list(tr.outputs.values())
    names += [("con", k) for k in constraints]
    exprs += [e for e, _ in constraints.values()]
    vals = ca.Function("report", [x], exprs)(res.x)
    vals = [vals] if len(exprs) == 1 else vals
    inputs = {k: np.asarray(v, float) for k, v in tr.phys.items() if not isinstance(v, (ca.SX, ca.MX))}
    outputs, cons = {}, {}
    for (kind, k), v in zip(names, vals):
        arr = np.ravel(np.asarray(v, float))
        if kind == "in":
            inputs[k] = arr
        elif kind == "out":
            outputs[k] = arr
        else:
            limit = float(constraints[k][1])
            cons[k] = {"value": float(arr[0]), "limit": limit, "margin": float(limit - arr[0])}
    return Solution(res.status, res.success, res.seconds, res.iterations, nlp.n_variables, nlp.n_constraints,
                    res.objective, inputs, outputs, cons, res)
