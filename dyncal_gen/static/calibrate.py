# `dyncal static` end to end: DoE on the engine, response models, grid NLP, verification, filled maps.
"""The conventional static calibration (thesis section 2.2.1; MATLAB MBC/CAGE style).

1. Speed x torque grid over the engine envelope (speed idle..rated; torque from the lowest
   motoring torque to the highest smoke-limited full-load torque).
2. A scrambled Sobol steady-state DoE per speed line on the settled FMU, polynomial response
   models (:mod:`.models`).
3. One NLP over all cells (:mod:`.optimise`): minimum fuel at the cell's torque under the
   variant's emission limits, with a smoothness penalty.
4. Verification on the settled FMU with the fuel corrected by secant to meet the torque
   (:mod:`.verify`). The measured-minus-modelled residuals near each cell give it a first-order
   correction (value and slope) and the NLP is solved again inside a shrinking trust region,
   three or four rounds, so the maps meet their limits on the engine, not only on the models.
5. Safeguards an engineer applies before releasing a map: a cell whose last setting missed a
   limit on the engine takes its best earlier setting that met it; a cell that never met it
   gets a short multi-start compass search on the engine itself.
6. Cells no setting reaches (above smoke-limited full load, below motoring) are marked, filled
   from their neighbours (:func:`.grid.fill_infeasible`) and listed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..controllers.common import Port
from ..controllers.lookup import Axis, LookupMap
from ..errors import UserInputError
from ..signals import ACTUATORS
from .doe import RESPONSES, LineData, run_doe
from .grid import fill_infeasible, residence_weights
from .models import RESPONSE_MODELS, fit_line, fit_summary, transform, usable_points
from .optimise import SLACK_TOL, Corrections, initial_guess, optimise_grid
from .settings import DEFAULT_SPEEDS, ENGINE_SPEEDS, StaticSettings
from .verify import verify_cells

MIN_ROUNDS, MAX_ROUNDS = 3, 4
"""Optimise-verify rounds: at least three, more while the engine still misses a limit."""
LIMIT_TOL = 0.01
"""Relative tolerance of the verified limits (measurement on the engine vs the limit)."""
INFEASIBLE_TOL = 5e-3
"""Emission slack (log or relative units) above which a limit counts as not met."""
FAIL_FAST_TOL = float(np.log(2.0))
"""Slack on the first solve above which the run stops at once: the models say the limit is
missed by more than a factor of two, beyond what the corrections from the engine can rescue."""
MEASURED_FAIL_TOL = 0.10
"""After the last round, a limit the engine misses by more than this (relative) is an error."""
CORRECTION_BANDWIDTH = 0.3
"""Gaussian distance (normalised units) over which measurements inform a cell's correction."""
CORRECTION_RIDGE = 0.05
"""Ridge on the slope of the corrections, relative to the total weight of the data."""
OWN_WEIGHT = 20.0
"""Weight of the cell's own latest measurement in its correction."""
TRUST_RADIUS = 0.4
"""Trust region of the second round (normalised soi/EGR/VGT), halved every round after."""
FULL_LOAD_MARGIN_NM = 2.0
"""Cells within this of the modelled full-load torque are left to the verification to decide."""

VARIANT_TAGS = {"pointwise": "pointwise", "cycle-weighted": "cycle_weighted"}


@dataclass(frozen=True, eq=False)
class StaticResult:
    """Maps and the record of how they were made."""

    maps: dict
    """Actuator -> :class:`~dyncal_gen.controllers.LookupMap` over (n_eng, tq_dem)."""
    set_name: str
    """Name of the ECU set (``static_pointwise`` / ``static_cycle_weighted``)."""
    report: dict
    """Grid, fit, filled cells, verification figures (JSON-ready)."""


def speed_axis(engine: str, settings: StaticSettings) -> np.ndarray:
    """Speed breakpoints: even from idle to rated."""
    lo, hi = settings.speed_range or ENGINE_SPEEDS.get(str(engine), DEFAULT_SPEEDS)
    if not 0 < lo < hi:
        raise UserInputError(f"expected idle < rated speed, got {lo:g}..{hi:g} rpm", source="--speed-range")
    return np.linspace(lo, hi, settings.grid[0])


def _full_load(models, lines, settings: StaticSettings, seed: int) -> np.ndarray:
    """Smoke-limited full-load torque per speed line.

    A dense search on the models, but never more than 5 % above the best torque measured at
    the smoke limit (the models extrapolate where the DoE had few lean points).
    """
    from .doe import sobol_plan

    pts = sobol_plan(4096, settings.bounds, seed + 99991)
    pts[:512, 0] = settings.bounds.m_inj[1]  # full fuel is where full load usually sits
    out = []
    for lm, line in zip(models, lines):
        p = lm.predict(pts)
        ok = p["phi"] <= 1.0 / settings.lambda_min
        modelled = float(p["tq_brk"][ok].max()) if ok.any() else -np.inf
        lean = line.outputs["lambda_o"] >= settings.lambda_min
        measured = float(line.outputs["tq_brk"][lean].max()) if lean.any() else -np.inf
        out.append(min(modelled, measured + 0.05 * abs(measured)))
    return np.array(out)


def _limit_errors(sol, cells_of, settings: StaticSettings, speeds, torques, cycle_name: str,
                  tol: float = None):
    """Raise UserInputError naming the emission constraint the NLP could not meet, and by how much."""
    tol = INFEASIBLE_TOL if tol is None else tol
    if settings.variant == "cycle-weighted":
        for key, lim, unit, opt in (("nox", settings.nox_limit, "ppm", "--nox-limit"),
                                    ("pm", settings.pm_limit, "g/h", "--pm-limit")):
            s = sol.cycle_slack[key]
            if s > tol:
                raise UserInputError(
                    f"cycle mean {key.upper()} limit {lim:g} {unit} cannot be met on the {cycle_name} "
                    f"(lowest reachable about {lim * (1 + s):.4g} {unit}, over by {lim * s:.3g} {unit})",
                    source=opt)
    for key, slack, lim, unit, opt in (
            ("NOx", sol.nox_slack, settings.nox_limit if settings.variant == "pointwise"
             else settings.outside_nox_limit_ppm, "ppm", "--nox-limit"),
            ("PM", sol.pm_slack, settings.pm_limit, "g/h", "--pm-limit")):
        bad = (slack > tol) & cells_of
        if bad.any():
            i, j = np.unravel_index(np.argmax(np.where(bad, slack, -1)), slack.shape)
            reach = lim * np.exp(slack[i, j])
            raise UserInputError(
                f"point-wise {key} limit {lim:g} {unit} cannot be met at {int(bad.sum())} of "
                f"{int(cells_of.sum())} cells (worst {speeds[i]:.0f} rpm / {torques[j]:.1f} Nm: lowest "
                f"reachable about {reach:.4g} {unit}, over by {reach - lim:.3g} {unit})", source=opt)


def calibrate(fmu, engine: str, settings: StaticSettings, progress=None) -> StaticResult:
    """Make the four speed x torque maps for ``engine`` (its FMU at ``fmu``).

    Parameters
    ----------
    fmu : path
        Engine FMU (settled-point measurements run on it).
    engine : str
        Engine name (speed envelope, provenance).
    settings : StaticSettings
        Grid, variant, limits, DoE.
    progress : callable, optional
        Called with one-line progress messages.
    """
    from ..cycles import operating_trajectory

    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    b = settings.bounds
    speeds = speed_axis(engine, settings)
    ns, nt = settings.grid
    traj = operating_trajectory(settings.cycle)

    # 1-2: DoE and models. Zero-fuel points give the motoring torque of every speed line.
    motoring_pts = [[0.0, -6.0, 0.0, v] for v in (b.vgt_pos[1], 0.5 * sum(b.vgt_pos), b.vgt_pos[0])]
    say(f"DoE: {settings.doe.points_per_speed} Sobol points x {ns} speed lines on the settled engine")
    lines = run_doe(fmu, speeds, b, settings.doe, settings.seed,
                    extra={i: motoring_pts for i in range(ns)})
    t_doe = time.perf_counter() - t0
    models = [fit_line(line, b) for line in lines]
    fit = fit_summary(models)
    motoring = np.array([line.outputs["tq_brk"][line.inputs[:, 0] == 0.0].max() for line in lines])
    full_load = _full_load(models, lines, settings, settings.seed)
    tq_lo = float(np.floor(motoring.min()))
    tq_hi = float(np.ceil(full_load.max()))
    torques = np.linspace(tq_lo, tq_hi, nt)

    below = torques[None, :] < motoring[:, None]
    above = torques[None, :] > full_load[:, None] - FULL_LOAD_MARGIN_NM
    feasible = ~(below | above)
    reason = np.where(below, "below motoring", np.where(above, "above smoke-limited full load", ""))
    limited = torques[None, :] <= settings.full_load_fraction * full_load[:, None]
    weights = residence_weights(speeds, torques, traj.n_eng, traj.tq_dem)
    # cells carrying a limit of their own: all part-load cells (pointwise), the part-load cells
    # the cycle never visits (cycle-weighted)
    cell_limited = limited if settings.variant == "pointwise" else limited & ~(weights > 0)

    corr = Corrections.zero(RESPONSE_MODELS, ns, nt)
    x0 = initial_guess(models, torques, settings)
    rounds = []
    history = []
    seen = [LineData(float(n), np.zeros((0, 4)), {k: np.zeros(0) for k in RESPONSES}, np.zeros(0))
            for n in speeds]
    for rnd in range(MAX_ROUNDS):
        t_round = time.perf_counter()
        radius = None if rnd == 0 else TRUST_RADIUS * 0.5 ** (rnd - 1)
        sol = optimise_grid(models, torques, feasible, corr, weights, settings, x0, limited, radius)
        smoke = feasible & (sol.smoke_slack > SLACK_TOL)
        if smoke.any():  # torque not reachable above the smoke limit: out of the envelope
            feasible &= ~smoke
            reason = np.where(smoke, "above smoke-limited full load", reason)
            sol = optimise_grid(models, torques, feasible, corr, weights, settings, x0, limited, radius)
        if rnd == 0:  # a limit missed by far on the models will not be rescued by the corrections
            _limit_errors(sol, feasible & limited, settings, speeds, torques, settings.cycle, FAIL_FAST_TOL)
        slopes = np.full((ns, nt), 6.0)
        for i, lm in enumerate(models):
            ok = feasible[i]
            if ok.any():
                dx = sol.x[i, ok].copy()
                dx[:, 0] += 0.2
                slopes[i, ok] = np.maximum((lm.models["tq_brk"](dx) - lm.models["tq_brk"](sol.x[i, ok])) / 0.2, 1.0)
        t_verify = time.perf_counter()
        xc, meas, reached = verify_cells(fmu, speeds, torques, sol.x, slopes, b.m_inj[1],
                                         settings.torque_tolerance_nm, settings.doe)
        missed = feasible & ~reached
        if missed.any():  # the fuel limit or zero fuel stopped the secant short of the torque
            fuel_limited = missed & (xc[..., 0] >= b.m_inj[1] - 1e-9)
            reason = np.where(fuel_limited, "above full load (fuel limit)",
                              np.where(missed, "torque not reached on the engine", reason))
            feasible &= ~missed
        for i in range(ns):  # every verified point so far joins the line's data for the corrections
            ok = feasible[i]
            seen[i] = LineData(seen[i].n_eng, np.vstack([seen[i].inputs, xc[i, ok]]),
                               {k: np.concatenate([seen[i].outputs[k], meas[k][i, ok]]) for k in RESPONSES},
                               np.zeros(len(seen[i].inputs) + int(ok.sum())))
        history.append((xc.copy(), {k: v.copy() for k, v in meas.items()}, feasible.copy()))
        t_corr = time.perf_counter()
        corr = local_corrections(models, lines, seen, xc, meas, feasible)
        t_end = time.perf_counter()
        x0 = np.where(feasible[..., None], xc, x0)
        rounds.append({"round": rnd + 1, "ipopt_status": sol.status, "ipopt_iterations": sol.iterations,
                       "max_abs_torque_correction_nm": round(float(np.abs(corr.offset["tq_brk"][feasible]).max()), 3),
                       "max_abs_log_nox_correction": round(float(np.abs(corr.offset["log_nox"][feasible]).max()), 4)})
        # judged as the release will be: each cell's best measured setting so far
        _, best_meas, _ = best_measured(history, feasible, cell_limited, settings)
        checks = verified_limits(best_meas, feasible, limited, weights, settings)
        rounds[-1]["limits_met_on_engine"] = all(c["met"] for c in checks.values())
        rounds[-1]["seconds"] = {"optimise": round(t_verify - t_round, 3), "verify": round(t_corr - t_verify, 3),
                                 "corrections": round(t_end - t_corr, 3)}
        say(f"round {rnd + 1}: IPOPT {sol.status} ({sol.iterations} it), {int(feasible.sum())} cells verified, "
            f"limits on the engine: {'all met' if rounds[-1]['limits_met_on_engine'] else 'not all met yet'}")
        if rnd + 1 >= MIN_ROUNDS and rounds[-1]["limits_met_on_engine"]:
            break

    xc, meas, replaced = best_measured(history, feasible, cell_limited, settings)
    repaired = _repair(fmu, speeds, torques, xc, meas, slopes, feasible, cell_limited, settings)
    if repaired:
        say(f"on-engine search at {len(repaired)} cells that still missed a limit")
    checks = verified_limits(meas, feasible, limited, weights, settings)
    missed = _measured_errors(checks, meas, feasible & limited, settings, speeds, torques)
    for m in missed:
        say(f"warning: {m['limit']} missed at cell {m['cell']} ({m['value']:g}); limit relaxed there")
    x_final = np.where(feasible[..., None], xc, np.nan)
    values = {a: fill_infeasible(x_final[..., k], feasible) for k, a in enumerate(ACTUATORS)}
    values["m_inj"] = np.where(reason == "below motoring", 0.0, values["m_inj"])  # fuel cut
    filled = [[int(i), int(j)] for i, j in zip(*np.nonzero(~feasible))]

    verified = _verification(meas, feasible, weights, torques, xc, settings)
    verified["limits"] = checks
    verified["cells_from_earlier_rounds"] = [[int(i), int(j)] for i, j in replaced]
    verified["cells_searched_on_engine"] = [[int(i), int(j)] for i, j in repaired]
    verified["roughness"] = roughness(values, feasible, settings)
    verified["limit_relaxed_cells"] = missed
    tag = VARIANT_TAGS[settings.variant]
    report = {
        "engine": str(engine), "variant": settings.variant, "grid": [ns, nt], "cycle": settings.cycle,
        "speed_axis_rpm": [round(float(v), 3) for v in speeds],
        "torque_axis_nm": [round(float(v), 3) for v in torques],
        "limits": _limits(settings),
        "doe": {"points": int(sum(len(line.inputs) for line in lines)), "per_speed_line": settings.doe.points_per_speed,
                "seed": settings.seed, "seconds": round(t_doe, 3),
                "max_abs_settle_drift_nm": round(float(max(np.abs(line.drift).max() for line in lines)), 4)},
        "model_fit": fit,
        "envelope": {"motoring_torque_nm": [round(float(v), 3) for v in motoring],
                     "full_load_torque_nm": [round(float(v), 3) for v in full_load]},
        "filled_cells": {"count": len(filled), "cells": filled,
                         "reasons": {f"{i},{j}": str(reason[i, j]) for i, j in filled},
                         "fill": "nearest feasible cell along the torque axis (fuel cut below motoring)"},
        "rounds": rounds, "verification": verified,
        "cells": {"weights": _grid_list(weights, 6), "feasible": feasible.astype(int).tolist(),
                  "limited": limited.astype(int).tolist(),
                  "measured": {k: _grid_list(np.where(feasible, meas[k], np.nan), 4)
                               for k in ("tq_brk", "lambda_o", "nox_true", "pm")}},
    }
    maps = make_maps(values, speeds, torques, settings, tag, report)
    return StaticResult(maps, f"static_{tag}", report)


def _repair(fmu, speeds, torques, xc, meas, slopes, feasible, limited, settings: StaticSettings) -> list:
    """Compass search on the engine at the cells whose best measurement still misses a limit.

    Updates ``xc`` and ``meas`` in place where the search found a better setting that meets the
    torque; returns the cells searched.
    """
    from .verify import repair_cells

    cells = [(int(i), int(j)) for i, j in zip(*np.nonzero(feasible))
             if not _cell_ok(meas, i, j, limited[i, j], settings)]
    if not cells:
        return []
    pointwise = settings.variant == "pointwise"
    nox_cell = settings.nox_limit if pointwise else settings.outside_nox_limit_ppm
    limits = {(i, j): {"nox": nox_cell if limited[i, j] else None,
                       "pm": settings.pm_limit if pointwise and limited[i, j] else None,
                       "lambda": settings.lambda_min} for i, j in cells}
    b = settings.bounds.as_dict()
    lo = np.array([b[a][0] for a in ACTUATORS])
    hi = np.array([b[a][1] for a in ACTUATORS])
    x_all = np.where(feasible[..., None], xc, np.nan)
    found = repair_cells(fmu, speeds, torques, cells, x_all, slopes, limits, lo, hi, b["m_inj"][1],
                         settings.torque_tolerance_nm, settings.doe)
    for (i, j), (xs, y, met, pen) in found.items():
        if met:
            xc[i, j] = xs
            for k in meas:
                meas[k][i, j] = y[k]
    return cells


def _measured_errors(checks: dict, meas: dict, cells, settings: StaticSettings, speeds, torques) -> list:
    """Judge the limits on the engine's measurements at the map cells.

    A cycle total missed by more than MEASURED_FAIL_TOL, or a point-wise limit missed by that
    much at more than a tenth of the cells it applies to, is an error (the limit is out of the
    engine's reach); a point-wise limit missed at a few cells only is returned as those cells
    (a calibration engineer relaxes the limit there and says so).
    """
    opts = {"nox": "--nox-limit", "pm": "--pm-limit"}
    missed = []
    for name, c in checks.items():
        if name.startswith("smoke") or c["value"] <= c["limit"] * (1 + MEASURED_FAIL_TOL):
            continue
        what = name.split("_")[0]
        over = c["value"] - c["limit"]
        unit = "ppm" if what == "nox" else "g/h"
        label = "NOx" if what == "nox" else "PM"
        if "cycle_mean" in name:
            raise UserInputError(
                f"cycle mean {label} limit {c['limit']:g} {unit} not met on the engine: the maps give "
                f"{c['value']:.4g} {unit} on the {settings.cycle} cells (over by {over:.3g} {unit})",
                source=opts[what])
        key = "nox_true" if what == "nox" else "pm"
        vals = np.where(cells, meas[key], -np.inf)
        bad = vals > c["limit"] * (1 + MEASURED_FAIL_TOL)
        i, j = np.unravel_index(np.argmax(vals), vals.shape)
        if bad.sum() > max(1, 0.1 * cells.sum()):
            raise UserInputError(
                f"point-wise {label} limit {c['limit']:g} {unit} not met on the engine at {int(bad.sum())} of "
                f"{int(cells.sum())} cells (worst {speeds[i]:.0f} rpm / {torques[j]:.1f} Nm: {c['value']:.4g} "
                f"{unit}, over by {over:.3g} {unit})", source=opts[what])
        missed += [{"cell": [int(a), int(b)], "limit": name, "value": round(float(vals[a, b]), 4)}
                   for a, b in zip(*np.nonzero(bad))]
    return missed


def _cell_ok(meas: dict, i: int, j: int, limited: bool, settings: StaticSettings) -> bool:
    """Does the measured point of cell (i, j) meet the smoke limit and the cell's own limits?"""
    ok = meas["lambda_o"][i, j] >= settings.lambda_min * (1 - LIMIT_TOL)
    pointwise = settings.variant == "pointwise"
    if limited:
        nox_cell = settings.nox_limit if pointwise else settings.outside_nox_limit_ppm
        ok &= meas["nox_true"][i, j] <= nox_cell * (1 + LIMIT_TOL)
        if pointwise and settings.pm_limit is not None:
            ok &= meas["pm"][i, j] <= settings.pm_limit * (1 + LIMIT_TOL)
    return bool(ok)


def best_measured(history, feasible, limited, settings: StaticSettings):
    """The last round's settings, except where the engine showed them outside a cell's limits.

    There the lowest-fuel setting of an earlier round that met the cell's limits on the engine
    is kept instead (the safeguard an engineer applies: a map cell is only released with a
    measurement that meets its limits). Returns settings, measurements and the replaced cells.
    """
    xc, meas, _ = history[-1]
    xc = xc.copy()
    meas = {k: v.copy() for k, v in meas.items()}
    replaced = []
    for i, j in zip(*np.nonzero(feasible)):
        if _cell_ok(meas, i, j, limited[i, j], settings):
            continue
        best = None
        for xr, mr, fr in history[:-1]:
            if fr[i, j] and _cell_ok(mr, i, j, limited[i, j], settings) and (
                    best is None or xr[i, j, 0] < best[0][i, j, 0]):
                best = (xr, mr)
        if best is not None:
            xc[i, j] = best[0][i, j]
            for k in meas:
                meas[k][i, j] = best[1][k][i, j]
            replaced.append((i, j))
    return xc, meas, replaced


def local_corrections(models, lines, seen, xc, meas, feasible, bandwidth: float = CORRECTION_BANDWIDTH,
                      ridge: float = CORRECTION_RIDGE, own_weight: float = OWN_WEIGHT) -> Corrections:
    """First-order corrections of the models at every verified cell, from nearby measurements.

    The residuals (measured - modelled) of the line's DoE points and of every verified point
    so far are fitted by an affine function of the normalised settings around the cell's own
    verified setting, with Gaussian distance weights (``bandwidth``), the cell's own latest
    measurement weighted ``own_weight`` and a ridge on the slope (towards the model's own
    gradient where the data say little). The NLP then sees a model that matches the engine at
    the cell and has the engine's local slope there (first-order modifier adaptation).
    """
    ns, nt = feasible.shape
    corr = Corrections.zero(RESPONSE_MODELS, ns, nt)
    for i, lm in enumerate(models):
        p = lm.models["tq_brk"]
        xs = np.vstack([lines[i].inputs, seen[i].inputs])
        outs = {k: np.concatenate([lines[i].outputs[k], seen[i].outputs[k]]) for k in RESPONSES}
        zs = (xs - p.center) / p.half_span
        for name, (out, _) in RESPONSE_MODELS.items():
            use = usable_points(name, xs, outs)
            r_all = transform(name, outs[out][use]) - lm.models[name](xs[use])
            z_all = zs[use]
            for j in np.flatnonzero(feasible[i]):
                zc = (xc[i, j] - p.center) / p.half_span
                own = transform(name, np.array([meas[out][i, j]]))[0] - lm.models[name](xc[i, j][None])[0]
                dz = np.vstack([z_all - zc, np.zeros((1, 4))])
                r = np.append(r_all, own)
                w = np.append(np.exp(-np.sum((z_all - zc) ** 2, axis=1) / bandwidth ** 2), own_weight)
                a = np.hstack([np.ones((len(r), 1)), dz])
                aw = a * w[:, None]
                reg = np.diag([0.0] + [ridge * w.sum()] * 4)
                theta = np.linalg.solve(aw.T @ a + reg, aw.T @ r)
                corr.offset[name][i, j] = theta[0]
                corr.gradient[name][i, j] = theta[1:]
                corr.anchor[i, j] = zc
    return corr


def _grid_list(a: np.ndarray, digits: int) -> list:
    """A grid as nested lists for JSON (NaN -> None)."""
    return [[None if not np.isfinite(v) else round(float(v), digits) for v in row] for row in a]


def verified_limits(meas: dict, feasible, limited, weights, settings: StaticSettings) -> dict:
    """Each limit checked on the engine's settled values at the map cells.

    Returns constraint name -> ``{"limit", "value", "met"}``; the smoke limit and the point-wise
    limits take the worst cell, the cycle limits the residence-time weighted sum.
    """
    out = {}
    lam = meas["lambda_o"][feasible]
    out["smoke_lambda_min"] = {"limit": settings.lambda_min, "value": round(float(lam.min()), 4),
                               "met": bool(lam.min() >= settings.lambda_min * (1 - LIMIT_TOL))}
    cells = feasible & limited
    if settings.variant == "pointwise":
        checks = [("nox_cell_max_ppm", "nox_true", settings.nox_limit, cells)]
        if settings.pm_limit is not None:
            checks.append(("pm_cell_max_gph", "pm", settings.pm_limit, cells))
    else:
        off = cells & ~(np.asarray(weights) > 0)
        checks = [("nox_off_cycle_cell_max_ppm", "nox_true", settings.outside_nox_limit_ppm, off)]
        w = np.where(feasible, weights, 0.0)
        for name, key, lim in (("nox_cycle_mean_ppm", "nox_true", settings.nox_limit),
                               ("pm_cycle_mean_gph", "pm", settings.pm_limit)):
            val = float(np.sum(w * np.where(feasible, meas[key], 0.0)))
            out[name] = {"limit": lim, "value": round(val, 4), "met": bool(val <= lim * (1 + LIMIT_TOL))}
    for name, key, lim, mask in checks:
        if mask.any():
            val = float(meas[key][mask].max())
            out[name] = {"limit": lim, "value": round(val, 4), "met": bool(val <= lim * (1 + LIMIT_TOL))}
    return out


def roughness(values: dict, feasible: np.ndarray, settings: StaticSettings) -> dict:
    """Per air-path/timing map: RMS and largest second difference between optimised cells,
    as a fraction of the actuator's calibration range (0 for a plane)."""
    b = settings.bounds.as_dict()
    out = {}
    for a in ("soi", "egr_pos", "vgt_pos"):
        v = values[a] / (b[a][1] - b[a][0])
        d2 = []
        for arr, ok in ((v, feasible), (v.T, feasible.T)):
            dd = arr[:, :-2] - 2 * arr[:, 1:-1] + arr[:, 2:]
            use = ok[:, :-2] & ok[:, 1:-1] & ok[:, 2:]
            d2.append(dd[use])
        d2 = np.concatenate(d2)
        out[a] = {"rms_second_difference": round(float(np.sqrt(np.mean(d2 ** 2))) if d2.size else 0.0, 5),
                  "max_abs_second_difference": round(float(np.abs(d2).max()) if d2.size else 0.0, 5)}
    return out


def _limits(settings: StaticSettings) -> dict:
    out = {"lambda_min": settings.lambda_min, "full_load_fraction": settings.full_load_fraction, "nox_limit_ppm": settings.nox_limit,
           "pm_limit_gph": settings.pm_limit, "applied": settings.variant}
    if settings.variant == "cycle-weighted":
        out["outside_cycle_nox_limit_ppm"] = settings.outside_nox_limit_ppm
    return out


def _verification(meas, feasible, weights, torques, xc, settings) -> dict:
    """Figures of the last verification on the settled engine (feasible cells)."""
    err = np.abs(meas["tq_brk"] - torques[None, :])[feasible]
    w = np.where(feasible, weights, 0.0)
    out = {"cells": int(feasible.sum()),
           "max_abs_torque_error_nm": round(float(err.max()), 4),
           "max_nox_ppm": round(float(np.nanmax(meas["nox_true"][feasible])), 3),
           "max_pm_gph": round(float(np.nanmax(meas["pm"][feasible])), 4),
           "min_lambda": round(float(np.nanmin(meas["lambda_o"][feasible])), 4),
           "cycle_weighted_nox_ppm": round(float(np.nansum(w * np.nan_to_num(meas["nox_true"]))), 3),
           "cycle_weighted_pm_gph": round(float(np.nansum(w * np.nan_to_num(meas["pm"]))), 4),
           "cycle_weighted_fuel_mg": round(float(np.nansum(w * np.nan_to_num(xc[..., 0]))), 4),
           "cycle_weight_on_verified_cells": round(float(w.sum()), 4)}
    return out


def make_maps(values: dict, speeds, torques, settings: StaticSettings, tag: str, report: dict) -> dict:
    """The four LookupMaps over (n_eng, tq_dem) with even axes and the calibration bounds as ranges."""
    b = settings.bounds.as_dict()
    n_port = Port.make("n_eng", float(speeds[0]), float(speeds[-1]))
    t_port = Port.make("tq_dem", float(torques[0]), float(torques[-1]))
    axes = (Axis.evenly(float(speeds[0]), float(speeds[-1]), len(speeds)),
            Axis.evenly(float(torques[0]), float(torques[-1]), len(torques)))
    prov = {"source": "dyncal static", **{k: report[k] for k in ("engine", "variant", "grid", "cycle", "limits")},
            "filled_cells": report["filled_cells"], "doe_seed": settings.seed}
    maps = {}
    for a in ACTUATORS:
        lo, hi = b[a]
        vals = np.clip(np.round(values[a], 4), lo, hi)
        maps[a] = LookupMap(f"{a}_map_{tag}", (n_port, t_port), Port.make(a, lo, hi), axes, vals,
                            provenance=prov)
    return maps
