# Numerical dynamic programming: agreement with a continuous NLP (CasADi/IPOPT), memory bound, CLI.
from __future__ import annotations

import json
import numpy as np
import pytest

from dyncal_gen.optimise.dp import AffineStateModel, DPProblem, solve, stage_cost_of

A, B, C = 0.6, 0.3, 0.1          # x+ = A x + B u + C u^2


def small_problem(n_states=201, n_controls=401, N=40):
    t = np.arange(N)
    target = 0.4 * np.sin(2 * np.pi * t / N)
    prob = DPProblem(x_grid=np.linspace(-1, 1, n_states), u_grids=[np.linspace(-1, 1, n_controls)],
                     target=target, speed=np.zeros(N), P=1.0, Q=np.array([0.05]),
                     terminal_target=0.0, terminal_tolerance=0.05)
    model = AffineStateModel(lambda u, n: B * u[0] + C * u[0] ** 2, A)
    return prob, model


def nlp_solution(prob, x0):
    """The same problem with continuous controls, solved by IPOPT through CasADi."""
    import casadi as ca

    N = len(prob.target)
    opti = ca.Opti()
    x = opti.variable(N + 1)
    u = opti.variable(N)
    lower = prob.u_grids[0][0]
    cost = 0
    for k in range(N):
        cost += prob.P * (prob.target[k] - x[k]) ** 2 + prob.Q[0] * (u[k] - lower) ** 2
        opti.subject_to(x[k + 1] == A * x[k] + B * u[k] + C * u[k] ** 2)
    opti.subject_to(x[0] == x0)
    opti.subject_to(opti.bounded(-1, u, 1))
    opti.subject_to(opti.bounded(-1, x, 1))
    opti.subject_to(opti.bounded(prob.terminal_target - prob.terminal_tolerance, x[N],
                                 prob.terminal_target + prob.terminal_tolerance))
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    sol = opti.solve()
    return np.array(sol.value(x)).ravel(), np.array(sol.value(u)).ravel(), float(sol.value(cost))


def test_dp_and_nlp_agree_on_a_small_problem():
    prob, model = small_problem()
    dp = solve(model, prob, x0=0.0)
    x_nlp, u_nlp, cost_nlp = nlp_solution(prob, 0.0)
    # the continuous optimum is a lower bound; the gridded one comes within a few percent of it
    assert cost_nlp <= dp.cost + 1e-9
    assert dp.cost <= 1.03 * cost_nlp
    assert np.max(np.abs(dp.x - x_nlp)) < 0.03
    assert np.max(np.abs(dp.u[:, 0] - u_nlp)) < 0.1
    # the forward pass's cost is what its own trajectory costs
    assert dp.cost == pytest.approx(stage_cost_of(prob, dp.x, dp.u), rel=1e-12)


def test_finer_grids_approach_the_continuous_optimum():
    coarse = solve(*reversed(small_problem(41, 41)), x0=0.0)
    fine = solve(*reversed(small_problem(201, 401)), x0=0.0)
    _, _, cost_nlp = nlp_solution(small_problem()[0], 0.0)
    assert fine.cost - cost_nlp < coarse.cost - cost_nlp


def test_working_set_is_bounded_by_chunking():
    prob = DPProblem(x_grid=np.linspace(-1, 1, 101), u_grids=[np.linspace(-1, 1, 41)] + [np.linspace(-1, 1, 11)] * 3,
                     target=np.zeros(3), speed=np.zeros(3), Q=np.array([1e-3, 0, 0, 0]), terminal_tolerance=1.0)
    model = AffineStateModel(lambda u, n: 0.2 * u[0] + 0.05 * u[1] * u[2] - 0.05 * u[3], 0.5)
    big = solve(model, prob, 0.0)
    small = solve(model, prob, 0.0, chunk_bytes=2**20)
    assert small.peak_bytes < big.peak_bytes
    assert small.cost == pytest.approx(big.cost, rel=1e-6)


def test_dp_cli_tracks_the_eudc_torque_on_the_engine(cli, fueling_run, tmp_path):
    train = fueling_run[0] / "train.csv"
    proc = cli("dp", "--grid", "small", "--data", str(train), "--verify", "-o", str(tmp_path / "dp.csv"),
               "--json")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert (s["n_states"], s["n_controls"], s["n_stages"]) == (41, 21 * 27, 300)
    assert s["n_params"] == 22 and s["model_fit_percent_train"] > 90.0
    assert s["model_torque_rmse_nm"] < 5.0
    assert s["engine_replay"]["torque_rmse_nm"] < 6.0       # open loop on the real FMU
    assert (tmp_path / "dp.csv").read_text().startswith("time_s,")


def test_dp_cli_refuses_an_unknown_grid(cli):
    proc = cli("dp", "--grid", "huge")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "huge" in proc.stderr
