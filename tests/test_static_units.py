# Unit tests of the static-calibration helpers and of the generic float closed loop on the FMU.
from __future__ import annotations

import numpy as np
import pytest

from dyncal_gen.closedloop import LOG_COLUMNS, closed_loop_score, run_closed_loop
from dyncal_gen.cycles import Trajectory
from dyncal_gen.errors import UserInputError
from dyncal_gen.signals import ACTUATORS
from dyncal_gen.static import StaticSettings, fill_infeasible, parse_grid, residence_weights


def test_parse_grid():
    assert parse_grid("16x16") == (16, 16)
    assert parse_grid(" 8 X 12 ") == (8, 12)
    for bad in ("16", "axb", "2x8", "8x65", ""):
        with pytest.raises(UserInputError, match="--grid"):
            parse_grid(bad)


def test_settings_refuse_bad_values():
    with pytest.raises(UserInputError, match="variant"):
        StaticSettings(variant="sum")
    with pytest.raises(UserInputError, match="--pm-limit"):
        StaticSettings(pm_limit_gph=0.0)
    with pytest.raises(UserInputError, match="lambda"):
        StaticSettings(lambda_min=0.5)
    s = StaticSettings(variant="cycle-weighted")
    assert (s.nox_limit, s.pm_limit) == (127.0, 2.15)
    assert StaticSettings().pm_limit is None


def test_residence_weights_split_bilinearly():
    speeds, torques = np.array([1000.0, 2000.0, 3000.0]), np.array([0.0, 50.0, 100.0])
    w = residence_weights(speeds, torques, [1500.0, 3000.0, 5000.0], [25.0, 100.0, 100.0])
    assert w.sum() == pytest.approx(1.0)
    assert w[0, 0] == pytest.approx(0.25 / 3) and w[1, 1] == pytest.approx(0.25 / 3)
    assert w[2, 2] == pytest.approx(2 / 3)  # the sample beyond the grid counts at its corner


def test_fill_copies_nearest_feasible_along_torque_then_speed():
    v = np.array([[np.nan, 1.0, 2.0, np.nan], [np.nan] * 4, [5.0, np.nan, np.nan, 6.0]])
    f = fill_infeasible(v, np.isfinite(v))
    assert f[0].tolist() == [1.0, 1.0, 2.0, 2.0]
    assert f[1].tolist() == f[0].tolist()  # nearest speed line with data (ties go low)
    assert f[2].tolist() == [5.0, 5.0, 6.0, 6.0]


class _Constant:
    """A controller commanding fixed actuators and counting init() calls."""

    def __init__(self, values):
        self.values, self.inits, self.seen = dict(values), 0, []

    def init(self):
        self.inits += 1

    def step(self, inputs):
        self.seen.append(dict(inputs))
        return dict(self.values)


def _short_traj(n=60):
    t = np.arange(n) * 0.1
    return Trajectory("short", t, np.zeros(n), np.full(n, 1500.0), np.where(t < 3.0, 20.0, 60.0))


def test_closed_loop_runs_any_controller(engine_fmu):
    ctl = _Constant({"m_inj": 12.0, "soi": -6.0, "egr_pos": 10.0, "vgt_pos": 60.0})
    log = run_closed_loop(engine_fmu, ctl, _short_traj(), warmup_s=2.0)
    assert set(log) == set(LOG_COLUMNS) and len(log["tq_brk"]) == 60
    assert ctl.inits == 2  # once before the warm-up, once at the start of the logged run
    assert {"n_eng", "tq_dem", "tq_brk"} <= set(ctl.seen[-1])  # operating point and last outputs
    assert np.all(log["m_inj"] == 12.0)
    assert 40.0 < log["tq_brk"][-1] < 70.0  # 12 mg at 1500 rpm makes ~52 Nm
    s = closed_loop_score(engine_fmu, ctl, _short_traj(), warmup_s=2.0)
    assert s["torque_range_nm"] == pytest.approx(40.0)
    assert s["torque_rmse_percent_of_range"] == pytest.approx(100 * s["torque_rmse_nm"] / 40.0)


def test_closed_loop_refuses_a_controller_missing_an_actuator(engine_fmu):
    ctl = _Constant({"m_inj": 12.0, "soi": -6.0, "egr_pos": 10.0})
    with pytest.raises(UserInputError, match="vgt_pos"):
        run_closed_loop(engine_fmu, ctl, _short_traj(10), warmup_s=0.0)


def test_closed_loop_clips_commands_to_signal_ranges(engine_fmu):
    ctl = _Constant({"m_inj": 500.0, "soi": -6.0, "egr_pos": -20.0, "vgt_pos": 150.0})
    log = run_closed_loop(engine_fmu, ctl, _short_traj(5), warmup_s=0.0)
    assert log["m_inj"].max() == 80.0 and log["egr_pos"].min() == 0.0 and log["vgt_pos"].max() == 100.0
    assert tuple(ACTUATORS) == ("m_inj", "soi", "egr_pos", "vgt_pos")
