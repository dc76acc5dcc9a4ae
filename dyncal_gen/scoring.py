# Run scores shared by the closed-loop float runs, the SIL and the reports (thesis eq. 3.15 and friends).
"""Scores of one run over a cycle, from the plant's true signals.

Examples
--------
>>> import numpy as np
>>> s = score_run({"tq_dem": np.array([10., 20.]), "tq_brk": np.array([11., 19.]),
...                "m_inj": np.array([4., 6.]), "nox_true": np.array([100., 200.]),
...                "pm": np.array([1., 3.])})
>>> s["fuel_economy_nm_per_mg"], s["nox_mean_ppm"], s["torque_rmse_nm"]
(1.5, 150.0, 1.0)
"""

from __future__ import annotations

import numpy as np

from .signals import ACTUATORS


def total_variation(x) -> float:
    """Sum of absolute sample-to-sample changes (how much an actuator moves)."""
    x = np.asarray(x, dtype=float)
    return float(np.abs(np.diff(x)).sum()) if x.size > 1 else 0.0


def score_run(log: dict) -> dict:
    """Fuel economy e = mean tq_brk / mean m_inj [Nm/mg], mean NOx [ppm] (true, at the port),
    mean PM [g/h], torque RMSE and 95th-percentile absolute error [Nm], actuator total variation."""
    tq, dem = np.asarray(log["tq_brk"], float), np.asarray(log["tq_dem"], float)
    err = tq - dem
    nox = log["nox_true"] if "nox_true" in log else log["nox"]
    out = {
        "fuel_economy_nm_per_mg": float(np.mean(tq) / np.mean(log["m_inj"])),
        "nox_mean_ppm": float(np.mean(nox)),
        "pm_mean_gph": float(np.mean(log["pm"])),
        "torque_rmse_nm": float(np.sqrt(np.mean(err ** 2))),
        "torque_p95_abs_error_nm": float(np.percentile(np.abs(err), 95)),
        "fuel_mean_mg": float(np.mean(log["m_inj"])),
        "torque_mean_nm": float(np.mean(tq)),
    }
    out["total_variation"] = {a: total_variation(log[a]) for a in ACTUATORS if a in log}
    return out
