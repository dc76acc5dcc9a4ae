# NN-NARX and SSNN: fit quality on a known nonlinear plant, exact forward pass, Jacobians, JSON round trip.
import json

import numpy as np
import pytest
import torch

from dyncal_gen.errors import UserInputError
from dyncal_gen.identify import (Experiment, NnarxModel, NnarxSettings, SsnnModel, SsnnSettings, evaluate,
                                 fit_mimo, model_from_dict)
from dyncal_gen.identify.synthetic import nonlinear_plant
from dyncal_gen.identify.threads import limit_threads

limit_threads(1)


@pytest.fixture(scope="module")
def plant():
    return nonlinear_plant(1000, seed=11, noise=0.3), nonlinear_plant(600, seed=12)


@pytest.fixture(scope="module")
def narx(plant):
    s = NnarxSettings(input_delays=2, output_delays=2, hidden=(6,), epochs=30, warm_start_epochs=20)
    return NnarxModel(s).fit(plant[0])


@pytest.fixture(scope="module")
def ssnn(plant):
    return SsnnModel(SsnnSettings(n_states=3, epochs=30, warm_start_epochs=20)).fit(plant[0])


def test_narx_fits_the_plant_in_free_run(narx, plant):
    # Measured on this set-up: validation fit 87.1 %, R^2 0.98; a linear ARX-like Volterra gets 78.5 %.
    s = evaluate(narx, plant[1])
    assert s["fit_percent"] > 83.0 and s["r2"] > 0.96
    assert narx.n_params == (2 * 2 + 2) * 6 + 6 + 6 + 1


def test_narx_forward_pass_is_the_documented_one(narx, plant):
    # Rebuild the free run from network() alone (as the optimiser will in CasADi), in torch.
    net = narx.network()
    e = plant[1]
    un = torch.from_numpy(net["u_scaling"].apply(e.u))
    ys = net["y_scaling"]
    y = list(torch.from_numpy(ys.apply(e.y[:2])))
    W = [(torch.from_numpy(L["W"]), torch.from_numpy(L["b"])) for L in net["layers"]]
    assert net["regressors"] == ["fuel(t-1)", "fuel(t-2)", "speed(t-1)", "speed(t-2)", "torque(t-1)", "torque(t-2)"]
    for t in range(2, e.n_samples):
        r = torch.stack([un[t - 1, 0], un[t - 2, 0], un[t - 1, 1], un[t - 2, 1], y[t - 1], y[t - 2]])
        h = torch.tanh(W[0][0] @ r + W[0][1])
        y.append(W[1][0][0] @ h + W[1][1][0])
    y_torch = ys.invert(torch.stack(y).numpy())
    y_model = narx.simulate(e.u, e.y)
    assert np.max(np.abs(y_torch - y_model) / np.maximum(np.abs(y_model), 1.0)) < 1e-12


def test_narx_free_run_jacobian_matches_finite_differences(narx, plant):
    e = plant[0].slice(0, 200)
    data = [(narx.u_scaling.apply(e.u), narx.y_scaling.apply(e.y))]
    r, J = narx._free_run_jacobian(narx.theta, data)
    for i in (0, 13, narx.theta.size - 1):
        d = np.zeros_like(narx.theta)
        d[i] = 1e-6
        fd = (narx._free_run_residuals(narx.theta + d, data) - narx._free_run_residuals(narx.theta - d, data)) / 2e-6
        assert np.max(np.abs(fd - J[:, i])) < 1e-6 * max(1.0, np.max(np.abs(J[:, i])))


def test_narx_same_seed_same_bytes_other_seed_other_weights(plant):
    s = NnarxSettings(input_delays=1, output_delays=1, hidden=(3,), epochs=3, warm_start_epochs=2)
    a = json.dumps(NnarxModel(s).fit(plant[0]).to_dict(), sort_keys=True)
    b = json.dumps(NnarxModel(s).fit(plant[0]).to_dict(), sort_keys=True)
    c = NnarxModel(NnarxSettings(input_delays=1, output_delays=1, hidden=(3,), epochs=3, warm_start_epochs=2,
                                 seed=1)).fit(plant[0])
    assert a == b
    assert json.loads(a)["params"]["layers"][0]["W"] != c.to_dict()["params"]["layers"][0]["W"]


def test_two_hidden_layers_and_lbfgs_train(plant):
    m = NnarxModel(NnarxSettings(input_delays=2, output_delays=1, hidden=(4, 3), epochs=15,
                                 warm_start_epochs=10, optimizer="lbfgs")).fit(plant[0])
    assert m.fit_info["optimizer"] == "lbfgs" and len(m.network()["layers"]) == 3
    assert evaluate(m, plant[1])["fit_percent"] > 50.0


@pytest.mark.parametrize("which", ["narx", "ssnn"])
def test_json_round_trip_gives_identical_simulation(which, narx, ssnn, plant):
    m = narx if which == "narx" else ssnn
    m2 = model_from_dict(json.loads(json.dumps(m.to_dict())))
    e = plant[1]
    assert np.array_equal(m.simulate(e.u, e.y), m2.simulate(e.u, e.y))
    assert np.array_equal(m.predict(e.u, e.y), m2.predict(e.u, e.y))
    assert m2.n_params == m.n_params and m2.input_ranges == m.input_ranges


def test_ssnn_fits_the_plant_in_free_run(ssnn, plant):
    # Measured on this set-up: validation fit 79.9 % with 36 weights (the thesis form, no biases).
    assert ssnn.n_params == 3 * 3 * (2 + 2)
    assert evaluate(ssnn, plant[1])["fit_percent"] > 75.0


def test_ssnn_state_space_form_reproduces_the_simulation(ssnn, plant):
    e = plant[1]
    ss = ssnn.state_space()
    assert ss["activations"] == ["tansig", "purelin", "logsig"] and len(ss["W"]) == 3

    def f(x, u):  # eq. 6.3 rebuilt from the exposed weights only
        z = np.r_[x[0], ss["u_scaling"].apply(u[None, :])[0]]
        g = []
        for W, C in zip(ss["W"], ss["C"]):
            a = W @ z
            g.append(C @ np.array([np.tanh(a[0]), a[1], 1.0 / (1.0 + np.exp(-a[2]))]))
        return np.r_[x[1:], 0.0] + np.array(g)

    x = ssnn.initial_state(e.y[0], e.u[0])
    ys = [ssnn.output(x)]
    for t in range(99):
        x_next = f(x, e.u[t])
        assert np.allclose(x_next, ssnn.step(x, e.u[t]), rtol=1e-12, atol=1e-14)
        x = x_next
        ys.append(ssnn.output(x))
    assert np.allclose(ys, ssnn.simulate(e.u[:100], e.y[0]), rtol=1e-11, atol=1e-11)


def test_ssnn_free_run_jacobian_matches_finite_differences(ssnn, plant):
    e = plant[0].slice(0, 200)
    data = [(ssnn.u_scaling.apply(e.u), ssnn.y_scaling.apply(e.y))]
    r, J = ssnn._free_run_jacobian(ssnn.theta, data)
    for i in (0, 7, ssnn.theta.size - 1):
        d = np.zeros_like(ssnn.theta)
        d[i] = 1e-6
        fd = (ssnn._free_run_residuals(ssnn.theta + d, data) - ssnn._free_run_residuals(ssnn.theta - d, data)) / 2e-6
        assert np.max(np.abs(fd - J[:, i])) < 1e-6 * max(1.0, np.max(np.abs(J[:, i])))


def test_ssnn_thesis_size_is_90_weights():
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, (120, 4))
    y = np.cumsum(u.sum(axis=1)) * 0.1
    m = SsnnModel(SsnnSettings(n_states=5, epochs=1, warm_start_epochs=1)).fit((u, y))
    assert m.n_params == 90


def test_several_experiments_and_mimo(plant):
    a, b = plant[0].slice(0, 500), plant[0].slice(500)
    outs = [[a.y, b.y], [a.y ** 2 / 100.0, b.y ** 2 / 100.0]]
    mimo = fit_mimo(lambda: SsnnModel(SsnnSettings(n_states=2, epochs=3, warm_start_epochs=3)),
                    [a, b], outs, ["torque", "torque_sq"])
    y = mimo.simulate(plant[1].u)
    assert y.shape == (600, 2) and mimo.outputs == ["torque", "torque_sq"] and np.all(np.isfinite(y))
    assert model_from_dict(json.loads(json.dumps(mimo.to_dict()))).n_params == mimo.n_params


def test_training_ranges_refuse_inputs_outside(narx):
    lo, hi = narx.input_ranges["fuel"]
    u = np.c_[[lo, hi + 0.5 * (hi - lo)], [1000.0, 1000.0]]
    with pytest.raises(UserInputError, match="outside the training range"):
        narx.check_within_training_range(u, source="plan.csv")
    narx.check_within_training_range(np.c_[[lo, hi], [narx.input_ranges["speed"][0]] * 2])


def test_wrong_input_width_is_refused(narx):
    with pytest.raises(UserInputError, match="2 \\(fuel, speed\\)"):
        narx.simulate(np.zeros((10, 3)))


def test_casadi_rebuilds_narx_and_ssnn_from_the_exposed_weights(narx, ssnn, plant):
    # What the optimiser will do: symbolic one-step functions from network() / state_space(),
    # stepped in free run, must match the model's own simulation to 1e-9 relative.
    ca = pytest.importorskip("casadi")
    e = plant[1].slice(0, 150)
    net = narx.network()
    r = ca.SX.sym("r", len(net["regressors"]))
    h = r
    for L in net["layers"][:-1]:
        h = ca.tanh(ca.DM(L["W"]) @ h + ca.DM(L["b"]))
    out = ca.DM(net["layers"][-1]["W"]) @ h + ca.DM(net["layers"][-1]["b"])
    f = ca.Function("narx", [r], [out])
    un, ys = net["u_scaling"].apply(e.u), net["y_scaling"]
    y = list(ys.apply(e.y[:2]))
    for t in range(2, e.n_samples):
        y.append(float(f([un[t - 1, 0], un[t - 2, 0], un[t - 1, 1], un[t - 2, 1], y[t - 1], y[t - 2]])))
    ref = narx.simulate(e.u, e.y)
    assert np.max(np.abs(ys.invert(np.array(y)) - ref) / np.maximum(np.abs(ref), 1.0)) < 1e-9

    ss = ssnn.state_space()
    acts = {"tansig": ca.tanh, "purelin": lambda a: a, "logsig": lambda a: 1 / (1 + ca.exp(-a))}
    x = ca.SX.sym("x", ss["n_states"])
    u = ca.SX.sym("u", len(ss["inputs"]))
    z = ca.vertcat(x[0], u)
    g = []
    for W, C in zip(ss["W"], ss["C"]):
        a = ca.DM(W) @ z
        g.append(sum(float(C[k]) * acts[name](a[k]) for k, name in enumerate(ss["activations"])))
    shifted = ca.vertcat(x[1:], 0)
    F = ca.Function("f", [x, u], [shifted + ca.vertcat(*g)])
    un = ss["u_scaling"].apply(e.u)
    xs = ssnn.initial_state(e.y[0], e.u[0])
    yc = [ssnn.output(xs)]
    for t in range(e.n_samples - 1):
        xs = np.array(F(xs, un[t])).ravel()
        yc.append(ssnn.output(xs))
    ref = ssnn.simulate(e.u, e.y[0])
    assert np.max(np.abs(np.array(yc) - ref) / np.maximum(np.abs(ref), 1.0)) < 1e-9


def test_ssnn_direct_follows_a_plant_with_feed_through():
    # y(t) reacts to u(t) in the same sample: only the feed-through SSNN can follow its steps.
    rng = np.random.default_rng(5)
    from dyncal_gen.identify.synthetic import aprbs
    u = aprbs(900, 1, rng, 2, 15)
    x = np.zeros(900)
    for t in range(1, 900):
        x[t] = 0.8 * x[t - 1] + 0.2 * u[t - 1, 0]
    y = np.tanh(1.5 * (u[:, 0] + x))
    tr, va = Experiment(u[:600], y[:600]), Experiment(u[600:], y[600:])
    fits = {d: evaluate(SsnnModel(SsnnSettings(n_states=2, direct=d, epochs=25, warm_start_epochs=15)).fit(tr), va)
            ["fit_percent"] for d in (False, True)}
    # Measured: 95.2 % with feed-through, 70.3 % without.
    assert fits[True] > 85.0 and fits[True] > fits[False] + 20.0
