# The map optimisation: one sparse NLP (CasADi/IPOPT) over every grid cell, with smoothness coupling.
"""Minimum-fuel settings for every cell of the speed x torque grid.

Every feasible cell ``c`` has the four actuators as variables (normalised to [-1, 1]). The cost
is the weighted fuel over the cells plus a smoothness penalty: the squared second differences
of the normalised soi, EGR and VGT maps along both axes (a ramp is free, a kink or a
checkerboard costs). Constraints, on the bias-corrected response models
``f(x_c) + b_c`` (``b_c`` = measured - modelled at the last verification on the engine):

* torque: ``tq_brk = tq_c`` (equality);
* smoke: ``phi = 1/lambda_o <= 1/lambda_min`` (slacked; a cell that needs slack cannot make its
  torque above the smoke limit and is marked infeasible);
* ``pointwise``: ``log NOx <= log limit`` at every part-load cell (and ``log PM`` if a PM limit
  is given); the full-load region (above ``full_load_fraction`` of the speed's full-load torque)
  runs at the smoke limit only, as production full-load calibrations do;
* ``cycle-weighted``: ``sum_c w_c NOx_c <= limit`` and ``sum_c w_c PM_c <= limit`` with ``w_c``
  the cycle's residence time in each cell (CAGE's sum optimisation); cells the cycle never
  visits keep the point-wise NOx limit ``outside_nox_limit_ppm`` so the map is sane off-cycle.

Emission constraints carry slacks with an exact (L1) penalty, so an infeasible limit still
solves and the slack says by how much it cannot be met.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..signals import ACTUATORS
from .models import LineModels
from .settings import StaticSettings

SMOKE_PENALTY = 1e4
"""Penalty per unit of smoke-limit slack (phi) [mg]: large, torque above the smoke limit is out."""
EMISSION_PENALTY = 300.0
"""Penalty per unit of log-NOx / log-PM slack or relative cycle-total slack [mg]."""
SLACK_TOL = 1e-3
"""Slack above this counts as a violated constraint."""


@dataclass(frozen=True, eq=False)
class Corrections:
    """Per-cell affine corrections of the response models from engine measurements.

    At cell ``(i, j)`` the corrected response is ``model(z) + offset + gradient . (z - anchor)``
    in normalised actuator units: a first-order modifier, estimated from the measurements
    near the cell's last verified setting ``anchor``.
    """

    offset: dict
    """Response name -> (speeds, torques) additive correction at the anchor."""
    gradient: dict
    """Response name -> (speeds, torques, 4) correction of the model gradient."""
    anchor: np.ndarray
    """(speeds, torques, 4) normalised settings the corrections were taken at."""

    @classmethod
    def zero(cls, names, ns: int, nt: int) -> "Corrections":
        """No correction (the models as fitted)."""
        return cls({k: np.zeros((ns, nt)) for k in names}, {k: np.zeros((ns, nt, 4)) for k in names},
                   np.zeros((ns, nt, 4)))

    def at(self, name: str, i: int, j: int, z):
        """Correction of ``name`` at cell (i, j) for normalised settings ``z`` (numpy or CasADi)."""
        g = self.gradient[name][i, j]
        out = float(self.offset[name][i, j])
        for k in range(4):
            if g[k] != 0.0:
                out = out + float(g[k]) * (z[k] - float(self.anchor[i, j, k]))
        return out


@dataclass(frozen=True, eq=False)
class Solution:
    """Result of one grid optimisation."""

    x: np.ndarray
    """Settings, shape (speeds, torques, 4) in ACTUATORS order (NaN at infeasible cells)."""
    predicted: dict
    """Response name -> (speeds, torques) bias-corrected model prediction at ``x``."""
    smoke_slack: np.ndarray
    """(speeds, torques) slack of the smoke constraint (phi units)."""
    nox_slack: np.ndarray
    """(speeds, torques) slack of the point-wise NOx constraint (log units)."""
    pm_slack: np.ndarray
    """(speeds, torques) slack of the point-wise PM constraint (log units)."""
    cycle_slack: dict
    """``{"nox": relative slack, "pm": relative slack}`` of the cycle totals (cycle-weighted)."""
    status: str
    """IPOPT return status."""
    iterations: int
    """IPOPT iterations."""


def _lo_hi(settings: StaticSettings) -> tuple[np.ndarray, np.ndarray]:
    b = settings.bounds.as_dict()
    return np.array([b[a][0] for a in ACTUATORS]), np.array([b[a][1] for a in ACTUATORS])


def initial_guess(models: list[LineModels], torques: np.ndarray, settings: StaticSettings) -> np.ndarray:
    """A start for IPOPT: mid-range soi/EGR/VGT and the fuel the torque model says meets the cell."""
    lo, hi = _lo_hi(settings)
    x = np.empty((len(models), len(torques), 4))
    base = np.array([0.0, -6.0, 10.0, 60.0])
    for i, lm in enumerate(models):
        for j, tq in enumerate(torques):
            xc = base.copy()
            xc[0] = 10.0
            for _ in range(30):  # Newton on fuel: torque is nearly affine in it
                t0 = lm.models["tq_brk"](xc)[0]
                t1 = lm.models["tq_brk"](xc + [0.1, 0, 0, 0])[0]
                slope = max((t1 - t0) / 0.1, 1.0)
                xc[0] = np.clip(xc[0] + (tq - t0) / slope, lo[0], hi[0])
            x[i, j] = xc
    return x


def optimise_grid(models: list[LineModels], torques: np.ndarray, feasible: np.ndarray,
                  corr: Corrections, weights: np.ndarray, settings: StaticSettings,
                  x0: np.ndarray, limited: np.ndarray | None = None,
                  radius: float | None = None) -> Solution:
    """Solve the grid NLP (see the module docstring).

    Parameters
    ----------
    models : list of LineModels
        One per speed breakpoint.
    torques : array
        Torque breakpoints [Nm].
    feasible : bool array (speeds, torques)
        Cells to optimise; the others are left NaN (filled later).
    corr : Corrections
        Per-cell corrections of the models from the engine measurements so far.
    weights : array (speeds, torques)
        Cycle residence-time weights (sum 1); used by ``cycle-weighted``.
    settings : StaticSettings
        Variant, limits, smoothing.
    x0 : array (speeds, torques, 4)
        Start point (physical).
    limited : bool array (speeds, torques), optional
        Cells where point-wise emission limits apply (default all; the full-load region is
        left to the smoke limit, as production calibrations do).
    radius : float, optional
        Trust region: soi, EGR and VGT stay within this (normalised units) of ``x0``, so the
        measured-minus-modelled corrections taken at ``x0`` stay valid where the step lands.
    """
    import casadi as ca

    lo, hi = _lo_hi(settings)
    center, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    ns, nt = feasible.shape
    cells = [(i, j) for i in range(ns) for j in range(nt) if feasible[i, j]]
    index = {c: k for k, c in enumerate(cells)}
    nc = len(cells)
    z = ca.SX.sym("z", 4, nc)
    cycle = settings.variant == "cycle-weighted"
    w = np.asarray(weights, float)
    visited = w > 0
    limited = np.ones((ns, nt), bool) if limited is None else np.asarray(limited, bool)
    fuel_w = np.full((ns, nt), 1.0 / max(nc, 1))
    if cycle and w[feasible].sum() > 0:
        fuel_w = 0.5 * np.where(feasible, w, 0.0) / w[feasible].sum() + 0.5 / max(nc, 1)

    # slacks: smoke per cell, NOx per cell, PM per cell, cycle NOx, cycle PM
    s_smoke = ca.SX.sym("s_smoke", nc)
    s_nox = ca.SX.sym("s_nox", nc)
    s_pm = ca.SX.sym("s_pm", nc)
    s_cyc = ca.SX.sym("s_cyc", 2)
    g, lbg, ubg = [], [], []
    cost = 0
    resp = {}
    log_nox_lim = np.log(settings.nox_limit)
    outside_lim = np.log(settings.outside_nox_limit_ppm)
    pm_lim = settings.pm_limit
    nox_total, pm_total = 0, 0
    # one CasADi function per speed line (built once, inlined per cell in C++: fast to build)
    zs = ca.SX.sym("zs", 4)
    line_fn = {i: ca.Function(f"line{i}", [zs], [ca.vertcat(*(models[i].models[n].symbolic(zs) for n in
                                                                 ("tq_brk", "phi", "log_nox", "log_pm")))])
               for i in sorted({c[0] for c in cells})}
    for k, (i, j) in enumerate(cells):
        zc = z[:, k]
        r = line_fn[i](zc)
        tq = r[0] + corr.at("tq_brk", i, j, zc)
        phi = r[1] + corr.at("phi", i, j, zc)
        lnox = r[2] + corr.at("log_nox", i, j, zc)
        lpm = r[3] + corr.at("log_pm", i, j, zc)
        m_inj = zc[0] * half[0] + center[0]
        cost += fuel_w[i, j] * (m_inj + settings.pm_weight * ca.exp(lpm))
        g.append((tq - torques[j]) / 100.0)
        lbg.append(0.0)
        ubg.append(0.0)
        g.append(phi - s_smoke[k])
        lbg.append(-np.inf)
        ubg.append(1.0 / settings.lambda_min)
        if limited[i, j] and (not cycle or not visited[i, j]):
            g.append(lnox - s_nox[k])
            lbg.append(-np.inf)
            ubg.append(log_nox_lim if not cycle else outside_lim)
        if limited[i, j] and not cycle and pm_lim is not None:
            g.append(lpm - s_pm[k])
            lbg.append(-np.inf)
            ubg.append(np.log(pm_lim))
        if cycle and visited[i, j]:
            nox_total += w[i, j] * (ca.exp(lnox) - 1.0)
            pm_total += w[i, j] * ca.exp(lpm)
    if cycle:
        g.append(nox_total / settings.nox_limit - s_cyc[0])
        lbg.append(-np.inf)
        ubg.append(1.0)
        g.append(pm_total / settings.pm_limit - s_cyc[1])
        lbg.append(-np.inf)
        ubg.append(1.0)

    smooth = 0
    n_terms = 0
    for a in (1, 2, 3):  # soi, egr_pos, vgt_pos
        for (i, j) in cells:
            for di, dj in ((1, 0), (0, 1)):
                c0, c2 = (i - di, j - dj), (i + di, j + dj)
                if c0 in index and c2 in index:
                    d2 = z[a, index[c0]] - 2 * z[a, index[(i, j)]] + z[a, index[c2]]
                    smooth += d2 ** 2
                    n_terms += 1
    if n_terms:
        cost += settings.smoothing * smooth / n_terms * 3.0
    cost += SMOKE_PENALTY * ca.sum1(s_smoke) / max(nc, 1) + EMISSION_PENALTY * (
        ca.sum1(s_nox) + ca.sum1(s_pm)) / max(nc, 1) + EMISSION_PENALTY * ca.sum1(s_cyc)

    v = ca.vertcat(ca.reshape(z, -1, 1), s_smoke, s_nox, s_pm, s_cyc)
    z0 = ((np.array([x0[i, j] for i, j in cells]) - center) / half).clip(-1, 1)
    v0 = np.concatenate([z0.reshape(-1), np.zeros(3 * nc + 2)])
    zlo, zhi = -np.ones((nc, 4)), np.ones((nc, 4))
    if radius is not None:
        zlo[:, 1:] = np.maximum(-1.0, z0[:, 1:] - radius)
        zhi[:, 1:] = np.minimum(1.0, z0[:, 1:] + radius)
    lbv = np.concatenate([zlo.reshape(-1), np.zeros(3 * nc + 2)])
    ubv = np.concatenate([zhi.reshape(-1), np.full(3 * nc + 2, np.inf)])
    nlp = {"x": v, "f": cost, "g": ca.vertcat(*g)}
    opts = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "max_iter": 3000, "tol": 1e-8,
                                           "acceptable_tol": 1e-6}}
    solver = ca.nlpsol("static_grid", "ipopt", nlp, opts)
    sol = solver(x0=v0, lbx=lbv, ubx=ubv, lbg=np.array(lbg), ubg=np.array(ubg))
    stats = solver.stats()
    vv = np.asarray(sol["x"]).reshape(-1)
    zs = vv[:4 * nc].reshape(nc, 4)  # casadi reshapes column-major: column k = cell k
    x = np.full((ns, nt, 4), np.nan)
    slacks = {name: np.zeros((ns, nt)) for name in ("smoke", "nox", "pm")}
    for k, (i, j) in enumerate(cells):
        x[i, j] = zs[k] * half + center
        slacks["smoke"][i, j] = vv[4 * nc + k]
        slacks["nox"][i, j] = vv[5 * nc + k]
        slacks["pm"][i, j] = vv[6 * nc + k]
    predicted = predict_grid(models, x, corr)
    return Solution(x, predicted, slacks["smoke"], slacks["nox"], slacks["pm"],
                    {"nox": float(vv[7 * nc]), "pm": float(vv[7 * nc + 1])},
                    str(stats.get("return_status")), int(stats.get("iter_count", 0)))


def predict_grid(models: list[LineModels], x: np.ndarray, corr: Corrections | None = None) -> dict:
    """(Corrected) model responses at settings ``x`` (speeds, torques, 4); NaN where x is."""
    ns, nt, _ = x.shape
    names = list(models[0].models)
    out = {name: np.full((ns, nt), np.nan) for name in names}
    for i, lm in enumerate(models):
        ok = np.isfinite(x[i, :, 0])
        if ok.any():
            for name, val in lm.predict(x[i, ok]).items():
                out[name][i, ok] = val
            if corr is not None:
                p = lm.models[names[0]]
                for j in np.flatnonzero(ok):
                    z = (x[i, j] - p.center) / p.half_span
                    for name in names:
                        out[name][i, j] += corr.at(name, i, j, z)
    return out
