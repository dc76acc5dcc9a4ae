# Metrics against hand-computed values, and the data checks of the identification library.
import math

import numpy as np
import pytest

from dyncal_gen.errors import UserInputError
from dyncal_gen.identify import Experiment, Scaling, fit_percent, r2, rmse, split_experiment
from dyncal_gen.identify.data import check_experiment, check_long_enough, lagged


def test_metrics_hand_computed():
    y = np.array([1.0, 2.0, 3.0, 4.0])      # mean 2.5, ||y - mean||^2 = 5
    yhat = np.array([1.0, 2.0, 3.0, 6.0])   # ||y - yhat||^2 = 4
    assert r2(y, yhat) == pytest.approx(1.0 - 4.0 / 5.0)
    assert fit_percent(y, yhat) == pytest.approx(100.0 * (1.0 - 2.0 / math.sqrt(5.0)))
    assert rmse(y, yhat) == pytest.approx(1.0)


def test_metrics_perfect_and_mean_model():
    y = np.array([0.5, -1.0, 2.0])
    assert r2(y, y) == 1.0 and fit_percent(y, y) == 100.0 and rmse(y, y) == 0.0
    mean = np.full(3, y.mean())
    assert r2(y, mean) == pytest.approx(0.0) and fit_percent(y, mean) == pytest.approx(0.0)


def test_metrics_non_finite_simulation_scores_minus_infinity():
    y = np.array([1.0, 2.0, 3.0])
    assert fit_percent(y, np.array([1.0, np.nan, 3.0])) == -math.inf


def test_scaling_minmax_maps_to_unit_interval_and_back():
    x = np.array([[0.0, 10.0], [4.0, 30.0], [2.0, 20.0]])
    s = Scaling.from_data(x, "minmax")
    xn = s.apply(x)
    assert xn.min(axis=0).tolist() == [-1.0, -1.0] and xn.max(axis=0).tolist() == [1.0, 1.0]
    assert np.allclose(s.invert(xn), x)
    assert Scaling.from_dict(s.to_dict()).scale.tolist() == s.scale.tolist()


def test_lagged_rows_never_reach_before_the_record():
    assert lagged(np.arange(6.0), [1, 3], 3).tolist() == [[2.0, 0.0], [3.0, 1.0], [4.0, 2.0]]


@pytest.mark.parametrize("u, y, expected", [
    (np.c_[[1.0, np.nan, 3.0, 4.0]], [1.0, 2.0, 3.0, 5.0], "not finite"),
    (np.c_[[1.0, 2.0, 3.0, 4.0]], [1.0, 2.0, np.inf, 5.0], "not finite"),
    (np.c_[[2.0, 2.0, 2.0, 2.0]], [1.0, 2.0, 3.0, 5.0], "constant"),
])
def test_bad_experiments_are_refused_naming_the_signal(u, y, expected):
    with pytest.raises(UserInputError, match=expected):
        check_experiment(Experiment(u, y, ("a",), "y", "rec.csv"))


def test_too_few_samples_for_the_delays():
    e = Experiment(np.c_[np.arange(15.0)], np.arange(15.0) ** 2, ("a",), "y", "short.csv")
    with pytest.raises(UserInputError, match="too few"):
        check_long_enough([e], max_lag=10, n_regressors=5)


def test_split_keeps_order():
    e = Experiment(np.c_[np.arange(10.0)], np.arange(10.0), ("a",), "y")
    tr, va = split_experiment(e, 0.7)
    assert tr.y.tolist() == list(range(7)) and va.y.tolist() == [7.0, 8.0, 9.0]
