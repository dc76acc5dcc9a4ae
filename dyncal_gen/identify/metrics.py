# Fit metrics as the thesis defines them: R^2 (eq. 2.36), best fit / NRMSE (eq. 2.37), RMSE.
"""Model quality measures.

All three compare a measured output ``y`` with a model output ``yhat`` of the
same length; the thesis reports them for free-run simulation on validation data.

Examples
--------
>>> import numpy as np
>>> y = np.array([1.0, 2.0, 3.0]); yhat = np.array([1.0, 2.0, 4.0])
>>> round(r2(y, yhat), 6)          # 1 - 1/2
0.5
>>> round(fit_percent(y, yhat), 4)  # 100 * (1 - 1/sqrt(2))
29.2893
>>> round(rmse(y, yhat), 6)         # sqrt(1/3)
0.57735
"""

from __future__ import annotations

import math

import numpy as np


def _pair(y, yhat):
    y = np.asarray(y, dtype=np.float64).reshape(-1)
    yhat = np.asarray(yhat, dtype=np.float64).reshape(-1)
    if y.shape != yhat.shape:
        raise ValueError(f"measured ({y.size}) and model ({yhat.size}) outputs differ in length")
    return y, yhat


def r2(y, yhat) -> float:
    """Coefficient of determination ``1 - ||y - yhat||^2 / ||y - mean(y)||^2`` (a fraction, not %)."""
    y, yhat = _pair(y, yhat)
    den = float(np.sum((y - y.mean()) ** 2))
    num = float(np.sum((y - yhat) ** 2))
    if not math.isfinite(num):
        return -math.inf
    return 1.0 - num / den if den > 0 else (1.0 if num == 0 else -math.inf)


def fit_percent(y, yhat) -> float:
    """Best fit (NRMSE) in % ``100 * (1 - ||y - yhat|| / ||y - mean(y)||)``; MATLAB compare's fit."""
    y, yhat = _pair(y, yhat)
    den = float(np.linalg.norm(y - y.mean()))
    num = float(np.linalg.norm(y - yhat))
    if not math.isfinite(num):
        return -math.inf
    return 100.0 * (1.0 - num / den) if den > 0 else (100.0 if num == 0 else -math.inf)


def rmse(y, yhat) -> float:
    """Root-mean-square error in the output's unit."""
    y, yhat = _pair(y, yhat)
    return float(np.sqrt(np.mean((y - yhat) ** 2)))


def scores(y, yhat) -> dict:
    """``{"r2", "fit_percent", "rmse", "n_samples"}`` for one output (r2 as a fraction)."""
    return {"r2": r2(y, yhat), "fit_percent": fit_percent(y, yhat), "rmse": rmse(y, yhat),
            "n_samples": int(np.size(y))}
