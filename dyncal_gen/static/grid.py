# The speed x torque grid: residence-time weights of a cycle, and filling the cells no setting reaches.
"""Grid helpers of the static calibration.

Examples
--------
>>> import numpy as np
>>> w = residence_weights(np.array([0.0, 1.0]), np.array([0.0, 10.0]),
...                       np.array([0.5, 0.5]), np.array([0.0, 10.0]))
>>> w.round(3).tolist()
[[0.25, 0.25], [0.25, 0.25]]
"""

from __future__ import annotations

import numpy as np

from ..controllers.lookup import prelookup


def residence_weights(speeds: np.ndarray, torques: np.ndarray, n_eng, tq_dem) -> np.ndarray:
    """Share of the cycle's time at each grid node (bilinear split of every sample; sums to 1).

    Samples outside the grid count at its edge (the map is flat there, as the ECU clips).
    """
    i, fi = prelookup(np.asarray(speeds, float), n_eng)
    j, fj = prelookup(np.asarray(torques, float), tq_dem)
    w = np.zeros((len(speeds), len(torques)))
    for di, wi in ((0, 1 - fi), (1, fi)):
        for dj, wj in ((0, 1 - fj), (1, fj)):
            np.add.at(w, (i + di, j + dj), wi * wj)
    return w / max(w.sum(), 1e-300)


def fill_infeasible(values: np.ndarray, feasible: np.ndarray) -> np.ndarray:
    """Fill the cells that are not ``feasible`` from their nearest feasible neighbour.

    Along the torque axis first (constant extrapolation: above full load the map holds the
    full-load setting, below motoring the lowest-load one, as production maps saturate); a
    speed line without any feasible cell copies the nearest speed line that has one.

    >>> v = np.array([[1.0, 2.0, np.nan], [np.nan, np.nan, np.nan]])
    >>> fill_infeasible(v, np.isfinite(v)).tolist()
    [[1.0, 2.0, 2.0], [1.0, 2.0, 2.0]]
    """
    out = np.array(values, dtype=float, copy=True)
    ns, nt = feasible.shape
    rows_ok = [i for i in range(ns) if feasible[i].any()]
    if not rows_ok:
        raise ValueError("no feasible cell to fill from")
    for i in rows_ok:
        idx = np.flatnonzero(feasible[i])
        for j in range(nt):
            if not feasible[i, j]:
                out[i, j] = values[i, idx[np.argmin(np.abs(idx - j))]]
    for i in range(ns):
        if i not in rows_ok:
            src = min(rows_ok, key=lambda r: (abs(r - i), r))
            out[i] = out[src]
    return out
