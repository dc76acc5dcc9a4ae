# A user's own speed trace from CSV (time_s, speed_kmh), checked and resampled to 10 Hz.
"""Read a drive cycle from any CSV file with ``time_s`` and ``speed_kmh`` columns.

Extra columns are ignored. Every problem is refused with a
:class:`~dyncal_gen.errors.UserInputError` that names the file and the column (and the line):
missing column, empty or non-numeric cell, NaN or infinite value, negative time, time that does
not increase, negative speed, or fewer than two rows / less than one 10 Hz step.

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "ramp.csv"
>>> _ = p.write_text("time_s,speed_kmh,comment\\n0,0,start\\n2,36,end\\n")
>>> t, v = read_speed_csv(p)
>>> t.size, float(v[10])
(21, 18.0)
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from .resample import SAMPLE_TIME_S, resample_10hz

REQUIRED_COLUMNS: tuple[str, ...] = ("time_s", "speed_kmh")
"""Columns a cycle CSV must have (header row, any order, extra columns ignored)."""


def read_columns(path: str | Path, columns: tuple[str, ...]) -> tuple[dict[str, np.ndarray], list[int]]:
    """Read named numeric columns of a CSV with a header row.

    Returns the columns as float arrays (NaN and inf are kept, as ``float`` parses them, for the
    caller to judge) and the file line number of every data row. Blank lines are skipped.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise UserInputError("file not found", source=str(path)) from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise UserInputError(f"not a readable CSV text file ({exc})", source=str(path)) from None
    numbered = [(i + 1, r) for i, r in enumerate(rows) if any(c.strip() for c in r)]
    if not numbered:
        raise UserInputError(f"empty file; expected a header with {', '.join(columns)}",
                             source=str(path))
    _, header = numbered[0]
    header = [h.strip() for h in header]
    index = {}
    for col in columns:
        if col not in header:
            raise UserInputError(f"missing column; expected a header with {', '.join(columns)}, "
                                 f"got {', '.join(header) or 'nothing'}", source=str(path), field=col)
        index[col] = header.index(col)
    values = {col: [] for col in columns}
    lines = []
    for line, row in numbered[1:]:
        for col, i in index.items():
            cell = row[i].strip() if i < len(row) else ""
            try:
                values[col].append(float(cell))
            except ValueError:
                raise UserInputError(f"line {line}: expected a number, got {cell!r}",
                                     source=str(path), field=col) from None
        lines.append(line)
    return {col: np.asarray(v, dtype=float) for col, v in values.items()}, lines


def check_time(path: str | Path, time_s: np.ndarray, lines: list[int]) -> None:
    """Refuse non-finite, negative or non-increasing times, naming the first bad line."""
    bad = np.flatnonzero(~np.isfinite(time_s))
    if bad.size:
        raise UserInputError(f"line {lines[bad[0]]}: expected a finite time, got {time_s[bad[0]]}",
                             source=str(path), field="time_s")
    bad = np.flatnonzero(time_s < 0)
    if bad.size:
        raise UserInputError(f"line {lines[bad[0]]}: expected a time >= 0, got {time_s[bad[0]]}",
                             source=str(path), field="time_s")
    bad = np.flatnonzero(np.diff(time_s) <= 0)
    if bad.size:
        k = bad[0] + 1
        raise UserInputError(f"line {lines[k]}: expected increasing times, got {time_s[k]} after "
                             f"{time_s[k - 1]}", source=str(path), field="time_s")


def read_speed_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] and speed [km/h] of a CSV cycle, checked and resampled to 10 Hz."""
    cols, lines = read_columns(path, REQUIRED_COLUMNS)
    t, v = cols["time_s"], cols["speed_kmh"]
    if t.size < 2:
        raise UserInputError(f"too few rows: expected at least 2 data rows, got {t.size}",
                             source=str(path), field="time_s")
    check_time(path, t, lines)
    if t[-1] - t[0] < SAMPLE_TIME_S - 1e-9:
        raise UserInputError(f"expected the times to span at least {SAMPLE_TIME_S} s (one 10 Hz "
                             f"step), got {t[-1] - t[0]:g} s", source=str(path), field="time_s")
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise UserInputError(f"line {lines[bad[0]]}: expected a finite speed, got {v[bad[0]]}",
                             source=str(path), field="speed_kmh")
    bad = np.flatnonzero(v < 0)
    if bad.size:
        raise UserInputError(f"line {lines[bad[0]]}: expected a speed >= 0 km/h, got {v[bad[0]]}",
                             source=str(path), field="speed_kmh")
    return resample_10hz(t, v)
