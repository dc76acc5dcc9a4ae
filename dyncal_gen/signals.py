# The one signal table: canonical names, units, meanings and physical ranges.
"""Canonical engine signals.

Every other module (FMU model description, logs, DBC, A2L, reports) takes signal
names, units and ranges from :data:`SIGNALS`. Ranges are the physical span a
signal can take on the engines this project ships; they size fixed-point formats
and CAN scalings, and they bound what a plan or controller may command.

Examples
--------
>>> from dyncal_gen.signals import SIGNALS, signal
>>> signal("m_inj").unit
'mg/stroke'
>>> signal("vgt_pos").range
(20.0, 100.0)
>>> sorted(s.name for s in SIGNALS.values() if s.role == "actuator")
['egr_pos', 'm_inj', 'soi', 'vgt_pos']
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import UserInputError


@dataclass(frozen=True)
class Signal:
    """One canonical signal."""

    name: str
    """Canonical name, used verbatim as FMU variable, CSV column, CAN signal and C field."""
    unit: str
    """Engineering unit as calibration engineers write it."""
    description: str
    """One-line meaning."""
    minimum: float
    """Lower end of the physical range."""
    maximum: float
    """Upper end of the physical range."""
    role: str
    """``operating`` (imposed by cycle/dyno), ``actuator`` (ECU command), ``setpoint``
    (air-path loop set-point) or ``measured`` (engine output)."""

    @property
    def range(self) -> tuple[float, float]:
        """``(minimum, maximum)``."""
        return (self.minimum, self.maximum)


def _table(*rows: tuple) -> dict[str, Signal]:
    return {r[0]: Signal(*r) for r in rows}


SIGNALS: dict[str, Signal] = _table(
    ("n_eng", "rpm", "engine speed (imposed by the dynamometer / vehicle)", 0.0, 5000.0, "operating"),
    ("tq_dem", "Nm", "demanded brake torque", -100.0, 500.0, "operating"),
    ("tq_brk", "Nm", "brake torque", -200.0, 600.0, "measured"),
    ("m_inj", "mg/stroke", "injected fuel mass per cylinder and stroke", 0.0, 80.0, "actuator"),
    ("soi", "degCA", "start of injection, after TDC (negative = advanced)", -30.0, 10.0, "actuator"),
    ("egr_pos", "%", "EGR valve position, 0 = closed", 0.0, 100.0, "actuator"),
    ("vgt_pos", "%", "VGT vane position, 100 = open", 20.0, 100.0, "actuator"),
    ("p_boost", "kPa", "intake manifold pressure (absolute)", 50.0, 400.0, "measured"),
    ("p_boost_sp", "kPa", "boost pressure set-point (air-path mode)", 100.0, 350.0, "setpoint"),
    ("egr_rate", "%", "EGR mass fraction of the cylinder charge", 0.0, 80.0, "measured"),
    ("egr_rate_sp", "%", "EGR rate set-point (air-path mode)", 0.0, 60.0, "setpoint"),
    ("lambda_o", "-", "oxygen-based air-fuel equivalence ratio (capped at 10 at no fuel)", 0.0, 10.0, "measured"),
    ("nox", "ppm", "engine-out NOx as the analyser reports it (delayed, lagged)", 0.0, 5000.0, "measured"),
    ("nox_true", "ppm", "engine-out NOx at the exhaust port (no analyser dynamics)", 0.0, 5000.0, "measured"),
    ("pm", "g/h", "engine-out particulate mass rate", 0.0, 100.0, "measured"),
    ("opacity", "%", "smoke opacity", 0.0, 100.0, "measured"),
    ("mf_fuel", "g/s", "fuel mass flow", 0.0, 20.0, "measured"),
)
"""The canonical signals, keyed by name, in the order of the architecture's table."""

ACTUATORS: tuple[str, ...] = tuple(n for n, s in SIGNALS.items() if s.role == "actuator")
"""Direct actuator commands, in table order: m_inj, soi, egr_pos, vgt_pos."""

SETPOINTS: tuple[str, ...] = tuple(n for n, s in SIGNALS.items() if s.role == "setpoint")
"""Air-path set-points: p_boost_sp, egr_rate_sp."""

MEASURED: tuple[str, ...] = tuple(n for n, s in SIGNALS.items() if s.role == "measured")
"""Engine outputs in table order."""

OPERATING: tuple[str, ...] = tuple(n for n, s in SIGNALS.items() if s.role == "operating")
"""Operating-point signals from the cycle: n_eng, tq_dem."""


DIAGNOSTICS: dict[str, Signal] = _table(
    ("p_exh", "kPa", "exhaust manifold pressure (absolute)", 50.0, 600.0, "diagnostic"),
    ("w_tc", "rad/s", "turbocharger shaft speed", 0.0, 50000.0, "diagnostic"),
    ("t_exh", "K", "exhaust manifold temperature", 250.0, 1600.0, "diagnostic"),
    ("x_o2_im", "-", "oxygen mass fraction in the intake manifold", 0.0, 0.25, "diagnostic"),
    ("egr_pos_act", "%", "EGR valve command after the air-path loop", 0.0, 100.0, "diagnostic"),
    ("vgt_pos_act", "%", "VGT command after the air-path loop", 20.0, 100.0, "diagnostic"),
    ("w_air", "kg/s", "compressor (fresh air) mass flow", 0.0, 1.0, "diagnostic"),
    ("w_egr", "kg/s", "EGR mass flow", 0.0, 1.0, "diagnostic"),
)
"""Extra engine outputs that help diagnose a run; not part of the ECU or CAN contract."""


def signal(name: str) -> Signal:
    """Look up a canonical signal, refusing unknown names with the list of valid ones."""
    try:
        return SIGNALS[name] if name in SIGNALS else DIAGNOSTICS[name]
    except KeyError:
        raise UserInputError(
            f"unknown signal '{name}'; expected one of {', '.join(SIGNALS)}"
        ) from None


def unit_of(name: str) -> str:
    """Unit string of a canonical signal."""
    return signal(name).unit
