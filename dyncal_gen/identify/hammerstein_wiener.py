# Hammerstein-Wiener model (thesis table 6.2): sigmoid input maps, B/F linear blocks, piecewise-linear output.
"""Hammerstein-Wiener model.

On normalised signals, for inputs ``i = 1..m``::

    w_i(t) = l_i u_i(t) + sum_k a_ik * logsig(c_ik u_i(t) + d_ik)        input nonlinearity
    x_i(t) = B_i(q) / F_i(q) w_i(t)                                       linear block
             B_i(q) = b_i0 q^-nk + ... + b_i,nb-1 q^-(nk+nb-1),  nb = zeros + 1
             F_i(q) = 1 + f_i1 q^-1 + ... + f_i,nf q^-nf,        nf = poles
    z(t)   = sum_i x_i(t)
    y(t)   = g(z(t))   piecewise-linear through (z_k, v_k), linear beyond the ends
                       (or flat with ``flat_ends``, as the ECU controllers evaluate it)

(``logsig(a) = 1 / (1 + exp(-a))``). A simulation starts at rest: every block
begins in steady state for its first input sample. The thesis's controllers use
10 sigmoid units per input, 1 zero, 2 poles, 1 delay and 10 breakpoints.

Training is a free-run least-squares fit with Levenberg-Marquardt and exact
derivatives: the derivative of a filtered signal with respect to a numerator or
denominator coefficient, or with respect to a weight of the input map, is itself
a filtered signal (``scipy.signal.lfilter`` on whole columns). It runs in three
stages: an ARX fit for the linear blocks, an output-error refinement of the
linear blocks and the output map with identity input maps, then all parameters
jointly. (The structure needs no recursion of its own, so it uses numpy/SciPy
rather than torch: exact and about a hundred times faster than a stepped loop.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UserInputError
from .base import DynamicModel
from .optim import levenberg_marquardt


def lfilter(b, a, x, axis=-1, zi=None):
    """scipy.signal.lfilter, imported on first use (scipy.signal costs a second at start-up)."""
    from scipy.signal import lfilter as _lfilter

    return _lfilter(b, a, x, axis=axis) if zi is None else _lfilter(b, a, x, axis=axis, zi=zi)


@dataclass(frozen=True)
class HwSettings:
    """Settings of a Hammerstein-Wiener model."""

    units: int = 10
    """Sigmoid units of each input's nonlinearity (the thesis: 10)."""
    zeros: int = 1
    """Zeros of each linear block; it has zeros + 1 numerator coefficients (the thesis: 1)."""
    poles: int = 2
    """Poles of each linear block (the thesis: 2)."""
    delay: int = 1
    """Input delay nk of each linear block in samples (the thesis: 1)."""
    breakpoints: int = 10
    """Breakpoints of the piecewise-linear output nonlinearity (the thesis: 10)."""
    flat_ends: bool = False
    """Hold the output map's end values beyond its breakpoints (as the generated ECU look-up
    does) instead of continuing the end segments."""
    epochs: int = 100
    """Joint free-run training iterations."""
    linear_epochs: int = 40
    """Output-error iterations of the linear blocks (and output map) before the joint fit."""
    regularisation: float = 1e-6
    """L2 weight penalty added to 0.5 * sum of squared normalised errors."""
    patience: int = 20
    """Early stop after this many iterations without a better validation fit."""
    seed: int = 0
    """Seed of the sigmoid units' initial slopes and centres."""
    normalisation: str = "minmax"
    """Signal normalisation: ``minmax`` to [-1, 1] or ``standard``."""

    def __post_init__(self):
        if self.units < 0 or self.zeros < 0 or self.poles < 1 or self.delay < 0 or self.breakpoints < 2:
            raise UserInputError("expected units >= 0, zeros >= 0, poles >= 1, delay >= 0, breakpoints >= 2",
                                 field="hw settings")


def _logsig(a):
    return 0.5 + 0.5 * np.tanh(0.5 * a)


def _shift(x, m):
    """``x`` delayed by ``m`` samples along axis 0 (zeros in front)."""
    if m == 0:
        return x
    out = np.zeros_like(x)
    out[m:] = x[:-m]
    return out


def _pwl(z, zk, v, flat_ends=False):
    """Piecewise-linear map, its slope, segment index and position within the segment.

    Beyond the end breakpoints the end segments continue (``flat_ends`` False)
    or the end values hold (True, as an ECU look-up does).
    """
    if flat_ends:
        zc = np.clip(z, zk[0], zk[-1])
        y, slope, idx, t = _pwl(zc, zk, v)
        return y, np.where(zc == z, slope, 0.0), idx, t
    idx = np.clip(np.searchsorted(zk, z) - 1, 0, zk.size - 2)
    h = zk[idx + 1] - zk[idx]
    t = (z - zk[idx]) / h
    slope = (v[idx + 1] - v[idx]) / h
    return v[idx] + slope * (z - zk[idx]), slope, idx, t


class HammersteinWiener(DynamicModel):
    """Hammerstein-Wiener model (see module docstring)."""

    structure = "hw"
    Settings = HwSettings

    def __init__(self, settings=None):
        super().__init__(settings)
        self.theta = np.empty(0)
        self.zk = np.empty(0)

    @property
    def max_lag(self) -> int:
        return 0

    def _n_regressors(self, n_inputs: int) -> int:
        s = self.settings
        return n_inputs * (s.zeros + 1 + s.poles) + s.breakpoints

    @property
    def n_params(self) -> int:
        return int(self.theta.size + self.zk.size)

    # ---- parameter layout: per input [l, a(K), c(K), d(K)], per input [b(nb), f(nf)], then v -----------
    def _layout(self, m):
        s = self.settings
        p_in, nb, nf = 1 + 3 * s.units, s.zeros + 1, s.poles
        off_lin = m * p_in
        off_v = off_lin + m * (nb + nf)
        return p_in, nb, nf, off_lin, off_v

    def _parts(self, theta, m):
        s = self.settings
        p_in, nb, nf, off_lin, off_v = self._layout(m)
        K = s.units
        nl = [(theta[i * p_in], theta[i * p_in + 1:i * p_in + 1 + K], theta[i * p_in + 1 + K:i * p_in + 1 + 2 * K],
               theta[i * p_in + 1 + 2 * K:(i + 1) * p_in]) for i in range(m)]
        lin = [(theta[off_lin + i * (nb + nf):off_lin + i * (nb + nf) + nb],
                theta[off_lin + i * (nb + nf) + nb:off_lin + (i + 1) * (nb + nf)]) for i in range(m)]
        return nl, lin, theta[off_v:]

    # ---- simulation ----------------------------------------------------------------------------------
    def _block(self, B, f, w):
        """Linear block from rest at w(0): returns (x, deviation part, F polynomial, static gain)."""
        F = np.r_[1.0, f]
        Bd = np.r_[np.zeros(self.settings.delay), B]
        gain = B.sum() / F.sum()
        dev = lfilter(Bd, F, w - w[0], axis=0)
        return gain * w[0] + dev, dev, F, gain

    def _forward(self, theta, un, want_jac=False):
        m = un.shape[1]
        nl, lin, v = self._parts(theta, m)
        with np.errstate(all="ignore"):
            z = np.zeros(un.shape[0])
            cache = []
            for i in range(m):
                l_i, a, c, d = nl[i]
                u = un[:, i]
                sg = _logsig(np.outer(u, c) + d)
                w = l_i * u + sg @ a
                x, dev, F, gain = self._block(lin[i][0], lin[i][1], w)
                z += x
                cache.append((u, sg, w, dev, F, gain))
            y, slope, idx, t = _pwl(z, self.zk, v, self.settings.flat_ends)
        if not want_jac:
            return y
        s = self.settings
        J = np.zeros((un.shape[0], theta.size))
        p_in, nb, nf, off_lin, off_v = self._layout(m)
        with np.errstate(all="ignore"):
            for i, (u, sg, w, dev, F, gain) in enumerate(cache):
                l_i, a, c, d = nl[i]
                B = lin[i][0]
                ds = sg * (1.0 - sg) * a
                D = np.column_stack([u, sg, ds * u[:, None], ds])  # dw / d(l, a, c, d)
                Bd = np.r_[np.zeros(s.delay), B]
                dx = gain * D[0] + lfilter(Bd, F, D - D[0], axis=0)
                J[:, i * p_in:(i + 1) * p_in] = dx
                o = off_lin + i * (nb + nf)
                base = lfilter([1.0], F, w - w[0])
                for j in range(nb):
                    J[:, o + j] = w[0] / F.sum() + _shift(base, s.delay + j)
                dev_f = lfilter([1.0], F, dev)
                for k in range(nf):
                    J[:, o + nb + k] = -B.sum() * w[0] / F.sum() ** 2 - _shift(dev_f, k + 1)
            J[:, :off_v] *= slope[:, None]
            rows = np.arange(un.shape[0])
            J[rows, off_v + idx] += 1.0 - t
            J[rows, off_v + idx + 1] += t
        return y, J

    def _simulate_n(self, un, yn_hist) -> np.ndarray:
        return self._forward(self.theta, un)

    def _predict_n(self, un, yn) -> np.ndarray:
        # The output error structure has no measured-output feedback: one-step = free run.
        return self._forward(self.theta, un)

    def poles(self) -> list[np.ndarray]:
        """Poles (roots of F_i in z) of each input's linear block, in input order."""
        _, lin, _ = self._parts(self.theta, len(self.input_names))
        return [np.roots(np.r_[1.0, f]) for _, f in lin]

    def blocks(self) -> dict:
        """All weights by block, e.g. for code generation (normalised signals, see module docstring)."""
        nl, lin, v = self._parts(self.theta, len(self.input_names))
        return {"inputs": [{"name": n, "linear": float(l_i), "a": a.tolist(), "c": c.tolist(), "d": d.tolist(),
                            "B": B.tolist(), "F": [1.0] + f.tolist()}
                           for n, (l_i, a, c, d), (B, f) in zip(self.input_names, nl, lin)],
                "delay": self.settings.delay, "breakpoints": self.zk.tolist(), "values": v.tolist()}

    # ---- training ------------------------------------------------------------------------------------
    def _arx(self, train, m):
        """Common-denominator ARX fit (with a constant) for the initial linear blocks."""
        s = self.settings
        nb, nf, nk = s.zeros + 1, s.poles, s.delay
        start = max(nf, nk + nb - 1)
        rows, ys = [], []
        for un, yn in train:
            N = yn.size
            cols = [-yn[start - k:N - k] for k in range(1, nf + 1)]
            for i in range(m):
                cols += [un[start - nk - j:N - nk - j, i] for j in range(nb)]
            cols.append(np.ones(N - start))
            rows.append(np.column_stack(cols))
            ys.append(yn[start:])
        theta, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(ys), rcond=None)
        r = np.roots(np.r_[1.0, theta[:nf]])
        r = np.where(np.abs(r) >= 0.98, 0.98 * r / np.abs(r), r)  # keep the start stable
        f = np.real(np.poly(r))[1:]
        B = [theta[nf + i * nb:nf + (i + 1) * nb] for i in range(m)]
        return f, B

    def _fit_n(self, train, validation) -> None:
        s = self.settings
        m = train[0][0].shape[1]
        rng = np.random.default_rng(s.seed)
        p_in, nb, nf, off_lin, off_v = self._layout(m)
        f0, B0 = self._arx(train, m)
        theta = np.zeros(off_v + s.breakpoints)
        for i in range(m):
            theta[i * p_in] = 1.0
            c = rng.uniform(2.0, 6.0, s.units) * rng.choice([-1.0, 1.0], s.units)
            centres = np.linspace(-1.0, 1.0, s.units + 2)[1:-1] if s.units else np.empty(0)
            theta[i * p_in + 1 + s.units:i * p_in + 1 + 2 * s.units] = c
            theta[i * p_in + 1 + 2 * s.units:(i + 1) * p_in] = -c * centres
            o = off_lin + i * (nb + nf)
            theta[o:o + nb] = B0[i]
            theta[o + nb:o + nb + nf] = f0
        # Output breakpoints spread over the linear model's output range, g = identity + offset.
        z = np.concatenate([self._linear_z(theta, un, m) for un, _ in train])
        y_all = np.concatenate([yn for _, yn in train])
        lo, hi = min(z.min(), y_all.min()), max(z.max(), y_all.max())
        pad = 0.05 * (hi - lo)
        self.zk = np.linspace(lo - pad, hi + pad, s.breakpoints)
        shift = float(np.mean(y_all - z))
        theta[off_v:] = self.zk + shift
        val = None
        if validation:
            def val(th):
                r = self._residuals(th, validation)
                return float(r @ r) if np.all(np.isfinite(r)) else np.inf
        info = {"optimizer": "lm"}
        if s.linear_epochs:
            free = np.zeros(theta.size, dtype=bool)
            free[off_lin:] = True
            for i in range(m):  # input maps stay the identity here; their gain would only duplicate B
                free[i * p_in] = False
            res = self._lm(theta, train, free, s.linear_epochs, None)
            theta = res.theta
            info["linear_iterations"] = res.iterations
        if s.epochs:
            res = self._lm(theta, train, np.ones(theta.size, dtype=bool), s.epochs, val)
            theta = res.theta
            info.update(iterations=res.iterations, stop_reason=res.stop_reason, loss=res.loss)
        self.theta = theta
        self.fit_info = info

    def _linear_z(self, theta, un, m):
        _, lin, _ = self._parts(theta, m)
        return sum(self._block(B, f, un[:, i])[0] for i, (B, f) in enumerate(lin))

    def _residuals(self, theta, data):
        return np.concatenate([self._forward(theta, un) - yn for un, yn in data])

    def _lm(self, theta, data, free, iterations, val):
        full = theta.copy()

        def expand(th):
            out = full.copy()
            out[free] = th
            return out

        def res(th):
            return self._residuals(expand(th), data)

        def jac(th):
            rs, Js = [], []
            for un, yn in data:
                y, J = self._forward(expand(th), un, want_jac=True)
                rs.append(y - yn)
                Js.append(J[:, free])
            return np.concatenate(rs), np.vstack(Js)

        r = levenberg_marquardt(res, jac, theta[free], iterations, l2=self.settings.regularisation,
                                validation=(lambda th: val(expand(th))) if val else None,
                                patience=self.settings.patience, what="Hammerstein-Wiener training")
        r.theta = expand(r.theta)
        return r

    # ---- JSON ----------------------------------------------------------------------------------------
    def _params_to_dict(self) -> dict:
        d = self.blocks()
        d["poles"] = [[[float(p.real), float(p.imag)] for p in ps] for ps in self.poles()]
        return d

    def _params_from_dict(self, d: dict) -> None:
        s = self.settings
        m = len(self.input_names)
        if len(d["inputs"]) != m or int(d["delay"]) != s.delay:
            raise ValueError("blocks do not match the inputs or the delay")
        nl, lin = [], []
        for blk in d["inputs"]:
            a, c, dd = (np.asarray(blk[k], dtype=np.float64) for k in ("a", "c", "d"))
            B, F = np.asarray(blk["B"], dtype=np.float64), np.asarray(blk["F"], dtype=np.float64)
            if a.shape != (s.units,) or c.shape != a.shape or dd.shape != a.shape \
                    or B.shape != (s.zeros + 1,) or F.shape != (s.poles + 1,):
                raise ValueError("block sizes do not match the settings")
            nl.append(np.r_[float(blk["linear"]), a, c, dd])
            lin.append(np.r_[B, F[1:]])
        self.zk = np.asarray(d["breakpoints"], dtype=np.float64)
        v = np.asarray(d["values"], dtype=np.float64)
        if self.zk.shape != (s.breakpoints,) or v.shape != self.zk.shape or np.any(np.diff(self.zk) <= 0):
            raise ValueError("breakpoints must be increasing and match the values")
        self.theta = np.concatenate(nl + lin + [v])
