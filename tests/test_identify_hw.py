# Hammerstein-Wiener: recovers the poles of a known synthetic system and fits it in free run.
import json

import numpy as np
import pytest

from dyncal_gen.identify import HammersteinWiener, HwSettings, evaluate, model_from_dict
from dyncal_gen.identify.synthetic import HW_TRUE_POLES, hammerstein_wiener_system
from dyncal_gen.identify.threads import limit_threads

limit_threads(1)


@pytest.fixture(scope="module")
def fitted():
    train = hammerstein_wiener_system(3000, seed=1, noise=0.01)
    val = hammerstein_wiener_system(1500, seed=2, noise=0.01)
    return HammersteinWiener(HwSettings()).fit(train, validation=val), val


def _match(est, true):
    """Relative error of each true pole against the nearest estimated one."""
    return [min(abs(e - p) for e in est) / abs(p) for p in true]


def test_hw_recovers_the_poles_within_5_percent(fitted):
    model, _ = fitted
    poles = model.poles()
    assert len(poles) == 2
    for est, true in zip(poles, HW_TRUE_POLES):
        errs = _match(est, true)
        assert max(errs) < 0.05, (est, true, errs)


def test_hw_free_run_fit_above_95_percent(fitted):
    model, val = fitted
    s = evaluate(model, val)
    # Measured: 98.9 % (the 1 % output noise alone caps it near 99 %).
    assert s["fit_percent"] > 95.0
    assert model.n_params == 2 * (1 + 3 * 10) + 2 * (2 + 2) + 10 + 10


def test_hw_thesis_structure_and_json_round_trip(fitted):
    model, val = fitted
    b = model.blocks()
    assert [len(i["B"]) for i in b["inputs"]] == [2, 2] and [len(i["F"]) for i in b["inputs"]] == [3, 3]
    assert b["delay"] == 1 and len(b["breakpoints"]) == 10 and len(b["inputs"][0]["a"]) == 10
    m2 = model_from_dict(json.loads(json.dumps(model.to_dict())))
    assert np.array_equal(m2.simulate(val.u), model.simulate(val.u))
    assert all(np.array_equal(p, q) for p, q in zip(m2.poles(), model.poles()))


def test_hw_jacobian_matches_finite_differences(fitted):
    model, val = fitted
    un = model.u_scaling.apply(val.u[:300])
    _, J = model._forward(model.theta, un, want_jac=True)
    for i in (0, 5, 40, 63, 66, model.theta.size - 3):
        d = np.zeros_like(model.theta)
        d[i] = 1e-6
        fd = (model._forward(model.theta + d, un) - model._forward(model.theta - d, un)) / 2e-6
        assert np.max(np.abs(fd - J[:, i])) < 1e-5 * max(1.0, np.max(np.abs(J[:, i])))


def test_flat_ends_hold_the_output_map_beyond_its_breakpoints():
    train = hammerstein_wiener_system(800, seed=3, noise=0.01)
    m = HammersteinWiener(HwSettings(units=3, epochs=10, linear_epochs=10, flat_ends=True)).fit(train)
    b = m.blocks()
    lo, hi = b["breakpoints"][0], b["breakpoints"][-1]
    from dyncal_gen.identify.hammerstein_wiener import _pwl
    z = np.array([lo - 5.0, lo - 1.0, hi + 1.0, hi + 5.0])
    y, slope, _, _ = _pwl(z, m.zk, np.asarray(b["values"]), flat_ends=True)
    assert y.tolist() == [b["values"][0]] * 2 + [b["values"][-1]] * 2 and not slope.any()
    un = m.u_scaling.apply(train.u[:200])
    _, J = m._forward(m.theta, un, want_jac=True)
    for i in (0, 5, m.theta.size - 12, m.theta.size - 2):
        d = np.zeros_like(m.theta)
        d[i] = 1e-6
        fd = (m._forward(m.theta + d, un) - m._forward(m.theta - d, un)) / 2e-6
        assert np.max(np.abs(fd - J[:, i])) < 1e-5 * max(1.0, np.max(np.abs(J[:, i])))
