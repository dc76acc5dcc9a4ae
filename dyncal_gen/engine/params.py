# Engine parameter table and the engine TOML loader (validated, one clear line per problem).
"""Parameters of the mean-value engine model.

:data:`PARAMETERS` is the single list the C model (generated ``engine_config.h``),
the FMU model description and the TOML loader all use. Names follow
Wahlström & Eriksson (2011) where the parameter comes from that model.

Examples
--------
>>> p = load_engine("passenger-1.5l")
>>> p.values["n_cyl"], p.values["V_d"]
(4.0, 0.0015)
>>> "v6-3.0l" in shipped_engines()
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserInputError
from ..fileio import read_toml

ENGINE_DIR = Path(__file__).resolve().parent / "engines"


@dataclass(frozen=True)
class Parameter:
    """One model parameter."""

    name: str
    """Name in the TOML file, the FMU and the C model (``P(name)``)."""
    unit: str
    """Unit as stored (SI unless stated)."""
    description: str
    """What it is."""
    group: str
    """TOML table it lives in."""


def _group(group: str, *rows: tuple[str, str, str]) -> list[Parameter]:
    return [Parameter(n, u, d, group) for n, u, d in rows]


PARAMETERS: list[Parameter] = [
    *_group("gas",
            ("R_a", "J/(kg K)", "gas constant of air"),
            ("R_e", "J/(kg K)", "gas constant of exhaust"),
            ("c_pa", "J/(kg K)", "specific heat of air at constant pressure"),
            ("c_va", "J/(kg K)", "specific heat of air at constant volume"),
            ("c_pe", "J/(kg K)", "specific heat of exhaust at constant pressure"),
            ("gamma_a", "-", "ratio of specific heats, air"),
            ("gamma_e", "-", "ratio of specific heats, exhaust"),
            ("gamma_cyl", "-", "ratio of specific heats in the cylinder"),
            ("X_Oc", "-", "oxygen mass fraction of fresh air")),
    *_group("ambient",
            ("p_amb", "Pa", "ambient pressure"),
            ("T_amb", "K", "ambient temperature"),
            ("T_w", "K", "exhaust pipe wall temperature"),
            ("T_im", "K", "intake manifold temperature (intercooled, constant)")),
    *_group("engine",
            ("n_cyl", "-", "number of cylinders"),
            ("V_d", "m3", "displacement"),
            ("r_c", "-", "compression ratio"),
            ("q_HV", "J/kg", "fuel lower heating value"),
            ("AFs", "-", "stoichiometric air-fuel ratio"),
            ("eta_igch", "-", "indicated gross efficiency factor"),
            ("c_fr1", "bar", "friction mean effective pressure, N^2 coefficient (N = n/1000)"),
            ("c_fr2", "bar", "friction mean effective pressure, N coefficient"),
            ("c_fr3", "bar", "friction mean effective pressure, constant"),
            ("c_vol1", "1/sqrt(Pa)", "volumetric efficiency, sqrt(p_im) coefficient"),
            ("c_vol2", "1/sqrt(rpm)", "volumetric efficiency, sqrt(n) coefficient"),
            ("c_vol3", "-", "volumetric efficiency, constant"),
            ("n_eng_min", "rpm", "lowest speed the model accepts (input clamped)"),
            ("n_eng_max", "rpm", "highest speed the model accepts (input clamped)"),
            ("m_inj_max", "mg/stroke", "injector limit (input clamped)")),
    *_group("exhaust",
            ("eta_sc", "-", "Seliger cycle compensation factor"),
            ("x_cv", "-", "fraction of fuel burnt at constant volume"),
            ("h_tot", "W/(m2 K)", "heat transfer coefficient of the exhaust pipes"),
            ("d_pipe", "m", "exhaust pipe diameter"),
            ("l_pipe", "m", "exhaust pipe length"),
            ("n_pipe", "-", "number of exhaust pipes"),
            ("T_e_max", "K", "upper bound of the cylinder-out temperature")),
    *_group("volumes",
            ("V_im", "m3", "intake manifold volume"),
            ("V_em", "m3", "exhaust manifold volume"),
            ("p_em_max", "Pa", "upper bound of the exhaust manifold pressure (model guard)")),
    *_group("egr",
            ("A_egrmax", "m2", "maximum EGR valve area"),
            ("Pi_egropt", "-", "pressure ratio of maximum EGR flow"),
            ("c_egr1", "1/%^2", "EGR area polynomial, u^2 coefficient"),
            ("c_egr2", "1/%", "EGR area polynomial, u coefficient"),
            ("c_egr3", "-", "EGR area polynomial, constant"),
            ("tau_egr1", "s", "EGR actuator time constant 1"),
            ("tau_egr2", "s", "EGR actuator time constant 2"),
            ("tau_degr", "s", "EGR actuator transport delay"),
            ("K_egr", "-", "EGR actuator overshoot factor")),
    *_group("turbine",
            ("A_vgtmax", "m2", "maximum VGT effective area"),
            ("K_t", "-", "turbine flow exponent"),
            ("c_f1", "-", "VGT area ellipse height"),
            ("c_f2", "-", "VGT area ellipse offset"),
            ("c_vgt1", "%", "VGT area ellipse width"),
            ("c_vgt2", "%", "VGT area ellipse centre"),
            ("R_t", "m", "turbine blade radius"),
            ("eta_tmmax", "-", "peak turbine mechanical efficiency"),
            ("BSR_opt", "-", "blade speed ratio of peak efficiency"),
            ("c_m1", "-", "efficiency curvature law, gain"),
            ("c_m2", "rad/s", "efficiency curvature law, offset"),
            ("c_m3", "-", "efficiency curvature law, exponent"),
            ("w_tlin", "rad/s", "turbo speed below which the curvature law is linear"),
            ("c_mlin", "-", "curvature at w_tlin"),
            ("tau_vgt", "s", "VGT actuator time constant"),
            ("tau_dvgt", "s", "VGT actuator transport delay"),
            ("J_t", "kg m2", "turbocharger inertia"),
            ("w_t_min", "rad/s", "lowest turbo speed (model guard)"),
            ("w_t_map_max", "rad/s", "turbo speed at which the compressor map polynomials are held")),
    *_group("compressor",
            ("R_c", "m", "compressor blade radius"),
            ("c_wPsi1", "s2/rad2", "Psi map, w^2 coefficient"),
            ("c_wPsi2", "s/rad", "Psi map, w coefficient"),
            ("c_wPsi3", "-", "Psi map, constant"),
            ("c_wPhi1", "s2/rad2", "Phi map, w^2 coefficient"),
            ("c_wPhi2", "s/rad", "Phi map, w coefficient"),
            ("c_wPhi3", "-", "Phi map, constant"),
            ("c_Psi2", "-", "Psi map offset"),
            ("c_Phi2", "-", "Phi map offset"),
            ("eta_cmax", "-", "peak compressor efficiency"),
            ("W_copt", "kg/s", "mass flow of peak efficiency"),
            ("pi_copt", "-", "pressure-ratio term of peak efficiency"),
            ("c_pi", "-", "pressure-ratio exponent"),
            ("Q_c11", "-", "efficiency ellipse, Q(1,1)"),
            ("Q_c12", "-", "efficiency ellipse, Q(1,2) = Q(2,1)"),
            ("Q_c22", "-", "efficiency ellipse, Q(2,2)")),
    *_group("combustion",
            ("soi_opt0", "degCA", "optimum soi at 2000 rpm, 20 mg"),
            ("soi_opt_n", "degCA/krpm", "optimum soi shift per 1000 rpm above 2000"),
            ("soi_opt_m", "degCA/mg", "optimum soi shift per mg above 20"),
            ("soi_eff_c", "1/degCA^2", "efficiency loss per squared degree from the optimum"),
            ("soi_eff_min", "-", "lowest efficiency factor"),
            ("soi_T_e", "1/degCA", "exhaust temperature rise per degree of retard")),
    *_group("emissions",
            ("nox_c0", "ppm", "NOx at 2000 rpm, 20 mg, fresh-air oxygen, optimum soi"),
            ("nox_m_exp", "-", "NOx fuel exponent"),
            ("nox_n_exp", "-", "NOx speed exponent"),
            ("nox_o2_exp", "-", "NOx intake-oxygen exponent"),
            ("nox_soi", "1/degCA", "NOx decay per degree of retard"),
            ("pm_base", "g/kg", "PM per kg of fuel far from the smoke limit"),
            ("pm_smoke", "g/kg", "PM per kg of fuel at lambda_lim"),
            ("pm_lambda_k", "-", "PM growth rate towards the smoke limit"),
            ("pm_lambda_lim", "-", "lambda at which PM is pm_base + pm_smoke"),
            ("pm_lambda_floor", "-", "lambda below which PM stops growing"),
            ("pm_soi", "1/degCA", "PM growth per degree of retard"),
            ("opac_k", "m2/g", "specific extinction coefficient of soot"),
            ("opac_L", "m", "opacimeter optical path length"),
            ("opac_T", "K", "opacimeter gas temperature")),
    *_group("analyser",
            ("nox_delay", "s", "NOx analyser transport delay (at most 20 s)"),
            ("nox_tau", "s", "NOx analyser first-order lag"),
            ("noise_on", "-", "1 adds seeded measurement noise to the measured outputs"),
            ("noise_seed", "-", "seed of the measurement noise"),
            ("sigma_tq", "Nm", "torque noise standard deviation"),
            ("sigma_p", "kPa", "boost pressure noise standard deviation"),
            ("sigma_nox", "ppm", "NOx noise standard deviation"),
            ("sigma_pm", "g/h", "PM noise standard deviation"),
            ("sigma_opacity", "%", "opacity noise standard deviation")),
    *_group("airpath",
            ("airpath_mode", "-", "0: direct egr_pos / vgt_pos; 1: PI loops track p_boost_sp and egr_rate_sp"),
            ("kp_vgt", "%/kPa", "boost loop proportional gain (VGT closes for more boost)"),
            ("ki_vgt", "%/(kPa s)", "boost loop integral gain"),
            ("kp_egr", "%/%", "EGR loop proportional gain"),
            ("ki_egr", "%/(% s)", "EGR loop integral gain"),
            ("t_loop", "s", "sample time of the air-path loops")),
    *_group("solver",
            ("h_max", "s", "RK4 substep (at most 0.01 s; the communication step is split evenly)")),
]
"""Every model parameter, in the order of the C parameter vector."""

PARAMETER_NAMES = tuple(p.name for p in PARAMETERS)
assert len(set(PARAMETER_NAMES)) == len(PARAMETER_NAMES), "duplicate parameter name"


@dataclass(frozen=True)
class EngineParameters:
    """A validated engine parameter set."""

    name: str
    """Engine name (file stem or the ``name`` key of the TOML)."""
    source: str
    """File the values came from."""
    values: dict = field(default_factory=dict)
    """Parameter name -> float, exactly :data:`PARAMETER_NAMES`."""
    description: str = ""
    """Free text from the TOML."""


def shipped_engines() -> list[str]:
    """Names of the engine parameter files shipped with the package."""
    return sorted(p.stem for p in ENGINE_DIR.glob("*.toml"))


def resolve_engine_path(name_or_path: str | None) -> Path:
    """Map an engine name (shipped) or a TOML path to a file, refusing unknown names."""
    if name_or_path is None:
        name_or_path = "passenger-1.5l"
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        if not candidate.is_file():
            raise UserInputError("engine file not found", source=str(candidate))
        return candidate
    shipped = ENGINE_DIR / f"{name_or_path}.toml"
    if not shipped.is_file():
        raise UserInputError(
            f"unknown engine '{name_or_path}'; expected one of {', '.join(shipped_engines())} "
            "or a path to an engine TOML file", source="--engine")
    return shipped


def load_engine(name_or_path: str | None = None) -> EngineParameters:
    """Load and validate an engine TOML.

    Every parameter of :data:`PARAMETERS` must be present, in its group table, as a
    finite number; unknown keys are refused so that a typo cannot pass silently.
    """
    path = resolve_engine_path(name_or_path)
    doc = read_toml(path)
    values: dict[str, float] = {}
    for p in PARAMETERS:
        table = doc.get(p.group)
        if not isinstance(table, dict):
            raise UserInputError(f"missing table [{p.group}]", source=str(path))
        if p.name not in table:
            raise UserInputError(f"missing parameter (expected a number in [{p.group}], unit {p.unit})",
                                 source=str(path), field=f"{p.group}.{p.name}")
        v = table[p.name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise UserInputError(f"expected a finite number ({p.unit}), got {v!r}",
                                 source=str(path), field=f"{p.group}.{p.name}")
        values[p.name] = float(v)
    known = {(p.group, p.name) for p in PARAMETERS}
    groups = {p.group for p in PARAMETERS}
    for g, table in doc.items():
        if g in ("name", "description"):
            continue
        if g not in groups or not isinstance(table, dict):
            raise UserInputError(f"unknown table or key '{g}'", source=str(path))
        for k in table:
            if (g, k) not in known:
                raise UserInputError("unknown parameter", source=str(path), field=f"{g}.{k}")
    _check_ranges(values, path)
    return EngineParameters(name=str(doc.get("name", path.stem)), source=str(path), values=values,
                            description=str(doc.get("description", "")))


def _check_ranges(v: dict[str, float], path: Path) -> None:
    """Refuse values that would make the model meaningless (division by zero, bad solver step)."""
    positive = ("V_d", "V_im", "V_em", "J_t", "R_c", "R_t", "n_cyl", "h_max", "t_loop",
                "tau_egr1", "tau_egr2", "tau_vgt", "p_amb", "T_amb", "T_im")
    for name in positive:
        if v[name] <= 0:
            raise UserInputError("expected a positive number", source=str(path), field=name)
    if v["h_max"] > 0.01:
        raise UserInputError("RK4 substep must be at most 0.01 s", source=str(path), field="solver.h_max")
    if not 0 <= v["nox_delay"] <= 20:
        raise UserInputError("expected 0..20 s", source=str(path), field="analyser.nox_delay")
    for name in ("tau_degr", "tau_dvgt", "nox_tau"):
        if not 0 <= v[name] <= 2:
            raise UserInputError("expected 0..2 s", source=str(path), field=name)
