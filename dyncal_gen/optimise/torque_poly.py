# The thesis's one-state polynomial torque model (eq. 4.15 / 4.16) for dynamic programming.
"""Eq. 4.15: torque(k+1) = second-order polynomial of the five inputs at k (without the
state) + theta_21 torque(k): 22 parameters, fitted by least squares on data normalised to
[-1, 1]. Because the state enters linearly and alone, the model is its own one-state
state-space form (eq. 4.16) and :class:`~dyncal_gen.optimise.dp.AffineStateModel` runs it.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> u = rng.uniform(-1, 1, (500, 5)); y = np.zeros(501)
>>> for k in range(500): y[k + 1] = 0.3 + 0.5 * u[k, 0] - 0.1 * u[k, 0] * u[k, 4] + 0.6 * y[k]
>>> m = TorqueModel.fit_normalised(u, y)
>>> bool(abs(m.theta[21] - 0.6) < 1e-9)
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from ..errors import UserInputError
from .dp import AffineStateModel

#: Inputs of eq. 4.15 in the thesis's order u1..u5.
INPUTS = ("m_inj", "vgt_pos", "egr_pos", "soi", "n_eng")

#: Normalisation ranges (physical min, max -> -1, 1), after the thesis's section 4.3.1,
#: mapped to this project's units and the passenger-1.5l EUDC envelope.
DEFAULT_RANGES = {"tq_brk": (-30.0, 170.0), "m_inj": (0.0, 35.0), "soi": (-12.0, 0.0),
                  "egr_pos": (0.0, 80.0), "vgt_pos": (40.0, 100.0), "n_eng": (800.0, 2100.0)}


def _terms(u: np.ndarray) -> np.ndarray:
    """Regressors of eq. 4.15 without the state: 1, u_i, u_i^2, u_i u_j (i < j): 21 columns."""
    cols = [np.ones(u.shape[1:])]
    cols += [u[i] for i in range(5)]
    cols += [u[i] ** 2 for i in range(5)]
    cols += [u[i] * u[j] for i, j in combinations(range(5), 2)]
    return np.stack(cols)


@dataclass
class TorqueModel:
    """Fitted eq. 4.15 model with its normalisation."""

    theta: np.ndarray
    """theta_0..theta_20 for the input terms, theta_21 for the state."""
    ranges: dict = field(default_factory=lambda: dict(DEFAULT_RANGES))
    """Physical (min, max) of torque and each input, mapped to [-1, 1]."""

    @staticmethod
    def normalise(x, lo_hi):
        lo, hi = lo_hi
        return 2.0 * (np.asarray(x, float) - lo) / (hi - lo) - 1.0

    @staticmethod
    def denormalise(z, lo_hi):
        lo, hi = lo_hi
        return (np.asarray(z, float) + 1.0) * 0.5 * (hi - lo) + lo

    @classmethod
    def fit_normalised(cls, u: np.ndarray, y: np.ndarray, ranges: dict | None = None) -> "TorqueModel":
        """Least squares on normalised inputs ``u`` (N x 5) and torque ``y`` (N + 1 or N)."""
        n = len(u) if len(y) == len(u) + 1 else len(u) - 1
        A = np.column_stack([_terms(u[:n].T).T, y[:n]])
        theta, *_ = np.linalg.lstsq(A, y[1:n + 1], rcond=None)
        return cls(theta, dict(ranges or DEFAULT_RANGES))

    @classmethod
    def fit_log(cls, log: dict, ranges: dict | None = None) -> "TorqueModel":
        """Fit on a test-bed log (canonical columns).

        The engine's torque answers the fuel of the same sample (the test bed logs inputs
        and outputs together), so the regression pairs torque(k) with inputs(k) and
        torque(k-1): in eq. 4.15's indexing, u(k) is the control applied over the interval
        that ends with the torque sample x(k+1).
        """
        ranges = dict(ranges or DEFAULT_RANGES)
        missing = [c for c in (*INPUTS, "tq_brk") if c not in log]
        if missing:
            raise UserInputError(f"log lacks column(s) {', '.join(missing)} for the eq. 4.15 model")
        u = np.column_stack([cls.normalise(log[c], ranges[c]) for c in INPUTS])
        y = cls.normalise(log["tq_brk"], ranges["tq_brk"])
        return cls.fit_normalised(u[1:], y, ranges)

    def state_model(self) -> AffineStateModel:
        """The one-state form x(k+1) = c(u(k), n(k)) + theta_21 x(k) (eq. 4.16) for DP.

        ``u`` holds the four gridded inputs (m_inj, vgt_pos, egr_pos, soi) and ``n`` the
        stage's normalised speed.
        """
        th = self.theta[:21]

        def c(u, n):
            full = np.concatenate([u, np.full((1, u.shape[1]), n)])
            return th @ _terms(full)

        return AffineStateModel(c, float(self.theta[21]))

    def simulate_normalised(self, u: np.ndarray, y0: float) -> np.ndarray:
        """Free-run simulation on normalised inputs (N x 5), y(0) = y0; returns y(0..N-1)."""
        out = np.empty(len(u))
        out[0] = y0
        th, a = self.theta[:21], self.theta[21]
        terms = th @ _terms(u.T)
        for k in range(len(u) - 1):
            out[k + 1] = terms[k] + a * out[k]
        return out

    def best_fit(self, log: dict) -> float:
        """Free-run best fit (NRMSE, eq. 2.37) in percent on a log."""
        u = np.column_stack([self.normalise(log[c], self.ranges[c]) for c in INPUTS])
        y = self.normalise(log["tq_brk"], self.ranges["tq_brk"])
        yhat = self.simulate_normalised(np.vstack([u[1:], u[-1:]]), y[0])
        return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / np.linalg.norm(y - y.mean())))
