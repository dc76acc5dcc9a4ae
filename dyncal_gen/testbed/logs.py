# Test-bed logs: MDF4 (asammdf) and CSV writers/readers, analyser delay estimation and removal, splits.
"""Synchronous logs as written by the test bed, and what is done to them before identification.

Examples
--------
>>> import numpy as np
>>> x = np.repeat(np.random.default_rng(0).uniform(0, 1, 40), 10)
>>> y = np.concatenate([np.zeros(7), x[:-7]])
>>> estimate_delay(y, {"x": x}, max_lag=20, lags_s=(0.0,))
7
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from ..fileio import write_text_atomic
from ..signals import DIAGNOSTICS, SIGNALS


def _unit(name: str) -> str:
    sig = SIGNALS.get(name) or DIAGNOSTICS.get(name)
    return sig.unit if sig else ""


def columns_in_order(log: dict) -> list[str]:
    """``time_s`` first, then canonical signals in table order, then anything else sorted."""
    known = [n for n in (*SIGNALS, *DIAGNOSTICS) if n in log]
    rest = sorted(k for k in log if k not in known and k != "time_s")
    return ["time_s", *known, *rest]


def log_to_csv_text(log: dict) -> str:
    """CSV text with a fixed number format (same log, same bytes)."""
    cols = columns_in_order(log)
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    for row in zip(*(np.asarray(log[c], float) for c in cols)):
        buf.write(",".join(f"{v:.9g}" for v in row) + "\n")
    return buf.getvalue()


def write_csv(path, log: dict) -> Path:
    """Write the log as CSV atomically."""
    return write_text_atomic(path, log_to_csv_text(log))


def write_mdf4(path, log: dict, comment: str = "dyncal test bed") -> Path:
    """Write every signal of the log to an MDF 4.10 file (asammdf), atomically.

    Each channel carries its canonical name and unit, on the log's common time base.
    """
    from asammdf import MDF, Signal

    path = Path(path)
    t = np.asarray(log["time_s"], float)
    signals = [Signal(np.asarray(log[c], float), t, name=c, unit=_unit(c))
               for c in columns_in_order(log) if c != "time_s"]
    mdf = MDF(version="4.10")
    mdf.append(signals, comment=comment)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".mf4", dir=path.parent)
    os.close(fd)
    try:
        mdf.save(tmp, overwrite=True)
        mdf.close()
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def read_mdf4(path) -> dict[str, np.ndarray]:
    """Read an MDF4 log back into canonical arrays (``time_s`` from the first channel's master)."""
    from asammdf import MDF

    out: dict[str, np.ndarray] = {}
    with MDF(str(path)) as mdf:
        for name in mdf.channels_db:
            if name in ("time", "t"):
                continue
            sig = mdf.get(name)
            out.setdefault("time_s", np.asarray(sig.timestamps, float))
            out[name] = np.asarray(sig.samples, float)
    return out


def estimate_delay(delayed: np.ndarray, references: dict, max_lag: int,
                   lags_s=(0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0), dt: float = 0.1) -> int:
    """Transport delay (samples) of an analyser signal behind the fast signals that drive it.

    The analyser is modelled as it is built: a transport delay k and a first-order lag
    tau after a static function of the fast measured signals (fuel, speed, EGR rate,
    lambda, soi). For every (k, tau) on a grid the references are lagged by tau and
    shifted by k, a quadratic static model is fitted by least squares, and the k of the
    smallest residual is returned: the pure transport delay, which is what the thesis
    removed (38 samples), the lag staying part of the dynamics to identify. No knowledge
    of the true port signal is needed, as on a real test bed.
    """
    y = np.asarray(delayed, float)
    R = np.column_stack([np.asarray(v, float) for v in references.values()])
    R = (R - R.mean(axis=0)) / np.maximum(R.std(axis=0), 1e-12)
    n = len(y)
    if max_lag >= n // 2:
        raise UserInputError(f"record too short ({n} samples) for a delay search up to {max_lag}")
    iu = np.triu_indices(R.shape[1])
    best, best_err = 0, np.inf
    for tau in lags_s:
        a = np.exp(-dt / tau) if tau > 0 else 0.0
        Rf = R.copy()
        for t in range(1, n):           # first-order lag of each reference
            Rf[t] = a * Rf[t - 1] + (1.0 - a) * R[t]
        # quadratic features: engine-out emissions are far from linear in fuel, EGR and soi
        X = np.column_stack([Rf, (Rf[:, :, None] * Rf[:, None, :])[:, iu[0], iu[1]], np.ones(n)])
        for k in range(max_lag + 1):
            A, rhs = X[: n - k], y[k:]
            coef, *_ = np.linalg.lstsq(A, rhs, rcond=None)
            err = float(np.mean((A @ coef - rhs) ** 2))
            if err < best_err - 1e-12:
                best, best_err = k, err
    return best


def remove_delay(log: dict, column: str, lag: int) -> dict:
    """Shift ``column`` back by ``lag`` samples and trim every signal to the common span."""
    if lag == 0:
        return {k: np.asarray(v).copy() for k, v in log.items()}
    n = len(log["time_s"])
    out = {k: np.asarray(v)[: n - lag].copy() for k, v in log.items()}
    out[column] = np.asarray(log[column])[lag:].copy()
    return out


def split(log: dict, fraction: float) -> tuple[dict, dict]:
    """Split a log in time: the first ``fraction`` for training, the rest for validation."""
    if not 0.1 <= fraction <= 0.95:
        raise UserInputError(f"expected a split fraction between 0.1 and 0.95, got {fraction}")
    n = len(log["time_s"])
    k = int(round(n * fraction))
    train = {c: np.asarray(v)[:k].copy() for c, v in log.items()}
    val = {c: np.asarray(v)[k:].copy() for c, v in log.items()}
    return train, val
