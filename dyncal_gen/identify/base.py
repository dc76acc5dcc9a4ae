# The common model interface every structure implements, evaluation, and the MIMO wrapper.
"""Common interface of the identification structures.

Every structure (polynomial NARX, NN-NARX, SSNN, Hammerstein-Wiener) is a
:class:`DynamicModel`: ``fit(experiments)``, ``simulate(u)`` (free run),
``predict(u, y)`` (one step ahead), ``n_params``, ``to_dict()`` /
``from_dict()``. A model keeps its input and output names, the normalisation
of its signals and the range each input covered in training.

Internally a structure works on normalised signals; subclasses implement the
``_fit_n``, ``_simulate_n`` and ``_predict_n`` hooks on those.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import ClassVar, Sequence

import numpy as np

from ..errors import UserInputError
from . import metrics
from .data import (Experiment, Scaling, as_experiments, check_experiment, check_long_enough,
                   check_same_signals, history)

FORMAT_VERSION = 1


def settings_to_dict(settings) -> dict:
    """Settings dataclass -> plain JSON (tuples become lists)."""
    return {f.name: (list(v) if isinstance(v := getattr(settings, f.name), tuple) else v)
            for f in dataclasses.fields(settings)}


def settings_from_dict(cls, d: dict, source: str = "settings"):
    """Plain JSON -> settings dataclass ``cls``, refusing unknown keys."""
    if not isinstance(d, dict):
        raise UserInputError("expected an object of settings", source=source)
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise UserInputError(f"unknown settings {unknown}; expected some of {sorted(names)}", source=source)
    kw = {}
    for k, v in d.items():
        kw[k] = tuple(v) if isinstance(v, list) and "tuple" in str(hints.get(k, "")) else v
    try:
        return cls(**kw)
    except (TypeError, ValueError) as exc:
        raise UserInputError(f"bad settings ({exc})", source=source) from None


class DynamicModel:
    """Base class of every identified single-output (MISO) dynamic model.

    Subclasses set ``structure`` (registry name) and ``Settings`` (a frozen
    dataclass) and implement the ``_..._n`` hooks on normalised signals.
    """

    structure: ClassVar[str] = ""
    Settings: ClassVar[type] = None

    def __init__(self, settings=None):
        self.settings = settings if settings is not None else self.Settings()
        self.input_names: tuple = ()
        self.output_name: str = ""
        self.u_scaling: Scaling | None = None
        self.y_scaling: Scaling | None = None
        self.input_ranges: dict = {}
        self.fit_info: dict = {}

    # ---- hooks for subclasses -------------------------------------------------------------
    @property
    def max_lag(self) -> int:
        """Number of initial output samples a free-run simulation takes from measurement."""
        raise NotImplementedError

    def _n_regressors(self, n_inputs: int) -> int:
        """Rough count of unknowns per sample, for the too-few-samples check."""
        return 1

    def _fit_n(self, train: list, validation: list) -> None:
        """Fit on normalised ``[(un, yn), ...]``; ``validation`` may be empty."""
        raise NotImplementedError

    def _simulate_n(self, un: np.ndarray, yn_hist: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _predict_n(self, un: np.ndarray, yn: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _params_to_dict(self) -> dict:
        raise NotImplementedError

    def _params_from_dict(self, d: dict) -> None:
        raise NotImplementedError

    @property
    def n_params(self) -> int:
        """Number of fitted parameters (weights, coefficients, breakpoint values)."""
        raise NotImplementedError

    # ---- public interface -----------------------------------------------------------------
    def _prepare(self, experiments) -> list[Experiment]:
        exps = as_experiments(experiments)
        for e in exps:
            check_experiment(e)
        check_same_signals(exps)
        return exps

    def fit(self, experiments, validation=None) -> "DynamicModel":
        """Fit on one or several experiments; ``validation`` (optional) is used for early stopping.

        Raises
        ------
        UserInputError
            Bad data (non-finite, constant, too short) or a training run whose
            loss or free-run simulation diverges.
        """
        exps = self._prepare(experiments)
        vals = self._prepare(validation) if validation is not None else []
        first = exps[0]
        self.input_names, self.output_name = tuple(first.input_names), first.output_name
        if vals:
            check_same_signals([first] + vals)
            check_long_enough(vals, self.max_lag, 0, what=f"validation of the {self.structure} structure")
        check_long_enough(exps, self.max_lag, self._n_regressors(first.n_inputs),
                          what=f"the {self.structure} structure requested")
        u_all = np.vstack([e.u for e in exps])
        y_all = np.concatenate([e.y for e in exps])
        method = getattr(self.settings, "normalisation", "minmax")
        self.u_scaling = Scaling.from_data(u_all, method)
        self.y_scaling = Scaling.from_data(y_all, method)
        self.input_ranges = {n: [float(u_all[:, j].min()), float(u_all[:, j].max())]
                             for j, n in enumerate(self.input_names)}
        train_n = [(self.u_scaling.apply(e.u), self.y_scaling.apply(e.y)) for e in exps]
        val_n = [(self.u_scaling.apply(e.u), self.y_scaling.apply(e.y)) for e in vals]
        self._fit_n(train_n, val_n)
        train_scores = evaluate(self, exps)
        if not math.isfinite(train_scores["rmse"]) or train_scores["rmse"] > 1e6 * float(np.ptp(y_all)):
            raise UserInputError(f"the {self.structure} training run diverged: its free-run simulation on "
                                 "the training data is not finite; try fewer terms, smaller delays or "
                                 "another structure", source=first.source)
        self.fit_info = dict(self.fit_info, train=train_scores)
        return self

    def _check_fitted(self):
        if self.u_scaling is None:
            raise UserInputError(f"the {self.structure} model is not fitted yet")

    def _inputs(self, u) -> np.ndarray:
        self._check_fitted()
        u = np.asarray(u, dtype=np.float64)
        if u.ndim == 1:
            u = u[:, None]
        if u.shape[1] != len(self.input_names):
            raise UserInputError(f"inputs have {u.shape[1]} columns; the model takes "
                                 f"{len(self.input_names)} ({', '.join(self.input_names)})", field="u")
        return self.u_scaling.apply(u)

    def simulate(self, u, y0=None) -> np.ndarray:
        """Free-run (parallel) simulation: the model feeds back its own output.

        Parameters
        ----------
        u : ndarray, shape (N, n_u)
            Inputs in physical units, columns in the order of ``input_names``.
        y0 : None, float or ndarray
            Measured output at the start (its first ``max_lag`` samples are
            copied to the result); None starts from the training mid-range.

        Returns
        -------
        ndarray, shape (N,)
        """
        un = self._inputs(u)
        hist = self.y_scaling.apply(history(y0, float(self.y_scaling.offset[0]), self.max_lag))
        yn = self._simulate_n(un, hist)
        return self.y_scaling.invert(yn)

    def predict(self, u, y) -> np.ndarray:
        """One-step-ahead prediction from measured inputs and measured past outputs."""
        un = self._inputs(u)
        yn = self.y_scaling.apply(np.asarray(y, dtype=np.float64).reshape(-1))
        return self.y_scaling.invert(self._predict_n(un, yn))

    def check_within_training_range(self, u, source: str = "inputs", margin: float = 0.0) -> None:
        """Refuse inputs outside the range each input covered in training.

        ``margin`` widens every range by that fraction of its width.
        """
        u = np.asarray(u, dtype=np.float64).reshape(-1, len(self.input_names))
        for j, name in enumerate(self.input_names):
            lo, hi = self.input_ranges[name]
            w = margin * (hi - lo)
            if u[:, j].min() < lo - w or u[:, j].max() > hi + w:
                raise UserInputError(f"values span {u[:, j].min():g}..{u[:, j].max():g}, outside the "
                                     f"training range {lo:g}..{hi:g} of this model", source=source,
                                     field=name)

    def to_dict(self) -> dict:
        """Plain JSON: structure, settings, signals, normalisation, ranges, parameters."""
        self._check_fitted()
        return {"format_version": FORMAT_VERSION, "structure": self.structure,
                "settings": settings_to_dict(self.settings),
                "inputs": list(self.input_names), "output": self.output_name,
                "u_scaling": self.u_scaling.to_dict(), "y_scaling": self.y_scaling.to_dict(),
                "input_ranges": {k: list(v) for k, v in self.input_ranges.items()},
                "n_params": self.n_params, "max_lag": self.max_lag,
                "params": self._params_to_dict(), "fit_info": self.fit_info}

    @classmethod
    def from_dict(cls, d: dict, source: str = "model") -> "DynamicModel":
        """Rebuild a fitted model from :meth:`to_dict` output."""
        try:
            m = cls(settings_from_dict(cls.Settings, d["settings"], source))
            m.input_names = tuple(str(n) for n in d["inputs"])
            m.output_name = str(d["output"])
            m.u_scaling = Scaling.from_dict(d["u_scaling"])
            m.y_scaling = Scaling.from_dict(d["y_scaling"])
            m.input_ranges = {str(k): [float(a), float(b)] for k, (a, b) in d["input_ranges"].items()}
            m.fit_info = dict(d.get("fit_info", {}))
            m._params_from_dict(d["params"])
        except UserInputError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise UserInputError(f"corrupt {cls.structure} model ({type(exc).__name__}: {exc})",
                                 source=source) from None
        if m.u_scaling.offset.size != len(m.input_names):
            raise UserInputError("corrupt model: input scaling does not match the inputs", source=source)
        return m


def evaluate(model: DynamicModel, experiments, skip: int | None = None, mode: str = "simulate") -> dict:
    """Scores of ``model`` on experiments, free-run (``simulate``) or one-step (``predict``).

    Each experiment starts from its measured first ``max_lag`` outputs; the
    first ``skip`` samples of each (default ``max_lag``) are left out of the
    scores so models of different lag compare on the same samples when given
    a common ``skip``.
    """
    exps = as_experiments(experiments)
    skip = model.max_lag if skip is None else max(int(skip), model.max_lag)
    ys, yh = [], []
    for e in exps:
        out = model.simulate(e.u, e.y) if mode == "simulate" else model.predict(e.u, e.y)
        ys.append(e.y[skip:])
        yh.append(out[skip:])
    with np.errstate(all="ignore"):
        return metrics.scores(np.concatenate(ys), np.concatenate(yh))


class MimoModel:
    """Several MISO models sharing the same inputs, one per output.

    Examples
    --------
    ``MimoModel({"tq_brk": m1, "nox": m2}).simulate(u)`` returns an ``(N, 2)``
    array, columns in the order of ``outputs``.
    """

    def __init__(self, models: dict):
        self.models = dict(models)

    @property
    def outputs(self) -> list:
        """Output names in column order."""
        return list(self.models)

    @property
    def n_params(self) -> int:
        """Total parameter count."""
        return sum(m.n_params for m in self.models.values())

    def simulate(self, u, y0: Sequence | None = None) -> np.ndarray:
        """Free-run simulation of every output; ``y0`` is per output (or None)."""
        y0 = [None] * len(self.models) if y0 is None else list(y0)
        return np.column_stack([m.simulate(u, y) for m, y in zip(self.models.values(), y0)])

    def to_dict(self) -> dict:
        """Plain JSON: one model dict per output."""
        return {"format_version": FORMAT_VERSION, "structure": "mimo",
                "models": {k: m.to_dict() for k, m in self.models.items()}}


def fit_mimo(make_model, experiments: Sequence[Experiment], outputs: Sequence[np.ndarray],
             output_names: Sequence[str]) -> MimoModel:
    """Fit one MISO model per output column on the same inputs.

    ``make_model()`` returns a fresh unfitted model; ``outputs[k]`` holds, per
    experiment, the record of output ``output_names[k]``.
    """
    models = {}
    for name, ys in zip(output_names, outputs):
        exps = [Experiment(e.u, y, e.input_names, name, e.source) for e, y in zip(experiments, ys)]
        models[name] = make_model().fit(exps)
    return MimoModel(models)
