# Polynomial NARX / Volterra: FROLS term recovery, thesis regressor sets, JSON round trip, several experiments.
import json

import numpy as np
import pytest

from dyncal_gen.identify import PolynomialNarx, PolynomialSettings, evaluate, make_model, model_from_dict
from dyncal_gen.identify.synthetic import POLYNOMIAL_TRUE_TERMS, polynomial_system
from dyncal_gen.identify.threads import limit_threads

limit_threads(1)


def test_frols_recovers_the_true_terms_and_coefficients():
    m = PolynomialNarx(PolynomialSettings(input_delays=2, output_delays=2, degree=2, max_terms=12,
                                          err_tolerance=1e-9, normalisation="none"))
    # Noise-free records: the six true terms explain all the output energy, FROLS stops there.
    m.fit([polynomial_system(600, seed=1), polynomial_system(400, seed=2)])
    assert sorted(m.term_names()) == sorted(POLYNOMIAL_TRUE_TERMS)
    coef = dict(zip(m.term_names(), m.theta))
    assert all(coef[k] == pytest.approx(v, abs=1e-9) for k, v in POLYNOMIAL_TRUE_TERMS.items())
    assert evaluate(m, polynomial_system(500, seed=3))["fit_percent"] > 99.99


@pytest.mark.parametrize("seed", [4, 6])
def test_frols_with_measurement_noise_still_finds_exactly_the_true_terms(seed):
    # 28 candidates (2 inputs x 2 lags, 2 output lags, degree 2); noise std 0.02 on an output of std ~0.6.
    m = PolynomialNarx(PolynomialSettings(input_delays=2, output_delays=2, degree=2, normalisation="none"))
    m.fit(polynomial_system(3000, seed=seed, noise=0.02))
    assert sorted(m.term_names()) == sorted(POLYNOMIAL_TRUE_TERMS)
    coef = dict(zip(m.term_names(), m.theta))
    assert all(coef[k] == pytest.approx(v, abs=0.01) for k, v in POLYNOMIAL_TRUE_TERMS.items())


@pytest.mark.parametrize("regressors, n_inputs, n_terms", [("volterra2", 2, 9), ("eq4.15", 5, 22), ("eq5.1", 4, 16)])
def test_thesis_regressor_sets_have_the_thesis_parameter_counts(regressors, n_inputs, n_terms):
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, (300, n_inputs))
    y = np.convolve(u.sum(axis=1) ** 2, [0.0, 0.5, 0.25], mode="full")[:300]
    m = PolynomialNarx(PolynomialSettings(regressors=regressors, selection="none")).fit((u, y))
    assert m.n_params == n_terms


def test_volterra_terms_are_eq_3_14():
    e = polynomial_system(300, seed=5)
    m = make_model("volterra").fit(e)
    assert m.term_names() == ["1", "a(t-1)", "b(t-1)", "y(t-1)", "a(t-1)^2", "a(t-1)*b(t-1)",
                              "a(t-1)*y(t-1)", "b(t-1)^2", "b(t-1)*y(t-1)"]


def test_json_round_trip_gives_identical_simulation_and_prediction():
    e = polynomial_system(500, seed=6, noise=0.01)
    m = PolynomialNarx().fit(e)
    m2 = model_from_dict(json.loads(json.dumps(m.to_dict())))
    assert np.array_equal(m.simulate(e.u, e.y), m2.simulate(e.u, e.y))
    assert np.array_equal(m.predict(e.u, e.y), m2.predict(e.u, e.y))
    assert m2.input_ranges == m.input_ranges and m2.term_names() == m.term_names()


def test_one_step_prediction_uses_the_measured_output():
    e = polynomial_system(400, seed=7)
    m = PolynomialNarx(PolynomialSettings(max_terms=6, normalisation="none")).fit(e)
    yp = m.predict(e.u, e.y)
    # Exact model, measured past outputs: the one-step prediction is the measurement itself.
    assert np.max(np.abs(yp - e.y)) < 1e-9
    # A wrong output sample changes only the two predictions that use it as y(t-1), y(t-2).
    y_bad = e.y.copy()
    y_bad[100] += 1.0
    diff = np.abs(m.predict(e.u, y_bad) - yp) > 1e-12
    assert np.flatnonzero(diff).tolist() == [101, 102]


def test_feed_through_term_needs_input_delay_start_0():
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, (400, 1))
    y = np.zeros(400)
    for t in range(1, 400):
        y[t] = 0.6 * y[t - 1] + 0.5 * u[t, 0] + 0.2 * u[t - 1, 0] ** 2
    m = PolynomialNarx(PolynomialSettings(input_delays=2, output_delays=1, input_delay_start=0,
                                          normalisation="none")).fit((u, y))
    assert sorted(m.term_names()) == ["u1(t)", "u1(t-1)^2", "y(t-1)"]
