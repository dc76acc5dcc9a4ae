# Steady-state response surfaces per speed line: cubic polynomials fitted to the settled DoE.
"""Polynomial response models of the settled engine (one set per speed line), as MBC fits them.

Each speed line gets polynomials (cubic when the line has enough points, else quadratic) in the four actuators (normalised to [-1, 1] over the
calibration bounds) for brake torque, the fuel-air equivalence ratio ``phi = 1/lambda_o``,
``log(NOx)`` and ``log(PM)``. Emissions are modelled in log space because they act
multiplicatively (EGR, timing); the fit uses only points that ran at ``lambda_o >= 1`` (richer
points are outside any calibration and would spend the model on smoke). The quality reported is
the 5-fold cross-validated RMSE and R^2 (points the fit did not see), per response.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..signals import ACTUATORS
from .doe import LineData
from .settings import Bounds

#: Modelled responses: name -> (engine output, transform).
RESPONSE_MODELS: dict[str, tuple[str, str]] = {
    "tq_brk": ("tq_brk", "identity"),
    "phi": ("lambda_o", "inverse"),
    "log_nox": ("nox_true", "log"),
    "log_pm": ("pm", "log"),
}
NOX_FLOOR_PPM = 1.0
"""Added to NOx before the log (zero-fuel points)."""
PM_FLOOR_GPH = 1e-3
"""Added to PM before the log."""
MIN_FUEL_FOR_EMISSIONS = 0.5
"""Points below this fuel [mg] are left out of the emission fits (NOx ~ m^0.8 is vertical at 0)."""


def exponents(n_inputs: int, degree: int) -> np.ndarray:
    """Monomial exponent rows of a full polynomial of ``degree`` (constant first)."""
    rows = [tuple([0] * n_inputs)]
    for d in range(1, degree + 1):
        for combo in itertools.combinations_with_replacement(range(n_inputs), d):
            e = [0] * n_inputs
            for c in combo:
                e[c] += 1
            rows.append(tuple(e))
    return np.array(rows, dtype=int)


def transform(name: str, values: np.ndarray) -> np.ndarray:
    """Engine output -> modelled quantity (``phi``, logs)."""
    kind = RESPONSE_MODELS[name][1]
    if kind == "identity":
        return values
    if kind == "inverse":
        return 1.0 / np.maximum(values, 1e-3)
    floor = NOX_FLOOR_PPM if name == "log_nox" else PM_FLOOR_GPH
    return np.log(np.maximum(values, 0.0) + floor)


@dataclass(frozen=True, eq=False)
class Polynomial:
    """A polynomial in normalised actuators ``z = (x - center) / half_span``."""

    exps: np.ndarray
    """Exponents, shape (terms, 4)."""
    coef: np.ndarray
    """Coefficients, shape (terms,)."""
    center: np.ndarray
    """Normalisation centre per actuator."""
    half_span: np.ndarray
    """Normalisation half-span per actuator."""

    def basis(self, x: np.ndarray) -> np.ndarray:
        """Monomials of physical settings ``x`` (rows, ACTUATORS order)."""
        z = (np.atleast_2d(x) - self.center) / self.half_span
        return np.prod(z[:, None, :] ** self.exps[None, :, :], axis=2)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.basis(x) @ self.coef

    def symbolic(self, z):
        """CasADi expression of the polynomial in normalised settings ``z`` (4-vector)."""
        out = 0
        for e, c in zip(self.exps, self.coef):
            term = float(c)
            for k, p in enumerate(e):
                if p:
                    term = term * z[k] ** int(p)
            out = out + term
        return out


def fit_polynomial(x: np.ndarray, y: np.ndarray, bounds: Bounds, degree: int = 3,
                   ridge: float = 1e-8, weights: np.ndarray | None = None) -> Polynomial:
    """(Weighted) least-squares polynomial of ``degree`` (tiny ridge for conditioning)."""
    b = bounds.as_dict()
    lo = np.array([b[a][0] for a in ACTUATORS])
    hi = np.array([b[a][1] for a in ACTUATORS])
    p = Polynomial(exponents(4, degree), np.zeros(0), 0.5 * (lo + hi), 0.5 * (hi - lo))
    a = p.basis(x)
    w = np.ones(len(y)) if weights is None else np.asarray(weights, float)
    aw = a * w[:, None]
    coef = np.linalg.solve(aw.T @ a + ridge * w.sum() * np.eye(a.shape[1]), aw.T @ y)
    return Polynomial(p.exps, coef, p.center, p.half_span)


def _cross_validate(x, y, bounds, degree, folds=5) -> tuple[float, float]:
    """5-fold (interleaved) cross-validated RMSE and R^2 [%]."""
    idx = np.arange(len(y))
    err = np.empty(len(y))
    for f in range(folds):
        test = idx % folds == f
        err[test] = fit_polynomial(x[~test], y[~test], bounds, degree)(x[test]) - y[test]
    ss = float(np.sum((y - y.mean()) ** 2))
    return float(np.sqrt(np.mean(err ** 2))), 100.0 * (1.0 - float(np.sum(err ** 2)) / max(ss, 1e-12))


@dataclass(frozen=True, eq=False)
class LineModels:
    """The response models of one speed line and their cross-validated quality."""

    n_eng: float
    """Speed of the line [rpm]."""
    models: dict
    """Response name -> :class:`Polynomial`."""
    fit: dict
    """Response name -> {"rmse": ..., "r2_percent": ..., "points": ...} (cross-validated)."""

    def predict(self, x: np.ndarray) -> dict:
        """All responses at physical settings ``x`` (rows)."""
        return {k: m(x) for k, m in self.models.items()}


def usable_points(name: str, inputs: np.ndarray, outputs: dict) -> np.ndarray:
    """Points that enter the fit of response ``name`` (lean; emissions also need some fuel)."""
    lean = outputs["lambda_o"] >= 1.0
    return lean & (inputs[:, 0] >= MIN_FUEL_FOR_EMISSIONS) if name.startswith("log_") else lean


def choose_degree(points: int, highest: int = 3) -> int:
    """Highest polynomial degree with at least 2.5 points per coefficient (cubic: 88 points).

    >>> choose_degree(192), choose_degree(48)
    (3, 2)
    """
    for d in range(highest, 0, -1):
        if points >= 2.5 * len(exponents(4, d)):
            return d
    return 1


def fit_line(line: LineData, bounds: Bounds, degree: int | None = None) -> LineModels:
    """Fit every response of :data:`RESPONSE_MODELS` on one speed line.

    Parameters
    ----------
    line : LineData
        The space-filling DoE of the line.
    bounds : Bounds
        Normalisation of the actuators.
    degree : int, optional
        Polynomial degree (default: :func:`choose_degree` of the usable points, per response).
    """
    models, quality = {}, {}
    for name, (out, _) in RESPONSE_MODELS.items():
        use = usable_points(name, line.inputs, line.outputs)
        x, y = line.inputs[use], transform(name, line.outputs[out][use])
        deg = choose_degree(len(y)) if degree is None else degree
        models[name] = fit_polynomial(x, y, bounds, deg)
        rmse, r2 = _cross_validate(x, y, bounds, deg)
        quality[name] = {"rmse": rmse, "r2_percent": r2, "points": int(use.sum()), "degree": deg}
    return LineModels(line.n_eng, models, quality)


def fit_summary(lines: list[LineModels]) -> dict:
    """Per response: worst and mean cross-validated R^2 [%] and mean RMSE over the speed lines."""
    out = {}
    for name in RESPONSE_MODELS:
        r2 = [m.fit[name]["r2_percent"] for m in lines]
        rmse = [m.fit[name]["rmse"] for m in lines]
        out[name] = {"degrees": sorted({m.fit[name]["degree"] for m in lines}),"r2_percent_min": round(min(r2), 3), "r2_percent_mean": round(float(np.mean(r2)), 3),
                     "rmse_mean": round(float(np.mean(rmse)), 5),
                     "unit": {"tq_brk": "Nm", "phi": "-", "log_nox": "ln ppm", "log_pm": "ln g/h"}[name]}
    return out
