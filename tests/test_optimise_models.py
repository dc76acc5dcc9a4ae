# Identified models rebuilt in CasADi reproduce the library's own simulation; a short fuelling NLP solves.
from __future__ import annotations

import json

import numpy as np
import pytest

from dyncal_gen.identify.data import Experiment
from dyncal_gen.identify.nnarx import NnarxModel, NnarxSettings
from dyncal_gen.identify.polynomial import PolynomialNarx, PolynomialSettings
from dyncal_gen.identify.ssnn import SsnnModel, SsnnSettings
from dyncal_gen.optimise.casadi_models import from_model
from dyncal_gen.optimise.ocp import NLP


def two_input_system(n=600, seed=0):
    """A small nonlinear system with direct feed-through, like fuel -> torque."""
    rng = np.random.default_rng(seed)
    u = np.column_stack([np.repeat(rng.uniform(-1, 1, n // 10), 10), np.repeat(rng.uniform(-1, 1, n // 20), 20)])
    y = np.zeros(n)
    for t in range(1, n):
        y[t] = 0.6 * y[t - 1] + 0.8 * np.tanh(u[t, 0] + 0.5 * u[t - 1, 1]) + 0.1 * u[t, 0] * u[t, 1]
    return Experiment(u, y, ("a", "b"), "y", "synthetic")


@pytest.mark.parametrize("make", [
    lambda: NnarxModel(NnarxSettings(input_delays=2, input_delay_start=0, hidden=(6,), epochs=5, warm_start_epochs=5)),
    lambda: NnarxModel(NnarxSettings(input_delays=2, hidden=(4, 3), epochs=3, warm_start_epochs=3)),
    lambda: SsnnModel(SsnnSettings(n_states=3, epochs=3, warm_start_epochs=5)),
    lambda: PolynomialNarx(PolynomialSettings(input_delays=2, output_delays=1)),
])
def test_casadi_free_run_matches_the_library(make):
    exp = two_input_system()
    model = make().fit([exp])
    cm = from_model(model)
    if cm.kind == "io":
        ref = model.simulate(exp.u, exp.y[:model.max_lag])
        out = cm.simulate(exp.u, exp.y[:model.max_lag])
    else:
        ref = model.simulate(exp.u, exp.y[:1])
        out = cm.simulate(exp.u, float(exp.y[0]))
    np.testing.assert_allclose(out, ref, rtol=1e-9, atol=1e-9 * np.ptp(ref))


def test_nlp_builder_solves_a_small_constrained_problem():
    nlp = NLP()
    x = nlp.variable("x", 3, lb=-2.0, ub=2.0, init=0.5)
    nlp.constrain("ring", x[0] ** 2 + x[1] ** 2, 1.0, 1.0)
    nlp.minimise((x[0] - 2) ** 2 + (x[1] - 2) ** 2 + x[2] ** 2)
    res = nlp.solve()
    assert res.success
    np.testing.assert_allclose(nlp.value(res.x, "x").ravel(), [2 ** -0.5, 2 ** -0.5, 0.0], atol=1e-6)


def test_short_fuelling_horizon_meets_torque_and_limits():
    """Minimum fuel on models of a synthetic 'engine': torque tracked, NOx limit active."""
    from dyncal_gen.optimise.problems import FuellingSettings, fuelling

    rng = np.random.default_rng(1)
    n = 900
    names = ("m_inj", "soi", "egr_pos", "vgt_pos", "n_eng")
    lo = np.array([0.0, -12.0, 0.0, 40.0, 1000.0])
    hi = np.array([45.0, 0.0, 80.0, 100.0, 2000.0])
    u = lo + (hi - lo) * np.column_stack([np.repeat(rng.uniform(0, 1, n // 15), 15) for _ in names])
    tq = 6.0 * u[:, 0] - 0.02 * (u[:, 1] + 6.0) ** 2 * u[:, 0] - 15.0 - 0.004 * (u[:, 4] - 1000.0)
    nox = 10.0 * u[:, 0] * np.exp(-0.02 * u[:, 2]) * np.exp(-0.05 * u[:, 1])
    pm = 0.05 * u[:, 0] * np.exp(0.03 * u[:, 2]) * (1.5 - 0.005 * u[:, 3])
    models = []
    for name, y in (("tq_brk", tq), ("nox_true", nox), ("pm", pm)):
        m = NnarxModel(NnarxSettings(input_delays=1, input_delay_start=0, hidden=(6,), epochs=30,
                                     warm_start_epochs=30))
        models.append(m.fit([Experiment(u, y, names, name, "synthetic")]))
    N = 60
    n_eng = np.full(N, 1500.0)
    tq_dem = np.concatenate([np.full(30, 60.0), np.full(30, 120.0)])
    free_nox = fuelling(models, n_eng, tq_dem, FuellingSettings(nox_limit=1e6, pm_limit=1e6))
    limit = 0.9 * free_nox.constraints["nox_mean"]["value"]
    sol = fuelling(models, n_eng, tq_dem, FuellingSettings(nox_limit=limit, pm_limit=1e6))
    assert sol.success, sol.status
    k = models[0].max_lag
    assert np.max(np.abs(sol.outputs["tq_brk"][k:] - tq_dem[k:])) <= 1.0 + 1e-3
    assert sol.constraints["nox_mean"]["value"] <= limit + 1e-3
    # meeting a tighter NOx limit costs fuel
    assert np.mean(sol.inputs["m_inj"]) > np.mean(free_nox.inputs["m_inj"])


@pytest.fixture(scope="module")
def engine_models(tmp_path_factory, fueling_run):
    """Small NN-NARX models of the engine from the session's test-bed run (few epochs: a CLI test)."""
    from dyncal_gen.identify.data import load_csv
    from dyncal_gen.identify.registry import save_model

    folder = tmp_path_factory.mktemp("models")
    log = fueling_run[0] / "log_aligned.csv"
    inputs = ("m_inj", "soi", "egr_pos", "vgt_pos", "n_eng")
    for name in ("tq_brk", "nox_true", "pm"):
        m = NnarxModel(NnarxSettings(input_delays=2, input_delay_start=0, hidden=(5,), epochs=5,
                                     warm_start_epochs=10))
        save_model(m.fit([load_csv(log, inputs, name)]), folder / f"{name}.json")
    return folder


def test_optimise_cli_fuelling_on_engine_models(cli, engine_models, tmp_path):
    traj = tmp_path / "eudc.csv"
    cli("cycle", "export", "eudc", "-o", str(traj), check=True)
    out = tmp_path / "opt.csv"
    proc = cli("optimise", "--models", str(engine_models), "--trajectory", str(traj), "--limits",
               "nox=400,pm=20", "--steps", "80", "-o", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    for key in ("status", "n_variables", "n_steps", "seconds", "objective", "constraints"):
        assert key in s
    assert s["n_steps"] == 80 and s["success"]
    assert s["constraints"]["nox_mean"]["value"] <= 400 + 1e-6
    rows = out.read_text().splitlines()
    assert rows[0].startswith("time_s,") and len(rows) == 81


def test_optimise_cli_refuses_bad_limits_and_problems(cli, engine_models, tmp_path):
    for args, needle in ((["--limits", "nox=100"], "pm"), (["--limits", "nox=1,pm=x"], "--limits"),
                         (["--limits", "nox=1,pm=1", "--problem", "teleport"], "teleport")):
        proc = cli("optimise", "--models", str(engine_models), "--trajectory", "missing.csv",
                   *args, "-o", str(tmp_path / "o.csv"))
        assert proc.returncode == 2 and "Traceback" not in proc.stderr and needle in proc.stderr
