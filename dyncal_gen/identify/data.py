# Recorded experiments for identification: CSV reading, checks, splits, normalisation, lags.
"""Data handling for black-box identification.

An :class:`Experiment` is one contiguous record: inputs ``u`` of shape
``(N, n_u)`` and one output ``y`` of shape ``(N,)`` sampled at a fixed rate.
Several experiments are fitted together; lagged regressors never straddle two
experiments. Nothing here knows about engines: any CSV with any column names
will do.

Examples
--------
>>> import numpy as np
>>> e = Experiment(np.c_[np.arange(5.0)], np.arange(5.0) ** 2, ("a",), "y")
>>> e.n_samples, e.n_inputs
(5, 1)
>>> s = Scaling.from_data(np.array([[0.0], [4.0]]), "minmax")
>>> s.apply(np.array([[2.0]])).tolist()
[[0.0]]
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import UserInputError

NORMALISATIONS = ("minmax", "standard", "none")


@dataclass(frozen=True)
class Experiment:
    """One contiguous record of inputs and one output.

    Attributes
    ----------
    u : ndarray, shape (N, n_u)
        Inputs, one column per input, physical units.
    y : ndarray, shape (N,)
        Output, physical units.
    input_names : tuple of str
        Name of each input column.
    output_name : str
        Name of the output.
    source : str
        Where the record came from (file name), used in error messages.
    """

    u: np.ndarray
    y: np.ndarray
    input_names: tuple = ("u1",)
    output_name: str = "y"
    source: str = "<array>"

    def __post_init__(self):
        u = np.asarray(self.u, dtype=np.float64)
        if u.ndim == 1:
            u = u[:, None]
        y = np.asarray(self.y, dtype=np.float64).reshape(-1)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "y", y)
        names = tuple(self.input_names)
        if len(names) != u.shape[1]:
            names = tuple(f"u{i + 1}" for i in range(u.shape[1]))
        object.__setattr__(self, "input_names", names)
        if u.shape[0] != y.shape[0]:
            raise UserInputError(f"inputs have {u.shape[0]} samples but the output has {y.shape[0]}",
                                 source=self.source)

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.y.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs n_u."""
        return int(self.u.shape[1])

    def slice(self, start: int, stop: int | None = None) -> "Experiment":
        """The samples ``start:stop`` as a new experiment (same names and source)."""
        return Experiment(self.u[start:stop], self.y[start:stop], self.input_names,
                          self.output_name, self.source)


def as_experiments(data) -> list[Experiment]:
    """Accept one :class:`Experiment`, a list of them, or a ``(u, y)`` pair; return a list."""
    if isinstance(data, Experiment):
        return [data]
    if isinstance(data, tuple) and len(data) == 2 and not isinstance(data[0], Experiment):
        return [Experiment(data[0], data[1])]
    out = list(data)
    if not out or not all(isinstance(e, Experiment) for e in out):
        raise UserInputError("expected one or more experiments (u, y records)")
    return out


def read_csv_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Read a CSV with a header row into ``{column name: float array}``.

    Empty cells become NaN (reported later by :func:`check_experiment`); a cell
    that is not a number is refused with its row and column.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise UserInputError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UserInputError(f"cannot read as CSV ({exc})", source=str(path)) from None
    if not rows:
        raise UserInputError("empty file; expected a header row with column names", source=str(path))
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if any(c.strip() for c in r)]
    cols = {h: np.empty(len(body)) for h in header if h}
    for i, row in enumerate(body):
        if len(row) < len(header):
            row = row + [""] * (len(header) - len(row))
        for h, cell in zip(header, row):
            if not h:
                continue
            cell = cell.strip()
            if cell == "":
                cols[h][i] = math.nan
                continue
            try:
                cols[h][i] = float(cell)
            except ValueError:
                raise UserInputError(f"row {i + 2}: '{cell}' is not a number", source=str(path),
                                     field=h) from None
    return cols


def experiment_from_columns(columns: dict[str, np.ndarray], inputs: Sequence[str], output: str,
                            source: str = "<columns>") -> Experiment:
    """Pick the named input columns and output column; refuse missing names."""
    for name in list(inputs) + [output]:
        if name not in columns:
            avail = ", ".join(columns) or "none"
            raise UserInputError(f"column not found (columns in the file: {avail})", source=source,
                                 field=name)
    u = np.column_stack([columns[n] for n in inputs]) if inputs else np.empty((len(columns[output]), 0))
    return Experiment(u, columns[output], tuple(inputs), output, source)


def load_csv(path: str | Path, inputs: Sequence[str], output: str) -> Experiment:
    """Read one experiment from a CSV file (any column names) and check it.

    Parameters
    ----------
    path : str or Path
        CSV file with a header row.
    inputs : sequence of str
        Input column names, in model order.
    output : str
        Output column name.
    """
    exp = experiment_from_columns(read_csv_columns(path), inputs, output, source=str(path))
    check_experiment(exp)
    return exp


def check_experiment(exp: Experiment, min_samples: int = 2) -> None:
    """Refuse non-finite values, constant signals and records too short to use.

    Raises
    ------
    UserInputError
        Naming the file, the column and the first offending row (CSV line numbers
        count the header as line 1).
    """
    if exp.n_inputs == 0:
        raise UserInputError("no inputs given; expected at least one input column", source=exp.source)
    if exp.n_samples < min_samples:
        raise UserInputError(f"{exp.n_samples} samples; expected at least {min_samples}", source=exp.source)
    signals = [(n, exp.u[:, j]) for j, n in enumerate(exp.input_names)] + [(exp.output_name, exp.y)]
    for name, x in signals:
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise UserInputError(f"{bad.size} rows are not finite numbers (NaN, inf or empty; first at line "
                                 f"{bad[0] + 2}); expected finite values in every row",
                                 source=exp.source, field=name)
        if np.abs(x).max() > 1e150:
            raise UserInputError(f"values up to {np.abs(x).max():.3g} are too large to identify from",
                                 source=exp.source, field=name)
    for name, x in signals:
        if np.ptp(x) <= 1e-12 * max(1.0, abs(float(x[0]))):
            raise UserInputError(f"signal is constant ({x[0]:g}); it carries no information to identify "
                                 "from", source=exp.source, field=name)


def check_same_signals(experiments: Sequence[Experiment]) -> None:
    """All experiments must have the same inputs (in the same order) and output."""
    first = experiments[0]
    for e in experiments[1:]:
        if e.input_names != first.input_names or e.output_name != first.output_name:
            raise UserInputError(f"signals {list(e.input_names)} -> {e.output_name} differ from "
                                 f"{list(first.input_names)} -> {first.output_name} of {first.source}",
                                 source=e.source)


def check_long_enough(experiments: Sequence[Experiment], max_lag: int, n_regressors: int = 1,
                      what: str = "the requested delays") -> None:
    """Each experiment needs enough samples beyond the lag window to fit anything."""
    need = max_lag + max(10, n_regressors + 1)
    for e in experiments:
        if e.n_samples < need:
            raise UserInputError(f"{e.n_samples} samples are too few for {what} (largest lag {max_lag}, "
                                 f"{n_regressors} regressors): need at least {need}", source=e.source)


def split_experiment(exp: Experiment, fraction: float) -> tuple[Experiment, Experiment]:
    """First ``fraction`` of the samples for training, the rest for validation."""
    if not 0.0 < fraction < 1.0:
        raise UserInputError(f"split fraction {fraction} must lie strictly between 0 and 1", field="split")
    k = int(round(exp.n_samples * fraction))
    if k < 2 or exp.n_samples - k < 2:
        raise UserInputError(f"split {fraction} of {exp.n_samples} samples leaves an empty part",
                             source=exp.source, field="split")
    return exp.slice(0, k), exp.slice(k)


@dataclass(frozen=True)
class Scaling:
    """Affine normalisation ``x_n = (x - offset) / scale`` per column.

    Attributes
    ----------
    offset : ndarray
        Subtracted first (mid-range for ``minmax``, mean for ``standard``).
    scale : ndarray
        Divided next (half-range for ``minmax`` so data spans [-1, 1]; standard
        deviation for ``standard``).
    """

    offset: np.ndarray
    scale: np.ndarray

    @classmethod
    def from_data(cls, x: np.ndarray, method: str = "minmax") -> "Scaling":
        """Scaling that maps the columns of ``x`` to [-1, 1] (minmax), zero mean and unit std
        (standard), or leaves them as they are (none)."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if method == "minmax":
            lo, hi = x.min(axis=0), x.max(axis=0)
            offset, scale = 0.5 * (hi + lo), 0.5 * (hi - lo)
        elif method == "standard":
            offset, scale = x.mean(axis=0), x.std(axis=0)
        elif method == "none":  # physical units, e.g. polynomial terms to read as physical coefficients
            offset, scale = np.zeros(x.shape[1]), np.ones(x.shape[1])
        else:
            raise UserInputError(f"unknown normalisation '{method}'; expected one of {NORMALISATIONS}",
                                 field="normalisation")
        scale = np.where(scale > 0, scale, 1.0)
        return cls(offset, scale)

    def apply(self, x: np.ndarray) -> np.ndarray:
        """Physical -> normalised."""
        return (np.asarray(x, dtype=np.float64) - self.offset) / self.scale

    def invert(self, xn: np.ndarray) -> np.ndarray:
        """Normalised -> physical."""
        return np.asarray(xn, dtype=np.float64) * self.scale + self.offset

    def to_dict(self) -> dict:
        """Plain JSON (lists of floats)."""
        return {"offset": np.atleast_1d(self.offset).tolist(), "scale": np.atleast_1d(self.scale).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Scaling":
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(d["offset"], dtype=np.float64), np.asarray(d["scale"], dtype=np.float64))


def lagged(x: np.ndarray, lags: Sequence[int], start: int) -> np.ndarray:
    """Columns ``x[t - lag]`` for ``t = start .. N-1`` and each lag (in the order given).

    Parameters
    ----------
    x : ndarray, shape (N,)
    lags : sequence of int
        Non-negative lags.
    start : int
        First sample that gets a row; must be at least ``max(lags)``.

    Examples
    --------
    >>> lagged(np.arange(5.0), [1, 2], 2).tolist()
    [[1.0, 0.0], [2.0, 1.0], [3.0, 2.0]]
    """
    n = x.shape[0]
    return np.column_stack([x[start - k:n - k] for k in lags]) if lags else np.empty((n - start, 0))


def history(y0, y_offset: float, n: int) -> np.ndarray:
    """The first ``n`` output samples a free-run simulation starts from.

    ``y0`` may be None (the training mean/mid-range ``y_offset`` is used), a scalar
    (held), or an array whose first ``n`` entries are the measured start.
    """
    if n == 0:
        return np.empty(0)
    if y0 is None:
        return np.full(n, float(y_offset))
    y0 = np.atleast_1d(np.asarray(y0, dtype=np.float64))
    if y0.size == 1:
        return np.full(n, float(y0[0]))
    if y0.size < n:
        raise UserInputError(f"initial output history has {y0.size} samples; the model needs {n}",
                             field="y0")
    return y0[:n].copy()
