# Polynomial NARX / second-order Volterra models with FROLS (error reduction ratio) term selection.
"""Polynomial NARX models, linear in their parameters.

``y(t) = sum_k theta_k * phi_k(t)`` where each regressor ``phi_k`` is a product
of lagged normalised inputs ``u_j(t - l)`` and lagged outputs ``y(t - l)`` (the
empty product is the constant). Terms come from a named set of the thesis or
from all monomials up to ``degree``, optionally thinned by forward orthogonal
regression with the error reduction ratio (FROLS); the coefficients are a
least-squares fit. Free-run simulation feeds the simulated output back.

Named regressor sets (all at lag 1, generalised to any number of inputs):

``volterra2``
    Eq. 3.14: full second-order polynomial in ``u_1(t-1) .. u_m(t-1), y(t-1)``
    without ``y(t-1)^2``; with two inputs the 9 terms 1, u1, u2, y, u1^2, u1*u2,
    u1*y, u2^2, u2*y.
``eq4.15`` / ``eq5.1``
    Eq. 4.15 (5 inputs, 22 terms) and eq. 5.1 (4 inputs, 16 terms): constant,
    every input, every square and cross product of inputs, and ``y(t-1)``.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> u = rng.uniform(-1, 1, (400, 1)); y = np.zeros(400)
>>> for t in range(1, 400): y[t] = 0.5 * y[t-1] + u[t-1, 0] - 0.3 * u[t-1, 0] ** 2
>>> m = PolynomialNarx(PolynomialSettings(input_delays=1, output_delays=1)).fit((u, y))
>>> sorted(m.term_names())
['1', 'u1(t-1)', 'u1(t-1)^2', 'y(t-1)']
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..errors import UserInputError
from .base import DynamicModel
from .data import lagged

REGRESSOR_SETS = ("full", "volterra2", "eq4.15", "eq5.1")
DIVERGED = 1e6  # normalised output magnitude taken as a diverged free-run simulation


@dataclass(frozen=True)
class PolynomialSettings:
    """Settings of a polynomial NARX / Volterra model."""

    input_delays: int = 2
    """Number of lags of each input in the ``full`` set: u(t-k) .. u(t-k-input_delays+1)."""
    output_delays: int = 2
    """Number of output lags y(t-1) .. y(t-output_delays) in the ``full`` set."""
    degree: int = 2
    """Highest total degree of a monomial in the ``full`` set."""
    regressors: str = "full"
    """Candidate terms: ``full`` (all monomials) or a thesis set ``volterra2``, ``eq4.15``, ``eq5.1``."""
    selection: str = "frols"
    """``frols`` picks terms by error reduction ratio; ``none`` keeps every candidate."""
    max_terms: int = 20
    """FROLS stops after this many terms."""
    err_tolerance: float = 1e-6
    """FROLS stops when the unexplained share of output energy, 1 - sum(ERR), falls below this."""
    prune_tolerance: float = 1e-5
    """After FROLS, terms are dropped one at a time while dropping one raises the unexplained
    share of output energy by less than this (greedy forward selection can pick a term that
    later ones make redundant); 0 keeps every selected term."""
    input_delay_start: int = 1
    """Smallest input lag k (1: the output reacts one sample after the input)."""
    normalisation: str = "minmax"
    """Signal normalisation kept with the model: ``minmax`` to [-1, 1], ``standard`` or ``none``.
    Terms are monomials of the normalised signals, so only ``none`` gives physical coefficients."""

    def __post_init__(self):
        if self.regressors not in REGRESSOR_SETS:
            raise UserInputError(f"unknown regressor set '{self.regressors}'; expected one of "
                                 f"{', '.join(REGRESSOR_SETS)}", field="regressors")
        if self.selection not in ("frols", "none"):
            raise UserInputError(f"unknown selection '{self.selection}'; expected frols or none",
                                 field="selection")
        for name in ("input_delays", "output_delays", "degree", "max_terms"):
            if int(getattr(self, name)) < 1:
                raise UserInputError(f"{name} must be at least 1", field=name)
        if self.input_delay_start < 0:
            raise UserInputError("input_delay_start must be >= 0", field="input_delay_start")


def candidate_terms(settings: PolynomialSettings, n_inputs: int) -> list[tuple]:
    """Candidate terms; a term is a tuple of factors ``("u", j, lag)`` or ``("y", 0, lag)``."""
    u1 = [("u", j, 1) for j in range(n_inputs)]
    y1 = ("y", 0, 1)
    if settings.regressors == "volterra2":
        base = u1 + [y1]
        terms = [()] + [(f,) for f in base]
        terms += [p for p in itertools.combinations_with_replacement(base, 2) if p != (y1, y1)]
        return terms
    if settings.regressors in ("eq4.15", "eq5.1"):
        return ([()] + [(f,) for f in u1] + [(f, f) for f in u1]
                + list(itertools.combinations(u1, 2)) + [(y1,)])
    k0 = settings.input_delay_start
    base = [("u", j, k0 + i) for j in range(n_inputs) for i in range(settings.input_delays)]
    base += [("y", 0, 1 + i) for i in range(settings.output_delays)]
    terms = []
    for d in range(settings.degree + 1):
        terms += list(itertools.combinations_with_replacement(base, d))
    return terms


def frols(P: np.ndarray, y: np.ndarray, max_terms: int, tol: float) -> tuple[list[int], list[float]]:
    """Forward orthogonal least squares with the error reduction ratio.

    Each step orthogonalises the remaining candidate columns against those
    already chosen (modified Gram-Schmidt) and takes the one explaining the
    largest share of the output energy, ``ERR = (w.y)^2 / ((w.w)(y.y))``.

    Returns
    -------
    selected : list of int
        Column indices in order of selection.
    err : list of float
        Error reduction ratio of each selected column.
    """
    W = np.array(P, dtype=np.float64, copy=True)
    sigma = float(y @ y)
    norms0 = np.einsum("ij,ij->j", W, W)
    selected, err = [], []
    active = np.ones(W.shape[1], dtype=bool)
    for _ in range(min(max_terms, W.shape[1])):
        ww = np.einsum("ij,ij->j", W, W)
        wy = W.T @ y
        ok = active & (ww > 1e-10 * np.maximum(norms0, 1e-300))
        if not ok.any():
            break
        ratio = np.where(ok, wy ** 2 / np.where(ok, ww, 1.0) / sigma, -1.0)
        m = int(np.argmax(ratio))
        selected.append(m)
        err.append(float(ratio[m]))
        active[m] = False
        q = W[:, m].copy()
        W -= np.outer(q, (q @ W) / (q @ q))
        if 1.0 - sum(err) < tol:
            break
    return selected, err


def prune(P: np.ndarray, y: np.ndarray, tol: float) -> list[int]:
    """Backward elimination: indices of the columns of ``P`` kept.

    Repeatedly refits without each column and drops the one whose removal
    raises the residual energy least, while that rise stays below
    ``tol * (y.y)``.
    """
    keep = list(range(P.shape[1]))
    sigma = float(y @ y)

    def resid(cols):
        if not cols:
            return sigma
        th, *_ = np.linalg.lstsq(P[:, cols], y, rcond=None)
        r = y - P[:, cols] @ th
        return float(r @ r)

    base = resid(keep)
    while len(keep) > 1 and tol > 0:
        trials = [(resid([c for c in keep if c != j]), j) for j in keep]
        best, j = min(trials)
        if (best - base) / sigma >= tol:
            break
        keep.remove(j)
        base = best
    return keep


class PolynomialNarx(DynamicModel):
    """Polynomial NARX / second-order Volterra model (see module docstring)."""

    structure = "polynomial"
    Settings = PolynomialSettings

    def __init__(self, settings=None):
        super().__init__(settings)
        self.terms: list[tuple] = []
        self.theta = np.empty(0)
        self.err: list[float] = []

    @property
    def max_lag(self) -> int:
        s = self.settings
        if s.regressors != "full":
            return 1
        return max(s.output_delays, s.input_delay_start + s.input_delays - 1, 1)

    def _n_regressors(self, n_inputs: int) -> int:
        return len(candidate_terms(self.settings, n_inputs))

    @property
    def n_params(self) -> int:
        return int(self.theta.size)

    def term_names(self) -> list[str]:
        """Readable names of the selected terms, e.g. ``m_inj(t-1)*tq_brk(t-1)``."""
        return [_term_name(t, self.input_names, self.output_name) for t in self.terms]

    def _matrix(self, terms, un, yn) -> np.ndarray:
        """Regressor matrix for rows t = max_lag .. N-1 from measured (normalised) signals."""
        start = self.max_lag
        n = un.shape[0] - start
        cols = []
        for term in terms:
            c = np.ones(n)
            for kind, j, lag in term:
                c = c * lagged(un[:, j] if kind == "u" else yn, [lag], start)[:, 0]
            cols.append(c)
        return np.column_stack(cols) if cols else np.empty((n, 0))

    def _fit_n(self, train, validation) -> None:
        n_u = train[0][0].shape[1]
        cands = candidate_terms(self.settings, n_u)
        P = np.vstack([self._matrix(cands, un, yn) for un, yn in train])
        y = np.concatenate([yn[self.max_lag:] for _, yn in train])
        if self.settings.selection == "frols":
            idx, err = frols(P, y, self.settings.max_terms, self.settings.err_tolerance)
            keep = prune(P[:, idx], y, self.settings.prune_tolerance)
            idx, err = [idx[k] for k in keep], [err[k] for k in keep]
        else:
            idx, err = list(range(len(cands))), []
        self.terms = [cands[i] for i in idx]
        self.err = err
        theta, *_ = np.linalg.lstsq(P[:, idx], y, rcond=None)
        if not np.all(np.isfinite(theta)):
            raise UserInputError("the polynomial least-squares fit diverged (non-finite coefficients)")
        self.theta = theta
        self.fit_info = {"term_names": self.term_names(), "err": [float(e) for e in err]}

    def _predict_n(self, un, yn) -> np.ndarray:
        out = yn.copy()
        out[self.max_lag:] = self._matrix(self.terms, un, yn) @ self.theta
        return out

    def _simulate_n(self, un, yn_hist) -> np.ndarray:
        # Group terms by their output factors: sum of theta * (input part) is then one
        # precomputed column per group, so each recursive step is a handful of products.
        n = un.shape[0]
        start = self.max_lag
        groups: dict[tuple, np.ndarray] = {}
        for th, term in zip(self.theta, self.terms):
            ylags = tuple(sorted(lag for kind, _, lag in term if kind == "y"))
            c = np.full(n, th)
            for kind, j, lag in term:
                if kind == "u":
                    c[lag:] *= un[:n - lag, j]
                    c[:lag] = 0.0
            groups[ylags] = groups.get(ylags, 0.0) + c
        keys = list(groups)
        coef = np.column_stack([groups[k] for k in keys]) if keys else np.zeros((n, 0))
        y = np.empty(n)
        y[:start] = yn_hist[:start]
        for t in range(start, n):
            acc = 0.0
            for g, lags in enumerate(keys):
                v = coef[t, g]
                for lag in lags:
                    v *= y[t - lag]
                acc += v
            y[t] = acc
            if not abs(acc) < DIVERGED:
                y[t:] = np.nan
                break
        return y

    def _params_to_dict(self) -> dict:
        return {"terms": [[list(f) for f in t] for t in self.terms], "term_names": self.term_names(),
                "theta": self.theta.tolist(), "err": list(self.err)}

    def _params_from_dict(self, d: dict) -> None:
        self.terms = [tuple((str(k), int(j), int(lag)) for k, j, lag in t) for t in d["terms"]]
        for t in self.terms:
            for kind, j, lag in t:
                if kind not in ("u", "y") or lag < 0 or (kind == "u" and j >= len(self.input_names)):
                    raise ValueError(f"bad term factor {(kind, j, lag)}")
        self.theta = np.asarray(d["theta"], dtype=np.float64)
        if self.theta.shape != (len(self.terms),):
            raise ValueError("theta does not match the terms")
        self.err = [float(e) for e in d.get("err", [])]


def _lag(k: int) -> str:
    return "t" if k == 0 else f"t-{k}"


def _term_name(term: tuple, input_names, output_name) -> str:
    if not term:
        return "1"
    parts = []
    for (kind, j, lag), grp in itertools.groupby(term):
        name = input_names[j] if kind == "u" else output_name
        p = len(list(grp))
        parts.append(f"{name}({_lag(lag)})" + (f"^{p}" if p > 1 else ""))
    return "*".join(parts)
