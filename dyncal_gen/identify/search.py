# The thesis's random structure search: random delays, neurons and epochs; best run on validation.
"""Random structure search (thesis section 5.3.3 and 6.3.4).

Each trial draws a structure at random (NN-NARX: input and output delays,
one or two hidden layers and their neurons, epochs; SSNN: states and epochs),
trains it from weights seeded by the trial and scores its free-run
simulation on the validation data. :func:`run_search_trial` is a pure function
of ``(spec, data, trial_seed)`` so a sweep can farm trials out (pass a
``map_fn`` such as a Dask client's ``map`` plus gather to :func:`random_search`).

Examples
--------
>>> spec = SearchSpec("narx", epochs=(1, 5), input_delays=(1, 2), output_delays=(1, 2))
>>> s = draw_settings(spec, 7)
>>> 1 <= s.input_delays <= 2 and s.seed == 7
True
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import UserInputError
from .base import evaluate, settings_to_dict
from .data import as_experiments
from .registry import make_model

SEARCHABLE = ("narx", "ssnn")


@dataclass(frozen=True)
class SearchSpec:
    """Ranges of a random structure search (inclusive integer ranges ``(low, high)``)."""

    structure: str = "narx"
    """``narx`` or ``ssnn``."""
    input_delays: tuple = (1, 20)
    """NN-NARX input lags (the thesis: 1-20)."""
    output_delays: tuple = (1, 20)
    """NN-NARX output lags (the thesis: 1-20)."""
    layers: tuple = (1, 2)
    """NN-NARX hidden layers (the thesis: 1 or 2)."""
    neurons_single: tuple = (1, 15)
    """Neurons of a single hidden layer (the thesis: 1-15)."""
    neurons_first: tuple = (1, 20)
    """Neurons of the first of two layers (the thesis: 1-20)."""
    neurons_second: tuple = (1, 15)
    """Neurons of the second of two layers, never more than the first (the thesis: 1-15)."""
    epochs: tuple = (1, 300)
    """NN-NARX training epochs (the thesis: 1-300)."""
    states: tuple = (2, 5)
    """SSNN states (the thesis: 2-5)."""
    ssnn_epochs: tuple = (20, 200)
    """SSNN training epochs (the thesis: 20-200)."""
    fixed: dict = field(default_factory=dict)
    """Settings every trial shares (e.g. ``{"warm_start_epochs": 10}``)."""

    def __post_init__(self):
        if self.structure not in SEARCHABLE:
            raise UserInputError(f"structure search covers {', '.join(SEARCHABLE)}, not '{self.structure}'",
                                 field="search")
        for name in ("input_delays", "output_delays", "layers", "neurons_single", "neurons_first",
                     "neurons_second", "epochs", "states", "ssnn_epochs"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise UserInputError(f"range {name} = ({lo}, {hi}) must satisfy 0 <= low <= high", field=name)

    @property
    def max_lag(self) -> int:
        """Largest lag any trial can have: trials are scored on the same samples after it."""
        if self.structure == "narx":
            return max(self.input_delays[1] + self.fixed.get("input_delay_start", 1) - 1, self.output_delays[1])
        return 1


def _draw(rng, rng_range):
    lo, hi = rng_range
    return int(rng.integers(lo, hi + 1))


def draw_settings(spec: SearchSpec, trial_seed: int):
    """The settings of one trial, a pure function of ``spec`` and ``trial_seed``."""
    rng = np.random.default_rng(trial_seed)
    if spec.structure == "narx":
        nu, ny = _draw(rng, spec.input_delays), _draw(rng, spec.output_delays)
        if _draw(rng, spec.layers) == 1:
            hidden = (_draw(rng, spec.neurons_single),)
        else:
            first = _draw(rng, spec.neurons_first)
            hidden = (first, min(_draw(rng, spec.neurons_second), first))
        opts = dict(input_delays=nu, output_delays=ny, hidden=hidden, epochs=_draw(rng, spec.epochs))
    else:
        opts = dict(n_states=_draw(rng, spec.states), epochs=_draw(rng, spec.ssnn_epochs))
    opts.update(spec.fixed)
    opts["seed"] = int(trial_seed)
    return make_model(spec.structure, opts).settings


def run_search_trial(spec: SearchSpec, data, trial_seed: int) -> dict:
    """Train and score one random structure.

    Parameters
    ----------
    spec : SearchSpec
    data : tuple
        ``(train, validation)``, each one experiment or a list of them.
    trial_seed : int
        Draws the structure and seeds the initial weights.

    Returns
    -------
    dict
        ``trial_seed``, ``structure``, ``settings``, ``n_params``, ``validation``
        and ``train`` scores (free run), ``train_seconds``, ``model`` (its
        JSON dict) and ``error`` (message of a failed run, else None).
    """
    train, validation = (as_experiments(d) for d in data)
    settings = draw_settings(spec, trial_seed)
    model = make_model(spec.structure, settings_to_dict(settings))
    out = {"trial_seed": int(trial_seed), "structure": spec.structure, "settings": settings_to_dict(settings),
           "error": None, "model": None, "n_params": None,
           "validation": {"r2": -math.inf, "fit_percent": -math.inf, "rmse": math.inf}, "train": None}
    t0 = time.perf_counter()
    try:
        model.fit(train, validation)
    except UserInputError as exc:
        if "diverged" not in str(exc):
            raise
        out["error"] = str(exc)
        out["train_seconds"] = time.perf_counter() - t0
        return out
    out["train_seconds"] = time.perf_counter() - t0
    out.update(n_params=model.n_params, model=model.to_dict(), train=model.fit_info.get("train"),
               validation=evaluate(model, validation, skip=spec.max_lag))
    return out


def trial_seeds(seed: int, n_trials: int) -> list[int]:
    """Independent, reproducible seeds of ``n_trials`` trials derived from ``seed``."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(int(seed)).spawn(int(n_trials))]


def best_trial(results: list[dict]) -> dict:
    """Highest validation fit; ties go to fewer parameters, then to the earlier trial."""
    ok = [r for r in results if r["error"] is None]
    if not ok:
        raise UserInputError(f"all {len(results)} search trials diverged (first: {results[0]['error']})",
                             field="search")
    return max(ok, key=lambda r: (r["validation"]["fit_percent"], -r["n_params"]))


def random_search(spec: SearchSpec, train, validation, n_trials: int, seed: int = 0, map_fn=map) -> dict:
    """Run ``n_trials`` random trials and keep the best on validation.

    ``map_fn(function, seeds)`` runs the trials (built-in ``map`` by default).
    Returns ``{"best": trial dict, "trials": [trial dicts without their model]}``.
    """
    if n_trials < 1:
        raise UserInputError("the search needs at least one trial", field="search")
    data = (as_experiments(train), as_experiments(validation))
    results = list(map_fn(functools.partial(run_search_trial, spec, data), trial_seeds(seed, n_trials)))
    best = best_trial(results)
    return {"best": best, "trials": [{k: v for k, v in r.items() if k != "model"} for r in results]}
