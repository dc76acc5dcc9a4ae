# Run an engine FMU from Python: one instance, step by step or over whole input arrays.
"""High-level access to an engine FMU through fmpy.

:class:`EngineSim` wraps one FMU instance (ours or a user's through a port map) and
speaks canonical signal names only. FMPy is not thread-safe: use one instance per
process (the test bed, SIL and sweeps run FMUs in processes).

Examples
--------
>>> sim = EngineSim("engine.fmu")                                    # doctest: +SKIP
>>> y = sim.step({"n_eng": 2000, "m_inj": 20, "soi": -6, "egr_pos": 0, "vgt_pos": 60})  # doctest: +SKIP
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from .portmap import PortMap


def _fmpy():
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    return fmpy, FMU2Slave


class EngineSim:
    """One running engine FMU with canonical names.

    Parameters
    ----------
    fmu : path
        FMI 2.0 Co-Simulation FMU (binary for this platform).
    parameters : dict, optional
        FMU parameter name -> value, set before initialisation (e.g. ``{"airpath_mode": 1}``).
    port_map : PortMap, optional
        Maps canonical names to the FMU's own variables and units (bring-your-own FMU).
    dt : float
        Communication step in seconds (default 0.1 s, the 10 Hz of the test bed).
    start : dict, optional
        Inputs applied before initialisation (the engine initialises its actuators there).
    """

    def __init__(self, fmu, parameters: dict | None = None, port_map: PortMap | None = None,
                 dt: float = 0.1, start: dict | None = None):
        fmpy, FMU2Slave = _fmpy()
        fmu = Path(fmu)
        if not fmu.is_file():
            raise UserInputError("FMU file not found", source=str(fmu))
        try:
            md = fmpy.read_model_description(str(fmu))
        except Exception as exc:  # fmpy raises many types for a bad archive
            raise UserInputError(f"not a readable FMU ({exc})", source=str(fmu)) from None
        if md.coSimulation is None:
            raise UserInputError("FMU has no Co-Simulation interface", source=str(fmu))
        self.port_map = port_map or PortMap.identity()
        self.variables = {v.name: v for v in md.modelVariables}
        self.port_map.check_against(self.variables, str(fmu))
        self.dt = float(dt)
        self.time = 0.0
        self._tmp = tempfile.mkdtemp(prefix="dyncal-sim-")
        unzipdir = fmpy.extract(str(fmu), self._tmp)
        self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="engine")
        self._fmu.instantiate()
        self._fmu.setupExperiment(startTime=0.0)
        self._fmu.enterInitializationMode()
        for name, value in (parameters or {}).items():
            if name not in self.variables:
                raise UserInputError(f"FMU has no parameter '{name}'", source=str(fmu))
            self._fmu.setReal([self.variables[name].valueReference], [float(value)])
        self.inputs = self.port_map.available_inputs(self.variables)
        self.outputs = self.port_map.available_outputs(self.variables)
        self._in_vr = [self.variables[self.port_map.fmu_name(n)].valueReference for n in self.inputs]
        self._out_vr = [self.variables[self.port_map.fmu_name(n)].valueReference for n in self.outputs]
        self._in_scale = np.array([self.port_map.scale_offset(n) for n in self.inputs]).reshape(-1, 2)
        self._out_scale = np.array([self.port_map.scale_offset(n) for n in self.outputs]).reshape(-1, 2)
        self._u = {n: float(self.variables[self.port_map.fmu_name(n)].start or 0.0) *
                   self.port_map.scale_offset(n)[0] + self.port_map.scale_offset(n)[1]
                   for n in self.inputs}
        if start:
            self.set_inputs(start)
        self._fmu.exitInitializationMode()

    # -- inputs and outputs -----------------------------------------------------------
    def set_inputs(self, values: dict) -> None:
        """Set canonical inputs (those not given keep their last value)."""
        for k, v in values.items():
            if k not in self._u:
                raise UserInputError(f"engine has no input '{k}'; it has {', '.join(self.inputs)}")
            self._u[k] = float(v)
        raw = [(self._u[n] - off) / sc for n, (sc, off) in zip(self.inputs, self._in_scale)]
        self._fmu.setReal(self._in_vr, raw)

    def read(self) -> dict[str, float]:
        """Current outputs in canonical names and units."""
        raw = np.asarray(self._fmu.getReal(self._out_vr), dtype=float)
        phys = raw * self._out_scale[:, 0] + self._out_scale[:, 1]
        return dict(zip(self.outputs, phys.tolist()))

    def advance(self) -> None:
        """Integrate one communication step with the inputs held."""
        status = self._fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=self.dt)
        if status not in (0, None):
            raise RuntimeError(f"FMU doStep failed at t = {self.time:.3f} s (status {status})")
        self.time += self.dt

    def step(self, inputs: dict) -> dict[str, float]:
        """Apply ``inputs`` now, read the outputs at this instant, then advance one step.

        The outputs returned belong to the current time (sampled together with the
        inputs, as a test bed logs them); the engine then integrates to t + dt.
        """
        self.set_inputs(inputs)
        y = self.read()
        self.advance()
        return y

    def close(self) -> None:
        """Free the FMU instance and its unpacked files."""
        if getattr(self, "_fmu", None) is not None:
            try:
                self._fmu.terminate()
            finally:
                self._fmu.freeInstance()
                self._fmu = None
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):  # pragma: no cover - best effort at interpreter exit
        try:
            self.close()
        except Exception:
            pass


def simulate(fmu, inputs: dict, dt: float = 0.1, parameters: dict | None = None,
             port_map: PortMap | None = None) -> dict[str, np.ndarray]:
    """Run the FMU over input arrays sampled at ``dt``; return inputs and outputs as arrays.

    ``inputs`` maps canonical input names to equal-length arrays (sample k held from
    t_k to t_k + dt). The result holds ``time_s``, every input and every output; output
    sample k is read at t_k after input sample k was applied.
    """
    names = list(inputs)
    arrays = [np.asarray(inputs[n], dtype=float) for n in names]
    n = len(arrays[0]) if arrays else 0
    if any(len(a) != n for a in arrays):
        raise UserInputError("all input arrays must have the same length")
    first = {k: float(a[0]) for k, a in zip(names, arrays)} if n else {}
    with EngineSim(fmu, parameters=parameters, port_map=port_map, dt=dt, start=first) as sim:
        out = {k: np.empty(n) for k in sim.outputs}
        for i in range(n):
            y = sim.step({k: a[i] for k, a in zip(names, arrays)})
            for k, v in y.items():
                out[k][i] = v
    result = {"time_s": np.arange(n) * dt}
    result.update({k: a.copy() for k, a in zip(names, arrays)})
    result.update(out)
    return result


def settle(fmu, point: dict, parameters: dict | None = None, port_map: PortMap | None = None,
           dt: float = 0.1, max_time: float = 60.0, tolerance: float = 1e-4,
           min_time: float = 10.0) -> dict:
    """Hold ``point`` until the outputs stop moving; return outputs plus settling info.

    Settled means every output changed by less than ``tolerance`` (relative, with an
    absolute floor of the same size) over one second of engine time, after at least
    ``min_time`` seconds (longer than the NOx analyser's delay, which would otherwise
    look settled while it still shows the previous value).
    """
    with EngineSim(fmu, parameters=parameters, port_map=port_map, dt=dt, start=point) as sim:
        steps_per_s = max(1, int(round(1.0 / dt)))
        last = None
        t = 0.0
        while t < max_time:
            for _ in range(steps_per_s):
                y = sim.step(point)
            t = sim.time
            vec = np.array(list(y.values()))
            if last is not None and t >= min_time and np.all(np.abs(vec - last) <= tolerance * np.maximum(1.0, np.abs(last))):
                return {**sim.read(), "settled": True, "settle_time_s": round(t, 6)}
            last = vec
        return {**sim.read(), "settled": False, "settle_time_s": round(t, 6)}
