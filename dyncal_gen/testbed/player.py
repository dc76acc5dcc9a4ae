# Play a test plan on an engine FMU at 10 Hz with the dynamometer imposing speed; log every signal.
"""The transient test bed.

Each sample: the dynamometer sets ``n_eng``, the plan sets the excited actuators (or
air-path set-points), the fuel comes either from the plan (direct) or from the PI loop
tracking ``tq_dem``; every engine output is logged synchronously with the inputs.
"""

from __future__ import annotations

import numpy as np

from ..engine import EngineSim
from .fuel_loop import FuelLoopSettings, TorqueFuelLoop
from .plan import TestPlan

#: Actuator values used for channels the plan does not excite.
DEFAULT_ACTUATORS = {"soi": -6.0, "egr_pos": 0.0, "vgt_pos": 60.0}


def play(fmu, plan: TestPlan, parameters: dict | None = None, port_map=None,
         loop: FuelLoopSettings | None = None, defaults: dict | None = None) -> dict[str, np.ndarray]:
    """Play ``plan`` on ``fmu``; return the synchronous log (canonical names, arrays).

    The log holds ``time_s``, every commanded input (including the fuel the loop chose)
    and every engine output; ``tq_dem`` is logged when the plan has it.
    """
    params = dict(parameters or {})
    if plan.airpath:
        params.setdefault("airpath_mode", 1.0)
    fixed = {**DEFAULT_ACTUATORS, **(defaults or {})}
    n = len(plan.time_s)
    fuel_loop = TorqueFuelLoop(loop or FuelLoopSettings(dt=plan.dt)) if plan.fuel == "torque-loop" else None
    commanded = [c for c in ("n_eng", "m_inj", "soi", "egr_pos", "vgt_pos", "p_boost_sp", "egr_rate_sp")]

    def inputs_at(i: int, tq_meas: float) -> dict:
        u = {k: float(plan.channels[k][i]) if k in plan.channels else fixed.get(k) for k in commanded}
        if fuel_loop is not None:
            u["m_inj"] = fuel_loop.step(float(plan.channels["tq_dem"][i]), tq_meas, u["n_eng"])
        return {k: v for k, v in u.items() if v is not None}

    first = inputs_at(0, float(plan.channels.get("tq_dem", [0.0])[0]))
    if fuel_loop is not None:
        fuel_loop.integral = 0.0
    log: dict[str, np.ndarray] = {"time_s": plan.time_s.copy()}
    with EngineSim(fmu, parameters=params, port_map=port_map, dt=plan.dt,
                   start={k: v for k, v in first.items() if k in _inputs_of(fmu, port_map)}) as sim:
        accepted = set(sim.inputs)
        tq_meas = float(plan.channels.get("tq_dem", [0.0])[0])
        for i in range(n):
            u = {k: v for k, v in inputs_at(i, tq_meas).items() if k in accepted}
            y = sim.step(u)
            tq_meas = y.get("tq_brk", tq_meas)
            if i == 0:
                for k in (*u, *y):
                    log[k] = np.empty(n)
            for k, v in u.items():
                log[k][i] = v
            for k, v in y.items():
                log[k][i] = v
    if "tq_dem" in plan.channels:
        log["tq_dem"] = np.asarray(plan.channels["tq_dem"], float).copy()
    return log


def _inputs_of(fmu, port_map) -> set:
    """Canonical inputs the FMU accepts (read from its model description)."""
    import fmpy

    from ..engine.portmap import PortMap

    md = fmpy.read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    return set((port_map or PortMap.identity()).available_inputs(variables))
