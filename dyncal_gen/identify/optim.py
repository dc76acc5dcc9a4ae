# Training loops shared by the free-run structures: Levenberg-Marquardt and L-BFGS on residuals.
"""Least-squares training of free-run (output-error) models.

A structure supplies ``residuals(theta)`` (simulated minus measured, all
experiments stacked) and ``jacobian(theta) -> (r, J)`` with ``J = dr/dtheta``
of the *free-run* simulation (each structure computes it by propagating
output/state sensitivities through its recursion). The loops here only do
the damped Gauss-Newton (Levenberg-Marquardt) or L-BFGS steps, keep the best
parameters and stop early when a validation score stops improving.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import UserInputError


@dataclass
class TrainResult:
    """Outcome of a training run."""

    theta: np.ndarray
    """Parameters kept (best on validation if given, else last accepted)."""
    loss: float
    """Training loss 0.5 * (r.r + l2 * theta.theta) of the kept parameters."""
    iterations: int
    """Iterations (epochs) done."""
    stop_reason: str
    """Why training stopped."""
    history: list = field(default_factory=list)
    """Training loss after each iteration."""
    best_validation: float | None = None
    """Best validation score (lower is better), if validation was given."""


def _loss(r, theta, l2) -> float:
    with np.errstate(all="ignore"):
        v = 0.5 * float(r @ r) + 0.5 * l2 * float(theta @ theta)
    return v if math.isfinite(v) else math.inf


class _EarlyStop:
    """Tracks the best validation score and the patience left."""

    def __init__(self, validation, patience, theta):
        self.validation = validation
        self.patience = patience
        self.best_theta = theta.copy()
        self.best = validation(theta) if validation else None
        self.bad = 0

    def update(self, theta) -> bool:
        """Record ``theta``; True when training should stop."""
        if not self.validation:
            self.best_theta = theta.copy()
            return False
        v = self.validation(theta)
        if v < self.best:
            self.best, self.best_theta, self.bad = v, theta.copy(), 0
        else:
            self.bad += 1
        return self.bad >= self.patience


def levenberg_marquardt(residuals: Callable, jacobian: Callable, theta0: np.ndarray, iterations: int,
                        l2: float = 0.0, validation: Callable | None = None, patience: int = 20,
                        mu0: float = 1e-2, what: str = "training") -> TrainResult:
    """Levenberg-Marquardt: ``(J'J + l2 I + mu I) d = -(J'r + l2 theta)``, mu x0.1 on success, x10 on failure.

    A trial step whose simulation is not finite counts as a failure (the model
    left its stable region); a non-finite loss at the start is a diverged run.
    """
    theta = np.asarray(theta0, dtype=np.float64).copy()
    r, J = jacobian(theta)
    loss = _loss(r, theta, l2)
    if not math.isfinite(loss):
        raise UserInputError(f"{what} diverged: the loss at the initial parameters is not finite")
    stop = _EarlyStop(validation, patience, theta)
    mu, hist, reason, it = mu0, [], "iterations", 0
    eye = np.eye(theta.size)
    for it in range(1, iterations + 1):
        g = J.T @ r + l2 * theta
        H = J.T @ J + l2 * eye
        accepted = False
        while mu < 1e12:
            try:
                step = np.linalg.solve(H + mu * eye, -g)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            cand = theta + step
            new_loss = _loss(residuals(cand), cand, l2)
            if new_loss < loss:
                theta, loss, accepted = cand, new_loss, True
                mu = max(mu * 0.1, 1e-12)
                break
            mu *= 10.0
        hist.append(loss)
        if not accepted:
            reason = "no further decrease (damping at its limit)"
            break
        if stop.update(theta):
            reason = "early stop on validation"
            break
        if float(np.linalg.norm(g)) < 1e-12 * max(1.0, loss):
            reason = "gradient vanished"
            break
        r, J = jacobian(theta)
    kept = stop.best_theta if validation else theta
    return TrainResult(kept, _loss(residuals(kept), kept, l2), it, reason, hist, stop.best)


def lbfgs(residuals: Callable, jacobian: Callable, theta0: np.ndarray, iterations: int, l2: float = 0.0,
          validation: Callable | None = None, patience: int = 20, what: str = "training") -> TrainResult:
    """L-BFGS (SciPy's L-BFGS-B, unbounded) on 0.5*||r||^2 with the exact free-run gradient J'r."""
    theta0 = np.asarray(theta0, dtype=np.float64).copy()
    r0, _ = jacobian(theta0)
    if not math.isfinite(_loss(r0, theta0, l2)):
        raise UserInputError(f"{what} diverged: the loss at the initial parameters is not finite")
    stop = _EarlyStop(validation, patience, theta0)
    hist = []

    def fun(th):
        r, J = jacobian(th)
        v = _loss(r, th, l2)
        if not math.isfinite(v):
            return 1e300, np.zeros_like(th)
        return v, J.T @ r + l2 * th

    def callback(intermediate_result):
        hist.append(float(intermediate_result.fun))
        if stop.update(intermediate_result.x):
            raise StopIteration

    import scipy.optimize  # imported here: it costs half a second at CLI start-up

    res = scipy.optimize.minimize(fun, theta0, jac=True, method="L-BFGS-B", callback=callback,
                                  options={"maxiter": int(iterations), "maxcor": 20})
    kept = stop.best_theta if validation else np.asarray(res.x)
    loss = _loss(residuals(kept), kept, l2)
    if not math.isfinite(loss):
        raise UserInputError(f"{what} diverged: the loss is not finite after L-BFGS")
    return TrainResult(kept, loss, int(res.nit), str(res.message), hist, stop.best)
