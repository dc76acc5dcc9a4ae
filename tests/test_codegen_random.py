# Randomly drawn controllers and maps: generated C stays bit-exact and inside its analysed ranges.
from __future__ import annotations

import numpy as np
import pytest

from dyncal_gen.codegen.pipeline import CodegenSettings, generate
from dyncal_gen.controllers import Port, save_element
from dyncal_gen.controllers.hammerstein import HammersteinWienerController, InputNonlinearity, LinearBlock
from dyncal_gen.controllers.lookup import Axis, LookupMap
from dyncal_gen.controllers.polynomial import PolynomialController, Regressor, Term
from dyncal_gen.signals import SIGNALS

ACTUATORS = ("m_inj", "soi", "egr_pos", "vgt_pos")


def _port(rng, sig):
    s = SIGNALS[sig]
    lo, hi = sorted(rng.uniform(s.minimum, s.maximum, 2))
    if hi - lo < 0.1 * (s.maximum - s.minimum):
        lo, hi = s.minimum, s.maximum
    return Port.make(sig, lo, hi)


def _polynomial(rng, name, out):
    ins = (_port(rng, "tq_dem"), _port(rng, "n_eng"))
    regs = (Regressor("tq_dem", int(rng.integers(0, 3))), Regressor("n_eng", int(rng.integers(0, 3))),
            Regressor(out.signal, int(rng.integers(1, 3))))
    terms, seen = [Term(float(rng.normal(0, 0.5)), (0, 0, 0))], {(0, 0, 0)}
    while len(terms) < 8:
        p = tuple(int(v) for v in rng.integers(0, 3, 3))
        if 0 < sum(p) <= 3 and p not in seen:
            seen.add(p)
            terms.append(Term(float(rng.normal(0, 0.4) * 10 ** rng.uniform(-3, 0.5)), p))
    for i in range(3):
        if all(t.powers[i] == 0 for t in terms):
            terms.append(Term(0.1, tuple(int(j == i) for j in range(3))))
    return PolynomialController(name, ins, out, regs, tuple(terms), initial_output=float(rng.uniform(out.lo, out.hi)))


def _hammerstein(rng, name, out):
    nls, lbs = [], []
    for _ in range(2):
        u = int(rng.integers(0, 8))
        nls.append(InputNonlinearity(tuple(rng.uniform(-6, 6, u)), tuple(rng.uniform(-3, 3, u)),
                                     tuple(rng.uniform(-1, 1, u)), float(rng.normal(0, 0.5)), float(rng.normal(0, 0.3))))
        p1, p2 = rng.uniform(-0.9, 0.9, 2)
        lbs.append(LinearBlock(tuple(rng.normal(0, 0.5, int(rng.integers(1, 4)))), (float(-(p1 + p2)), float(p1 * p2)),
                               int(rng.integers(0, 3))))
    bps = tuple(np.sort(rng.uniform(-3, 3, 6)))
    return HammersteinWienerController(name, (_port(rng, "tq_dem"), _port(rng, "n_eng")), out, tuple(nls),
                                       tuple(lbs), bps, tuple(rng.uniform(-1.2, 1.2, 6)))


def _lookup(rng, name, out):
    nx, ny = int(rng.integers(2, 20)), int(rng.integers(2, 20))
    ax = Axis(tuple(np.sort(rng.choice(np.arange(0.0, 5000.0, 7.0), nx, replace=False))))
    ay = Axis.evenly(float(rng.uniform(-100, 0)), float(rng.uniform(100, 500)), ny)
    return LookupMap(name, (_port(rng, "n_eng"), _port(rng, "tq_dem")), out, (ax, ay),
                     rng.uniform(out.lo, out.hi, (nx, ny)))


@pytest.mark.parametrize("seed", [4, 10])
def test_random_elements_are_bit_exact_and_inside_their_analysed_ranges(tmp_path, seed):
    rng = np.random.default_rng(seed)
    makers = [_polynomial] * 3 + [_hammerstein] * 2 + [_lookup] * 2
    folder = tmp_path / "in"
    folder.mkdir()
    for k, make in enumerate(makers):
        save_element(make(rng, f"e{k}", _port(rng, ACTUATORS[k % 4])), folder / f"e{k}.json")
    res = generate(CodegenSettings(out=tmp_path / "out", controllers=folder, verify=True, vectors=10_000,
                                   arm=False, cppcheck=False))
    assert res["bit_exact"] and res["max_lsb_diff"] == 0
    for name, o in res["outputs"].items():
        assert o["observed_inside_analysed"], (name, o["observed_ranges"])
        bound = res["worst_case_bounds"][name]
        if bound["bound_kind"] == "all_steps":
            assert o["max_abs_error"] <= bound["max_abs_error"] * (1 + 1e-9), (name, o, bound)
