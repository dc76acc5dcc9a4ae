# Black-box dynamic identification on recorded inputs/outputs (any source; independent of the engine).
"""Identification library: polynomial NARX / Volterra, NN-NARX, SSNN and Hammerstein-Wiener models.

Every structure fits on one or several :class:`Experiment` records, simulates
in free run, predicts one step ahead, counts its parameters and saves as plain
JSON (see :mod:`.registry`). Scores are the thesis's R^2, best fit (NRMSE) and
RMSE (:mod:`.metrics`), always in free run on validation data.
"""

from .base import DynamicModel, MimoModel, evaluate, fit_mimo
from .data import Experiment, Scaling, experiment_from_columns, load_csv, read_csv_columns, split_experiment
from .hammerstein_wiener import HammersteinWiener, HwSettings
from .metrics import fit_percent, r2, rmse, scores
from .nnarx import NnarxModel, NnarxSettings
from .polynomial import PolynomialNarx, PolynomialSettings, frols
from .registry import STRUCTURES, load_model, make_model, model_from_dict, save_model
from .search import SearchSpec, random_search, run_search_trial, trial_seeds
from .ssnn import SsnnModel, SsnnSettings

__all__ = ["DynamicModel", "MimoModel", "evaluate", "fit_mimo", "Experiment", "Scaling",
           "experiment_from_columns", "load_csv", "read_csv_columns", "split_experiment",
           "HammersteinWiener", "HwSettings", "fit_percent", "r2", "rmse", "scores", "NnarxModel",
           "NnarxSettings", "PolynomialNarx", "PolynomialSettings", "frols", "STRUCTURES", "load_model",
           "make_model", "model_from_dict", "save_model", "SearchSpec", "random_search", "run_search_trial",
           "trial_seeds", "SsnnModel", "SsnnSettings"]
