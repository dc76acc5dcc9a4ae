# Float closed loop of any ECU calibration (maps or dynamic controllers) on the engine FMU over a cycle.
"""Run a controller set against the virtual engine over an operating trajectory, in float.

The controller is anything with ``init()`` and ``step(inputs) -> {actuator: value}`` (an
:class:`~dyncal_gen.controllers.EcuSetReference`, one element's reference, or a user object).
Each sample it receives the operating point (``n_eng``, ``tq_dem``) and the engine's outputs
of the previous sample (for elements with feedback, such as PI loops); it must return the four
actuators. Pure feedforward calibrations (static maps, inverse controllers) simply ignore the
measured signals. Commands are clipped to the signal table's ranges before they reach the engine.

Examples
--------
>>> from dyncal_gen.controllers.examples import demo_static_set
>>> from dyncal_gen.engine.build import cached_fmu                  # doctest: +SKIP
>>> log = run_closed_loop(cached_fmu(), demo_static_set().reference(), "eudc")  # doctest: +SKIP
>>> score_run(log)["torque_rmse_nm"]                                 # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from .errors import UserInputError
from .scoring import score_run
from .signals import ACTUATORS, MEASURED, SIGNALS

LOG_COLUMNS: tuple[str, ...] = ("time_s", "n_eng", "tq_dem", *ACTUATORS, *MEASURED)
"""Columns of the closed-loop log, in order."""


def _trajectory(traj):
    if isinstance(traj, (str, bytes)) or hasattr(traj, "__fspath__"):
        from .cycles import operating_trajectory

        return operating_trajectory(traj)
    return traj


def run_closed_loop(fmu, controller, traj, warmup_s: float = 5.0, parameters: dict | None = None,
                    port_map=None) -> dict:
    """Drive ``fmu`` over ``traj`` with the actuators commanded by ``controller``.

    Parameters
    ----------
    fmu : path
        Engine FMU.
    controller : object
        ``init()`` and ``step(inputs: dict) -> dict`` returning every actuator of
        :data:`~dyncal_gen.signals.ACTUATORS`.
    traj : Trajectory or str
        Operating trajectory (``time_s``, ``n_eng``, ``tq_dem`` at 10 Hz) or a cycle name.
    warmup_s : float
        The first operating point is held this long before logging starts, so the run begins
        from a warm, settled engine (as a test bed starts a cycle), not from the FMU's
        initial state.
    parameters, port_map : optional
        Passed to :class:`~dyncal_gen.engine.EngineSim`.

    Returns
    -------
    dict
        Column -> array, :data:`LOG_COLUMNS`.
    """
    from .engine import EngineSim

    traj = _trajectory(traj)
    n = len(traj.time_s)
    controller.init()
    lo = np.array([SIGNALS[a].minimum for a in ACTUATORS])
    hi = np.array([SIGNALS[a].maximum for a in ACTUATORS])

    def command(inputs: dict) -> dict:
        out = controller.step(inputs)
        missing = [a for a in ACTUATORS if a not in out]
        if missing:
            raise UserInputError(f"controller returned no command for {', '.join(missing)}")
        vals = np.clip([float(np.asarray(out[a])) for a in ACTUATORS], lo, hi)
        return dict(zip(ACTUATORS, vals.tolist()))

    log = {k: np.empty(n) for k in LOG_COLUMNS}
    log["time_s"][:] = traj.time_s
    log["n_eng"][:] = traj.n_eng
    log["tq_dem"][:] = traj.tq_dem
    first_in = {"n_eng": float(traj.n_eng[0]), "tq_dem": float(traj.tq_dem[0])}
    u = command(first_in)
    with EngineSim(fmu, parameters=parameters, port_map=port_map, start={"n_eng": first_in["n_eng"], **u}) as sim:
        y = sim.read()
        for _ in range(int(round(warmup_s / sim.dt))):
            y = sim.step({"n_eng": first_in["n_eng"], **command({**y, **first_in})})
        controller.init()  # the logged run starts from the controller's initial state
        for k in range(n):
            op = {"n_eng": float(traj.n_eng[k]), "tq_dem": float(traj.tq_dem[k])}
            u = command({**y, **op})
            y = sim.step({"n_eng": op["n_eng"], **u})
            for a in ACTUATORS:
                log[a][k] = u[a]
            for m in MEASURED:
                log[m][k] = y.get(m, np.nan)
    return log


def closed_loop_score(fmu, controller, traj, **kwargs) -> dict:
    """:func:`run_closed_loop` then :func:`~dyncal_gen.scoring.score_run`, plus the cycle's torque range
    and the torque RMSE as a percentage of it."""
    traj = _trajectory(traj)
    log = run_closed_loop(fmu, controller, traj, **kwargs)
    s = score_run(log)
    rng = float(np.max(traj.tq_dem) - np.min(traj.tq_dem))
    s["torque_range_nm"] = rng
    s["torque_rmse_percent_of_range"] = 100.0 * s["torque_rmse_nm"] / rng if rng > 0 else float("nan")
    s["cycle"] = getattr(traj, "name", "trajectory")
    s["samples"] = int(len(traj.time_s))
    return s
