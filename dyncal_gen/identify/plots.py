# Measured-vs-simulated plots of identified models (PNG, matplotlib's Agg backend).
"""Plots for identification results."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Sequence

import numpy as np

from ..fileio import write_bytes_atomic


def plot_measured_vs_simulated(path: str | Path, y: np.ndarray, yhat: np.ndarray, title: str = "",
                               ylabel: str = "y", sample_time: float = 0.1,
                               extra: Sequence[tuple[str, np.ndarray]] = ()) -> Path:
    """Write a PNG with the measured output, the free-run simulation and their error.

    Parameters
    ----------
    path : str or Path
        PNG file (written atomically).
    y, yhat : ndarray
        Measured and simulated output.
    title : str
        Figure title, e.g. the structure and its fit.
    ylabel : str
        Output name and unit.
    sample_time : float
        Seconds per sample for the time axis.
    extra : sequence of (label, ndarray)
        Further simulated curves to overlay (e.g. other structures).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(y)) * sample_time
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True,
                                   gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(t, y, color="black", lw=1.0, label="measured")
    ax.plot(t, yhat, color="tab:red", lw=1.0, label="simulated (free run)")
    for label, curve in extra:
        ax.plot(t, curve, lw=0.8, label=label)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    ax_e.plot(t, np.asarray(y) - np.asarray(yhat), color="tab:gray", lw=0.8)
    ax_e.set_ylabel("error")
    ax_e.set_xlabel("time [s]")
    ax_e.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return write_bytes_atomic(path, buf.getvalue())
