# The backward vehicle model: vehicle settings from TOML and vehicle speed -> engine speed and torque.
"""Backward (speed-driven) vehicle model.

A drive cycle prescribes the vehicle speed; the engine must deliver whatever the car needs to
follow it. :func:`engine_demand` walks the trace at 10 Hz and returns the engine speed ``n_eng``
[rpm] and the brake torque ``tq_dem`` [Nm] the engine has to produce:

* road load ``f0 + f1 v + f2 v^2`` (coast-down form, v in km/h) plus the inertia of the car and
  its wheels, ``(m + J_wheels / r^2) a``, at the wheel;
* through the gear and final drive with the driveline efficiency (divided by it when driving,
  multiplied when the wheels drive the engine);
* plus the engine's own inertia, ``J_engine dw/dt``, taken from the engine speed trace. With the
  clutch closed this is exactly the classic equivalent mass ``J_engine (i_gear i_final)^2 / r^2``;
  taking it from the speed trace keeps it right while the clutch slips or is open;
* limited below by the engine's motoring torque (fuel cut, a line in engine speed): whatever
  more braking the car needs comes from the friction brakes.

Gears follow a shift schedule by vehicle speed with hysteresis. The clutch slips at launch, so
the engine speed blends from idle to the first-gear speed up to ``clutch_engaged_kmh``; it opens
when the car coasts to rest (below ``declutch_below_kmh``, or where the regulation says so) and
at standstill, where the engine idles. A change of gear or clutch state that would make the engine
speed jump opens the clutch for ``shift_time_s`` while the engine speed ramps to its new value:
no step in ``n_eng`` is larger than one ramp increment, which an imposed-speed engine model needs.

Examples
--------
>>> import numpy as np
>>> car = load_vehicle(None)
>>> t = np.arange(0, 101) / 10.0
>>> demand = engine_demand(t, np.full(t.size, 50.0), car)
>>> int(demand.gear[-1]), round(float(demand.n_eng[-1]))
(4, 1466)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from ..fileio import read_toml

DEFAULT_VEHICLE: str = "c-segment"
"""Name of the vehicle shipped in ``cycles/vehicles/`` and used when none is given."""

STANDSTILL_KMH: float = 0.5
"""Below this speed the car counts as standing: clutch open, engine at idle."""

SPEED_JUMP_RPM: float = 50.0
"""A change of gear or clutch state that moves the engine speed by more than this is ramped."""

_RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class Vehicle:
    """Settings of the backward vehicle model (one TOML file per vehicle, fields as named here)."""

    name: str
    """Vehicle name (informative)."""
    test_mass_kg: float
    """Test mass of the car [kg] (the inertia class on the chassis dynamometer)."""
    f0_n: float
    """Constant road-load coefficient [N] (rolling resistance)."""
    f1_n_per_kmh: float
    """Road-load coefficient proportional to speed [N/(km/h)]."""
    f2_n_per_kmh2: float
    """Road-load coefficient proportional to speed squared [N/(km/h)^2] (aerodynamic drag)."""
    wheel_radius_m: float
    """Dynamic rolling radius of the driven wheels [m]."""
    wheel_inertia_kgm2: float
    """Rotating inertia of all four wheels with brakes and half-shafts [kg m^2]."""
    gear_ratios: tuple[float, ...]
    """Gearbox ratios, first gear first, strictly decreasing."""
    final_drive_ratio: float
    """Final drive (differential) ratio."""
    driveline_efficiency: float
    """Efficiency of gearbox and final drive together, in (0, 1]."""
    upshift_kmh: tuple[float, ...]
    """Vehicle speed [km/h] at which gear i+1 shifts up to i+2; one per gear but the top."""
    downshift_kmh: tuple[float, ...]
    """Vehicle speed [km/h] at which gear i+2 shifts down to i+1; each below its upshift."""
    shift_time_s: float
    """Time the clutch stays open while the engine speed moves to a new gear [s]."""
    idle_speed_rpm: float
    """Engine idle speed [rpm]."""
    max_engine_speed_rpm: float
    """Highest engine speed the shift schedule may ask for [rpm]; faster cycles are refused."""
    engine_inertia_kgm2: float
    """Engine inertia with flywheel and clutch [kg m^2]."""
    motoring_torque_nm: float
    """Brake torque of the engine driven by the car with fuel cut, at idle speed [Nm], <= 0.
    The engine cannot brake harder: whatever more the car needs comes from the friction brakes."""
    motoring_torque_per_krpm: float
    """Change of the motoring torque per 1000 rpm above idle [Nm/krpm], <= 0 (friction grows
    with speed); 0 gives a constant limit."""
    accessory_torque_nm: float
    """Torque taken by accessories (alternator, pumps) at all times [Nm], >= 0."""
    clutch_engaged_kmh: float
    """Speed [km/h] in first gear by which the launch clutch has fully engaged."""
    declutch_below_kmh: float
    """When decelerating below this speed [km/h] the clutch is opened and the engine idles."""

    @property
    def gears(self) -> int:
        """Number of forward gears."""
        return len(self.gear_ratios)

    def overall_ratio(self, gear: int) -> float:
        """Engine to wheel speed ratio in ``gear`` (1-based), gearbox times final drive."""
        return self.gear_ratios[gear - 1] * self.final_drive_ratio

    def rpm_per_kmh(self, gear: int) -> float:
        """Engine speed [rpm] per km/h of vehicle speed in ``gear`` with the clutch closed."""
        return self.overall_ratio(gear) / 3.6 / self.wheel_radius_m * _RPM_PER_RAD_S

    def motoring_limit_nm(self, n_eng):
        """Most negative brake torque [Nm] the engine gives at ``n_eng`` [rpm] (fuel cut)."""
        return self.motoring_torque_nm + self.motoring_torque_per_krpm * (
            np.asarray(n_eng, dtype=float) - self.idle_speed_rpm) / 1000.0

    def equivalent_mass_kg(self, gear: int) -> float:
        """Mass [kg] the road sees with the clutch closed in ``gear``: car, wheels and engine."""
        r2 = self.wheel_radius_m ** 2
        return (self.test_mass_kg + self.wheel_inertia_kgm2 / r2
                + self.engine_inertia_kgm2 * self.overall_ratio(gear) ** 2 / r2)


# field -> (lowest, highest) allowed; None = unbounded on that side. Bounds are physical
# plausibility for a road vehicle, wide enough for vans and sports cars.
_BOUNDS: dict[str, tuple[float | None, float | None]] = {
    "test_mass_kg": (300.0, 40000.0),
    "f0_n": (0.0, None),
    "f1_n_per_kmh": (0.0, None),
    "f2_n_per_kmh2": (0.0, None),
    "wheel_radius_m": (0.1, 1.0),
    "wheel_inertia_kgm2": (0.0, None),
    "final_drive_ratio": (0.5, 20.0),
    "driveline_efficiency": (0.5, 1.0),
    "shift_time_s": (0.1, 5.0),
    "idle_speed_rpm": (300.0, 2000.0),
    "max_engine_speed_rpm": (1000.0, 10000.0),
    "engine_inertia_kgm2": (0.0, 5.0),
    "motoring_torque_nm": (-500.0, 0.0),
    "motoring_torque_per_krpm": (-200.0, 0.0),
    "accessory_torque_nm": (0.0, 100.0),
    "clutch_engaged_kmh": (1.0, 50.0),
    "declutch_below_kmh": (0.0, 100.0),
}
_LISTS = ("gear_ratios", "upshift_kmh", "downshift_kmh")


def _as_number(value, source: str, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UserInputError(f"expected a finite number, got {value!r}", source=source, field=field)
    return float(value)


def _check_bounds(value: float, source: str, field: str) -> None:
    lo, hi = _BOUNDS[field]
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        span = f"{'-inf' if lo is None else lo} .. {'inf' if hi is None else hi}"
        raise UserInputError(f"expected a value in {span}, got {value}", source=source, field=field)


def _increasing(values: tuple[float, ...], source: str, field: str, what: str) -> None:
    if any(b <= a for a, b in zip(values, values[1:])):
        raise UserInputError(f"expected strictly {what} values, got {list(values)}",
                             source=source, field=field)


def vehicle_from_dict(data: dict, source: str = "vehicle") -> Vehicle:
    """Build and check a :class:`Vehicle` from a TOML table; ``source`` names the file in errors."""
    names = [f.name for f in fields(Vehicle)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise UserInputError(f"unknown field; expected only {', '.join(names)}",
                             source=source, field=unknown[0])
    values: dict = {"name": str(data.get("name", Path(source).stem))}
    for field in names[1:]:
        if field not in data:
            raise UserInputError("missing field", source=source, field=field)
        raw = data[field]
        if field in _LISTS:
            if not isinstance(raw, list) or not raw:
                raise UserInputError(f"expected a list of numbers, got {raw!r}", source=source,
                                     field=field)
            values[field] = tuple(_as_number(x, source, field) for x in raw)
        else:
            values[field] = _as_number(raw, source, field)
            _check_bounds(values[field], source, field)
    ratios, up, down = values["gear_ratios"], values["upshift_kmh"], values["downshift_kmh"]
    if any(r <= 0 for r in ratios):
        raise UserInputError(f"expected positive ratios, got {list(ratios)}", source=source,
                             field="gear_ratios")
    _increasing(tuple(-r for r in ratios), source, "gear_ratios", "decreasing")
    for field, seq in (("upshift_kmh", up), ("downshift_kmh", down)):
        if len(seq) != len(ratios) - 1:
            raise UserInputError(f"expected {len(ratios) - 1} speeds (one per gear change), "
                                 f"got {len(seq)}", source=source, field=field)
        _increasing(seq, source, field, "increasing")
    for i, (u, d) in enumerate(zip(up, down)):
        if not 0.0 < d < u:
            raise UserInputError(f"downshift {i + 2}->{i + 1} at {d} km/h must be above 0 and "
                                 f"below the upshift {i + 1}->{i + 2} at {u} km/h",
                                 source=source, field="downshift_kmh")
    if values["max_engine_speed_rpm"] <= values["idle_speed_rpm"]:
        raise UserInputError("expected a maximum engine speed above the idle speed",
                             source=source, field="max_engine_speed_rpm")
    return Vehicle(**values)


def load_vehicle(path: str | Path | None = None) -> Vehicle:
    """Load a vehicle TOML; ``None`` gives the shipped default C-segment car.

    Raises :class:`~dyncal_gen.errors.UserInputError` naming the file and the field for a
    missing, non-numeric or implausible setting.
    """
    if path is None:
        ref = resources.files("dyncal_gen.cycles").joinpath("vehicles").joinpath(
            f"{DEFAULT_VEHICLE}.toml")
        with resources.as_file(ref) as real:
            return vehicle_from_dict(read_toml(real), source=f"{DEFAULT_VEHICLE}.toml")
    return vehicle_from_dict(read_toml(path), source=str(path))


@dataclass(frozen=True, eq=False)
class EngineDemand:
    """What the engine must do to drive a speed trace, sample by sample."""

    n_eng: np.ndarray
    """Engine speed [rpm]."""
    tq_dem: np.ndarray
    """Brake torque the engine must deliver [Nm]; negative when the car drives the engine."""
    gear: np.ndarray
    """Gear engaged (1-based), 0 where the clutch is open."""
    clutch_closed: np.ndarray
    """True where the clutch transmits torque (closed or slipping at launch)."""


def _acceleration(time_s: np.ndarray, speed_kmh: np.ndarray) -> np.ndarray:
    """Acceleration [m/s^2] over the coming sample interval (forward difference).

    A forward difference gives a modal cycle's exact acceleration in every sample of an
    operation, where a central one would halve it at the corners.
    """
    a = np.zeros_like(speed_kmh)
    if speed_kmh.size > 1:
        a[:-1] = np.diff(speed_kmh) / 3.6 / np.diff(time_s)
        a[-1] = a[-2]
    return a


def _gear_schedule(car: Vehicle, speed_kmh: np.ndarray, accel: np.ndarray,
                   declutched: np.ndarray, source: str, time_s: np.ndarray):
    """Mode per sample (0 open, 1 slipping, 2 closed), gear per sample and the target engine speed."""
    n = speed_kmh.size
    mode = np.zeros(n, dtype=int)
    gear = np.zeros(n, dtype=int)
    target = np.full(n, car.idle_speed_rpm)
    rpm_per_kmh = [car.rpm_per_kmh(g) for g in range(1, car.gears + 1)]
    g = 1
    coast_open = False  # clutch opened during a deceleration: stays open until it ends
    for k in range(n):
        v = float(speed_kmh[k])
        decelerating = accel[k] < 0.0
        if not decelerating:
            coast_open = False
        if v < STANDSTILL_KMH or declutched[k] or coast_open or (
                decelerating and v < car.declutch_below_kmh):
            coast_open = coast_open or decelerating
            continue
        if k == 0 or mode[k - 1] == 0:
            # Engaging from rest or after a coast (or at the start of a trace already moving):
            # the lowest gear the schedule allows at this speed.
            g = 1 + sum(v >= u for u in car.upshift_kmh)
        elif not decelerating:
            while g < car.gears and v >= car.upshift_kmh[g - 1]:
                g += 1
            while g > 1 and v < car.downshift_kmh[g - 2]:
                g -= 1
        # Braking, the driver holds the gear for engine braking; once the engine would drop
        # below idle, the clutch goes down and the car coasts to rest (no rev-matched downshifts).
        if decelerating and g > 1 and v * rpm_per_kmh[g - 1] < car.idle_speed_rpm:
            coast_open = True
            continue
        # Never lug the engine below idle in a gear above first.
        while g > 1 and v * rpm_per_kmh[g - 1] < car.idle_speed_rpm:
            g -= 1
        while g < car.gears and v * rpm_per_kmh[g - 1] > car.max_engine_speed_rpm:
            g += 1
        n_gear = v * rpm_per_kmh[g - 1]
        if n_gear > car.max_engine_speed_rpm:
            raise UserInputError(
                f"{v:.1f} km/h at t = {time_s[k]:.1f} s needs {n_gear:.0f} rpm in top gear, above "
                f"the vehicle's max_engine_speed_rpm {car.max_engine_speed_rpm:.0f}; expected "
                f"speeds up to {car.max_engine_speed_rpm / rpm_per_kmh[-1]:.0f} km/h for "
                f"{car.name}", source=source, field="speed_kmh")
        gear[k] = g
        if g == 1 and v < car.clutch_engaged_kmh:
            # Launch: the clutch slips and the engine speed blends from idle to the gear speed.
            s = v / car.clutch_engaged_kmh
            mode[k] = 1
            target[k] = (1.0 - s) * car.idle_speed_rpm + s * max(n_gear, car.idle_speed_rpm)
        else:
            mode[k] = 2
            target[k] = n_gear
    return mode, gear, target


def _ramp_engine_speed(car: Vehicle, time_s: np.ndarray, mode: np.ndarray, gear: np.ndarray,
                       target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Engine speed with ramps over ``shift_time_s`` where the target jumps; mask of ramp samples."""
    n = target.size
    n_eng = target.copy()
    ramping = np.zeros(n, dtype=bool)
    dt = float(np.median(np.diff(time_s))) if n > 1 else 0.1
    steps = max(1, int(round(car.shift_time_s / dt)))
    k0, n_from = -1, 0.0
    for k in range(1, n):
        changed = mode[k] != mode[k - 1] or gear[k] != gear[k - 1]
        # Launch slip blends continuously into idle and into first gear: no ramp there.
        continuous = {mode[k - 1], mode[k]} == {1, 2} or (mode[k - 1], mode[k]) == (0, 1)
        if changed and not continuous and abs(target[k] - n_eng[k - 1]) > SPEED_JUMP_RPM:
            k0, n_from = k, float(n_eng[k - 1])
        if k0 >= 0 and k - k0 < steps:
            alpha = (k - k0 + 1) / steps
            n_eng[k] = (1.0 - alpha) * n_from + alpha * target[k]
            ramping[k] = k - k0 + 1 < steps
    return n_eng, ramping


def engine_demand(time_s: np.ndarray, speed_kmh: np.ndarray, car: Vehicle,
                  declutched: np.ndarray | None = None, source: str = "cycle") -> EngineDemand:
    """Engine speed and brake torque needed to drive ``speed_kmh`` with ``car``.

    Parameters
    ----------
    time_s, speed_kmh : numpy.ndarray
        The speed trace, normally on the 10 Hz grid.
    car : Vehicle
        Vehicle settings (see :func:`load_vehicle`).
    declutched : numpy.ndarray of bool, optional
        Samples where the cycle itself prescribes the clutch open (the regulation's
        "deceleration, clutch disengaged"); on top of the car's own ``declutch_below_kmh``.
    source : str
        Name of the cycle, for error messages.

    Returns
    -------
    EngineDemand
    """
    time_s = np.asarray(time_s, dtype=float)
    speed_kmh = np.asarray(speed_kmh, dtype=float)
    if declutched is None:
        declutched = np.zeros(speed_kmh.size, dtype=bool)
    accel = _acceleration(time_s, speed_kmh)
    mode, gear, target = _gear_schedule(car, speed_kmh, accel, declutched, source, time_s)
    n_eng, ramping = _ramp_engine_speed(car, time_s, mode, gear, target)
    transmits = (mode > 0) & ~ramping

    # Force at the wheel: road load (none at rest) plus car and wheel inertia.
    v = speed_kmh
    road = np.where(v >= STANDSTILL_KMH, car.f0_n + car.f1_n_per_kmh * v + car.f2_n_per_kmh2 * v**2,
                    0.0)
    mass = car.test_mass_kg + car.wheel_inertia_kgm2 / car.wheel_radius_m**2
    wheel_torque = (road + mass * accel) * car.wheel_radius_m
    ratio = np.array([car.overall_ratio(g) if g > 0 else 1.0 for g in gear])
    eta = car.driveline_efficiency
    clutch_torque = np.where(wheel_torque >= 0.0, wheel_torque / (ratio * eta),
                             wheel_torque * eta / ratio)
    clutch_torque = np.where(transmits, clutch_torque, 0.0)

    omega = n_eng / _RPM_PER_RAD_S
    domega = np.zeros_like(omega)
    if omega.size > 1:
        domega[:-1] = np.diff(omega) / np.diff(time_s)
    tq = clutch_torque + car.engine_inertia_kgm2 * domega + car.accessory_torque_nm
    tq = np.maximum(tq, car.motoring_limit_nm(n_eng))
    return EngineDemand(n_eng=n_eng, tq_dem=tq, gear=np.where(transmits, gear, 0),
                        clutch_closed=transmits)
