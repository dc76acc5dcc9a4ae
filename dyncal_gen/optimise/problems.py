# The thesis's optimisation problems on identified models: fuelling, max torque at fixed fuel, air-path.
"""Problem definitions on top of :mod:`.ocp`.

* ``fuelling`` (eq. 3.5-3.9): minimise the fuel sum with brake torque within a tolerance
  of the demand at every step, mean NOx and mean PM under their limits.
* ``max-torque`` (eq. 3.10-3.12): maximise the torque sum at a fixed fuel trajectory
  under the same emission limits.
* ``airpath`` (eq. 6.4-6.6): minimise w_nox NOx + w_opacity opacity + rate penalties on the
  boost and EGR-rate set-points, m_inj and n_eng imposed.

Tracking is a soft constraint: ``|tq_brk - tq_dem| <= tol + s`` with slack ``s >= 0`` and a
heavy penalty, so a demand the engine cannot give (below motoring, above full load)
shows up as slack to report rather than as an infeasible NLP.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import UserInputError
from . import ocp
from .casadi_models import from_model

#: Calibration bounds of the fuelling study (the test plan's limits; m_inj up to full load).
FUELLING_BOUNDS = {"m_inj": (0.0, 45.0), "soi": (-12.0, 0.0), "egr_pos": (0.0, 80.0), "vgt_pos": (40.0, 100.0)}
#: Air-path set-point bounds (thesis section 6.3: boost 105-300 kPa, EGR rate 0-55 %).
AIRPATH_BOUNDS = {"p_boost_sp": (105.0, 300.0), "egr_rate_sp": (0.0, 55.0)}
#: The thesis's five weight sets (w_nox, w_opacity, w_dboost, w_degr), eq. 6.6.
THESIS_WEIGHT_SETS = ((2.0, 1.0, 0.25, 0.25), (1.5, 1.0, 0.25, 0.25), (1.0, 1.0, 0.2, 0.2),
                      (0.75, 1.0, 0.25, 0.25), (0.5, 1.0, 0.1, 0.1))


@dataclass(frozen=True)
class FuellingSettings:
    """Settings of the fuelling problem."""

    nox_limit: float
    """Mean NOx limit [ppm] (the static maps' EUDC mean in the thesis)."""
    pm_limit: float
    """Mean PM limit [g/h]."""
    torque_tolerance: float = 1.0
    """Allowed |tq_brk - tq_dem| before slack is charged [Nm]."""
    slack_weight: float = 1e3
    """Penalty per Nm of tracking slack, relative to the normalised fuel objective."""
    max_iter: int = 1000
    """IPOPT iteration limit."""
    rate_weight: float = 0.1
    """Penalty on the squared step-to-step change of each normalised decision input: it removes
    the flat directions (soi/EGR/VGT barely matter at light load) that slow IPOPT down, and
    gives the smooth trajectories the inverse identification needs."""


def pick_models(models: list) -> dict:
    """Index models by output name, refusing duplicates."""
    out = {}
    for m in models:
        if m.output_name in out:
            raise UserInputError(f"two models predict {m.output_name}")
        out[m.output_name] = m
    return out


def _need(models: dict, *names):
    for alternatives in names:
        opts = alternatives if isinstance(alternatives, tuple) else (alternatives,)
        if not any(o in models for o in opts):
            raise UserInputError(f"the problem needs a model of {' or '.join(opts)}; the models folder has "
                                 f"{', '.join(sorted(models)) or 'none'}", source="--models")


def _first(models: dict, *names):
    for n in names:
        if n in models:
            return n
    raise KeyError(names)


def bounds_within_training(models: dict, bounds: dict) -> dict:
    """Calibration bounds narrowed to what every model saw in training (no extrapolation)."""
    out = {}
    for name, (lo, hi) in bounds.items():
        for m in models.values():
            if name in m.input_ranges:
                tlo, thi = m.input_ranges[name]
                lo, hi = max(lo, tlo), min(hi, thi)
        if not hi > lo:
            raise UserInputError(f"no common range for {name}: calibration bounds and model training ranges "
                                 "do not overlap")
        out[name] = (lo, hi)
    return out


def check_profile(models: dict, fixed: dict, source: str) -> None:
    """Refuse imposed profiles outside the training range of any model (5 % margin)."""
    for m in models.values():
        for name, arr in fixed.items():
            if name in m.input_ranges:
                lo, hi = m.input_ranges[name]
                w = 0.05 * (hi - lo)
                a = np.asarray(arr, float)
                if a.min() < lo - w or a.max() > hi + w:
                    raise UserInputError(f"{name} spans {a.min():g}..{a.max():g}, outside the training range "
                                         f"{lo:g}..{hi:g} of the {m.output_name} model", source=source,
                                         field=name)


def _steady_history(model, u0: np.ndarray, y_start: float | None, hold: int = 300) -> float:
    """Output of ``model`` after holding the inputs ``u0``: where the engine sits at the start."""
    if y_start is not None:
        return float(y_start)
    u = np.repeat(np.asarray(u0, float).reshape(1, -1), hold, axis=0)
    y_mid = float(np.ravel(model.y_scaling.offset)[0])
    y = model.simulate(u, np.full(model.max_lag, y_mid)) if model.structure != "ssnn" else model.simulate(u, y_mid)
    return float(y[-1])


def _simulate_guess(models: dict, inputs: dict, n: int, start_outputs: dict | None = None) -> dict:
    """Free runs of every model on the guessed inputs from a settled start: a consistent initial
    point for IPOPT, whose first ``max_lag`` samples are also the fixed history of the horizon."""
    out = {}
    for name, m in models.items():
        u = np.column_stack([np.asarray(inputs[c], float) for c in m.input_names])
        y0 = _steady_history(m, u[0], (start_outputs or {}).get(name))
        out[name] = m.simulate(u, np.full(m.max_lag, y0)) if m.structure != "ssnn" else m.simulate(u, y0)
    return out


def fuelling(models_list: list, n_eng, tq_dem, settings: FuellingSettings, guess: dict | None = None,
             bounds: dict | None = None, source: str = "--trajectory") -> ocp.Solution:
    """Minimum fuel with torque tracking and mean-emission limits over one horizon."""
    models = pick_models(models_list)
    _need(models, "tq_brk", ("nox_true", "nox"), "pm")
    nox_name = _first(models, "nox_true", "nox")
    used = {k: models[k] for k in ("tq_brk", nox_name, "pm")}
    n = len(tq_dem)
    fixed = {"n_eng": np.asarray(n_eng, float)}
    check_profile(used, fixed, source)
    free = bounds_within_training(used, bounds or FUELLING_BOUNDS)
    g_in = dict(guess or {})
    g_in.setdefault("m_inj", np.clip((np.asarray(tq_dem) + 20.0) / 6.0, *free["m_inj"]))
    g_in.setdefault("soi", np.full(n, np.mean(free["soi"])))
    g_in.setdefault("egr_pos", np.full(n, free["egr_pos"][0] + 0.25 * np.ptp(free["egr_pos"])))
    g_in.setdefault("vgt_pos", np.full(n, np.mean(free["vgt_pos"])))
    # the engine starts settled at the first demand: torque history = demand, emissions settled
    g_out = _simulate_guess(used, {**g_in, **fixed}, n, {"tq_brk": float(tq_dem[0])})
    spec = ocp.InputSpec(free=free, fixed=fixed)
    cms = {k: from_model(m) for k, m in used.items()}
    tr = ocp.transcribe(cms, spec, n, y_init=g_out, input_guess=g_in, output_guess=g_out)
    nlp = tr.nlp
    tq = tr.outputs["tq_brk"]
    k0 = used["tq_brk"].max_lag          # samples before k0 are the fixed (settled) history
    m_tr = n - k0
    slack0 = np.maximum(0.0, np.abs(g_out["tq_brk"][k0:] - tq_dem[k0:]) - settings.torque_tolerance)
    slack = nlp.variable("tracking_slack", 1, m_tr, lb=0.0, init=slack0.reshape(1, -1))
    err = tq[:, k0:] - ca.DM(np.asarray(tq_dem[k0:], float).reshape(1, -1))
    nlp.constrain("tracking_low", err + slack, -settings.torque_tolerance, np.inf)
    nlp.constrain("tracking_high", err - slack, -np.inf, settings.torque_tolerance)
    # an emission model may extrapolate below zero: the optimiser must not buy fuel with that.
    # Only where the initial point already complies: a start far outside these bounds leaves
    # IPOPT badly conditioned on long horizons.
    for name in (nox_name, "pm"):
        k = used[name].max_lag
        ok = np.flatnonzero(np.asarray(g_out[name])[k:] >= 0.0)
        if ok.size:
            nlp.constrain(f"{name}_nonnegative", tr.outputs[name][:, k:][:, ok.tolist()], 0.0, np.inf)
    lo, hi = free["m_inj"]
    fuel_n = ca.sum2(tr.phys["m_inj"]) / (n * (hi - lo))
    objective = fuel_n + settings.slack_weight * ca.sum2(slack) / n / 100.0
    for name, (lo_b, hi_b) in free.items():
        z = (tr.phys[name] - lo_b) / (0.5 * (hi_b - lo_b))
        objective = objective + settings.rate_weight * ca.sumsqr(z[:, 1:] - z[:, :-1]) / n
    # torque within tolerance costs nothing; every Nm beyond it costs slack_weight / 100 per step
    constraints = {"nox_mean": (ca.sum2(tr.outputs[nox_name]) / n, settings.nox_limit),
                   "pm_mean": (ca.sum2(tr.outputs["pm"]) / n, settings.pm_limit)}
    sol = ocp.solve(tr, objective, constraints, max_iter=settings.max_iter)
    sol.outputs["tracking_slack"] = np.maximum(0.0, np.abs(sol.outputs["tq_brk"] - tq_dem)
                                               - settings.torque_tolerance)
    sol.outputs.setdefault("nox", sol.outputs.get(nox_name))
    return sol


def fuelling_segments(models_list: list, n_eng, tq_dem, settings: FuellingSettings, n_segments: int,
                      bounds: dict | None = None) -> dict:
    """The thesis's segment mode: N sequential NLPs of M steps, each starting where the last ended.

    Each segment carries the emission limits as its own means (as the thesis did), so the
    whole-cycle means meet them too; returns the concatenated trajectories and per-segment stats.
    """
    n = len(tq_dem)
    if n_segments < 1 or n // n_segments < 20:
        raise UserInputError(f"{n_segments} segments of {n} steps leave fewer than 20 steps each",
                             source="--segments")
    edges = np.linspace(0, n, n_segments + 1).astype(int)
    parts, stats = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sol = fuelling(models_list, np.asarray(n_eng)[a:b], np.asarray(tq_dem)[a:b], settings, bounds=bounds)
        parts.append(sol)
        stats.append({"steps": int(b - a), "status": sol.status, "seconds": round(sol.seconds, 3),
                      "iterations": sol.iterations, "objective": sol.objective})
    cat = lambda d, k: np.concatenate([getattr(p, d)[k] for p in parts])  # noqa: E731
    return {"segments": stats, "inputs": {k: cat("inputs", k) for k in parts[0].inputs},
            "outputs": {k: cat("outputs", k) for k in parts[0].outputs},
            "seconds": float(sum(p.seconds for p in parts)),
            "success": all(p.success for p in parts),
            "n_variables": int(sum(p.n_variables for p in parts))}
