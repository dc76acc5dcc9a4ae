# Random structure search: reproducible trials, the best kept on validation.
import pytest

from dyncal_gen.errors import UserInputError
from dyncal_gen.identify import SearchSpec, random_search, run_search_trial, trial_seeds
from dyncal_gen.identify.search import draw_settings
from dyncal_gen.identify.synthetic import nonlinear_plant

SMALL = dict(input_delays=(1, 3), output_delays=(1, 2), layers=(1, 2), neurons_single=(1, 4),
             neurons_first=(1, 4), neurons_second=(1, 3), epochs=(1, 8), fixed={"warm_start_epochs": 5})
from dyncal_gen.identify.threads import limit_threads

limit_threads(1)


@pytest.fixture(scope="module")
def data():
    return nonlinear_plant(400, seed=21, noise=0.3), nonlinear_plant(300, seed=22)


def test_trial_is_a_pure_function_of_its_seed(data):
    spec = SearchSpec("narx", **SMALL)
    a = run_search_trial(spec, data, 12345)
    b = run_search_trial(spec, data, 12345)
    assert a["settings"] == b["settings"] and a["model"] == b["model"] and a["validation"] == b["validation"]
    assert a["settings"]["seed"] == 12345 and 1 <= a["settings"]["input_delays"] <= 3


def test_drawn_structures_respect_the_thesis_rules():
    spec = SearchSpec("narx")
    for s in (draw_settings(spec, k) for k in range(40)):
        assert 1 <= s.input_delays <= 20 and 1 <= s.output_delays <= 20 and 1 <= s.epochs <= 300
        if len(s.hidden) == 1:
            assert 1 <= s.hidden[0] <= 15
        else:
            assert 1 <= s.hidden[1] <= s.hidden[0] <= 20
    for s in (draw_settings(SearchSpec("ssnn"), k) for k in range(20)):
        assert 2 <= s.n_states <= 5 and 20 <= s.epochs <= 200


def test_search_keeps_the_best_on_validation_and_is_reproducible(data):
    spec = SearchSpec("ssnn", states=(2, 3), ssnn_epochs=(2, 6), fixed={"warm_start_epochs": 4})
    res = random_search(spec, data[0], data[1], n_trials=3, seed=5)
    fits = [t["validation"]["fit_percent"] for t in res["trials"]]
    assert res["best"]["validation"]["fit_percent"] == max(fits)
    assert [t["trial_seed"] for t in res["trials"]] == trial_seeds(5, 3)
    again = random_search(spec, data[0], data[1], n_trials=3, seed=5)
    assert again["best"]["model"] == res["best"]["model"]


def test_unsearchable_structure_is_refused():
    with pytest.raises(UserInputError, match="structure search"):
        SearchSpec("hw")
