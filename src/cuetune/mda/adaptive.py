"""Coordinated adaptive washout (Parrish, Dieudonne, Bowles and Martin 1975; Nahon and Reid
1990): a classical washout whose high-pass gains adapt on line by steepest descent.

The structure is the CWA of a base MTS (the kernel's channels: input limiters, translational
high-pass on the inertial acceleration demand, rotational high-pass on the Euler-rate demand,
tilt coordination with its rate limit), with one multiplier ``δ_i(t)`` on the input of each of
the six high-pass channels. Each multiplier descends the gradient of its instantaneous cost

* translational ``J = ½ (u - a)² + ½ w_p x² + ½ w_v ẋ² + ½ w_δ (δ - 1)²``: ``u`` the channel's
  inertial acceleration demand (``L_IS f + g_I``, so ``u - a`` is the specific-force error at
  the rotation centre in inertial axes), ``a, ẋ, x`` the platform's;
* rotational ``J = ½ (u - β̇)² + ½ w_p β_hp² + ½ w_δ (δ - 1)²``: ``u`` the Euler-rate demand,
  ``β̇`` the cab's Euler rate (high-pass and tilt), ``β_hp`` the high-passed angle;

``δ̇ = -G ∂J/∂δ``, the partial derivatives of the platform's signals by ``δ`` from a second copy
of each high-pass filter driven by the unscaled demand (the sensitivity filter, exact for a
frozen ``δ``). ``δ`` is integrated at the record's step by the linearly implicit Euler step
``δ⁺ = δ - h G ∂J/∂δ / (1 + h G ∂²J/∂δ²)`` (no overshoot of the frozen quadratic cost at any
rate) and kept in ``[0, δ_max]``. At high rates the gains can still cycle between the bounds:
the filters' memory lags the gain, the known weakness of a gradient (MIT-rule) adaptation;
the bounds contain it and the tuning keeps the rates where it does not pay. With every
adaptation rate ``G = 0``, ``δ ≡ 1`` and the loop is the kernel's CWA
of the base MTS (tests/test_mda_adaptive.py: equal to 1e-12). docs/mda.md says what differs from
Parrish's paper (its tilt gain is not adapted here).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .. import kernel as K
from ..errors import TuningError
from ..ocp.chain import Trajectory
from ..tuning import MotionTuningSet, load_mts
from .base import MotionDrive, ParamSpec

_JIT = dict(cache=True, fastmath={"nsz", "arcp", "contract", "afn"}, error_model="numpy",
            boundscheck=False)
#: output columns of the loop: pose (6), rate (6), accel (6), tilt pitch, roll and their
#: rates (4), the six gain multipliers
N_AOUT = 28


@nb.njit(**_JIT)
def _adaptive_loop(params: np.ndarray, inp: np.ndarray, dt: float, g: float,
                   rate: np.ndarray, wp: np.ndarray, wv: np.ndarray, wd: float,
                   dmax: float) -> np.ndarray:
    """The adaptive CWA over a record: ``(N, N_AOUT)`` (see :data:`N_AOUT`).

    ``rate`` (6) the adaptation rates G, ``wp`` (6) the excursion weights, ``wv`` (3) the
    translational velocity weights, ``wd`` the weight of the gain's departure from 1. Lane 0 of
    a kernel workspace carries the CWA, lane 1 the sensitivity filters (same coefficients).
    The CWA part is the kernel's own stages (limiters, tilt coordination, rotational demand,
    attitude, high-passes) with the multipliers on the high-pass inputs.
    """
    n_samp = inp.shape[0]
    ws = np.zeros(K.N_WS * K.LANES)
    has_tanh = K._load_block(ws, params.reshape(1, -1), 0, dt)
    out = np.empty((n_samp, N_AOUT))
    d = np.ones(6)
    dd = np.zeros(6)  # dδ/dt over the current step
    l = 0
    for n in range(n_samp):
        init = n == 0
        if has_tanh:
            K._tanh_prepass(ws, inp, n, g)
        uin = (inp[n, 0], inp[n, 1], inp[n, 2], inp[n, 3], inp[n, 4], inp[n, 5], inp[n, 6],
               inp[n, 7], inp[n, 8])
        fx, fy, fz, p, q, r, pd, qd, rd = K._limited_inputs(ws, l, uin, g)
        # ----- tilt coordination (the kernel's, not adapted)
        th_t, th_td, th_tdd, ph_t, ph_td, ph_tdd, sth_t, ct = K._tilt_coordination(
            ws, l, fx, fy, init, dt, g)
        # ----- rotational demand (Euler rates at the previous attitude)
        u0, u1, u2, ud0, ud1, ud2 = K._rotational_demand(ws, l, init, p, q, r, pd, qd, rd,
                                                         ph_t, sth_t, ct)
        # adapted channels (lane 0: input δ u, its derivative δ u' + δ' u); sensitivities
        # (lane 1: the unscaled demand)
        a_r, ad_r, add_r = K._hp_rot(ws, 0, 0, d[3] * u0, d[3] * ud0 + dd[3] * u0, init)
        a_p, ad_p, add_p = K._hp_rot(ws, 0, 1, d[4] * u1, d[4] * ud1 + dd[4] * u1, init)
        a_y, ad_y, add_y = K._hp_rot(ws, 0, 2, d[5] * u2, d[5] * ud2 + dd[5] * u2, init)
        s_r, sd_r, _ = K._hp_rot(ws, 1, 0, u0, ud0, init)
        s_p, sd_p, _ = K._hp_rot(ws, 1, 1, u1, ud1, init)
        s_y, sd_y, _ = K._hp_rot(ws, 1, 2, u2, ud2, init)
        phi, the, psi = a_r + ph_t, a_p + th_t, a_y
        phid, thed, psid = ad_r + ph_td, ad_p + th_td, ad_y
        phidd, thedd, psidd = add_r + ph_tdd, add_p + th_tdd, add_y
        _, _, _, _, lis = K._attitude(ws, l, phi, the, psi, phid, thed, psid)
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = lis
        ux = l00 * fx + l01 * fy + l02 * fz
        uy = l10 * fx + l11 * fy + l12 * fz
        uz = l20 * fx + l21 * fy + l22 * fz + g
        px, vx, ax = K._hp_trans(ws, 0, 0, d[0] * ux, init)
        py, vy, ay = K._hp_trans(ws, 0, 1, d[1] * uy, init)
        pz, vz, az = K._hp_trans(ws, 0, 2, d[2] * uz, init)
        spx, svx, sax = K._hp_trans(ws, 1, 0, ux, init)
        spy, svy, say = K._hp_trans(ws, 1, 1, uy, init)
        spz, svz, saz = K._hp_trans(ws, 1, 2, uz, init)
        o = out[n]
        o[0], o[1], o[2], o[3], o[4], o[5] = px, py, pz, phi, the, psi
        o[6], o[7], o[8], o[9], o[10], o[11] = vx, vy, vz, phid, thed, psid
        o[12], o[13], o[14], o[15], o[16], o[17] = ax, ay, az, phidd, thedd, psidd
        o[18], o[19], o[20], o[21] = th_t, ph_t, th_td, ph_td
        for j in range(6):
            o[22 + j] = d[j]
        # ----- steepest descent on each channel's instantaneous cost
        gr = np.empty(6)
        gr[0] = -(ux - ax) * sax + wp[0] * px * spx + wv[0] * vx * svx
        gr[1] = -(uy - ay) * say + wp[1] * py * spy + wv[1] * vy * svy
        gr[2] = -(uz - az) * saz + wp[2] * pz * spz + wv[2] * vz * svz
        gr[3] = -(u0 - phid) * sd_r + wp[3] * a_r * s_r
        gr[4] = -(u1 - thed) * sd_p + wp[4] * a_p * s_p
        gr[5] = -(u2 - psid) * sd_y + wp[5] * a_y * s_y
        hs = np.empty(6)  # curvature of each cost in δ (frozen sensitivities)
        hs[0] = sax * sax + wp[0] * spx * spx + wv[0] * svx * svx
        hs[1] = say * say + wp[1] * spy * spy + wv[1] * svy * svy
        hs[2] = saz * saz + wp[2] * spz * spz + wv[2] * svz * svz
        hs[3] = sd_r * sd_r + wp[3] * s_r * s_r
        hs[4] = sd_p * sd_p + wp[4] * s_p * s_p
        hs[5] = sd_y * sd_y + wp[5] * s_y * s_y
        for j in range(6):
            # linearly implicit Euler step of the gradient flow: stable at any rate
            gdt = dt * rate[j]
            nd = d[j] - gdt * (gr[j] + wd * (d[j] - 1.0)) / (1.0 + gdt * (hs[j] + wd))
            nd = min(max(nd, 0.0), dmax)
            nd = nd if math.isfinite(nd) else d[j]
            dd[j] = (nd - d[j]) / dt
            d[j] = nd
    return out


_CH = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_SPECS = (
    [ParamSpec(f"rate_{c}", 0.0, 0.0, 2.0, "1/(s (m/s^2)^2)", f"{c} adaptation rate G",
               valid_lo=0.0, valid_hi=1e4) for c in _CH[:3]]
    + [ParamSpec(f"rate_{c}", 0.0, 0.0, 200.0, "1/(s (rad/s)^2)", f"{c} adaptation rate G",
                 valid_lo=0.0, valid_hi=1e6) for c in _CH[3:]]
    + [ParamSpec(f"wp_{c}", 10.0, 0.0, 1000.0, "(m/s^2)^2/m^2", f"{c} displacement weight",
                 valid_lo=0.0, valid_hi=1e6) for c in _CH[:3]]
    + [ParamSpec(f"wp_{c}", 0.1, 0.0, 10.0, "(rad/s)^2/rad^2", f"{c} angle weight",
                 valid_lo=0.0, valid_hi=1e6) for c in _CH[3:]]
    + [ParamSpec(f"wv_{c}", 1.0, 0.0, 100.0, "(m/s^2)^2/(m/s)^2", f"{c} velocity weight",
                 valid_lo=0.0, valid_hi=1e6) for c in _CH[:3]]
    + [ParamSpec("w_delta", 0.1, 0.0, 10.0, "(m/s^2)^2 or (rad/s)^2",
                 "weight of a gain's departure from the base MTS's", valid_lo=0.0,
                 valid_hi=1e6)]
)


class AdaptiveWashout(MotionDrive):
    """Coordinated adaptive washout on a base MTS (see the module docstring)."""

    FAMILY = "adaptive"
    SPECS = tuple(_SPECS)
    SETTINGS = {"mts": "heliflight-r-baseline", "delta_max": 2.0}

    def _check(self) -> None:
        if not 1.0 <= self.settings["delta_max"] <= 10.0:
            raise TuningError(f"{self._where}: settings.delta_max = "
                              f"{self.settings['delta_max']}: give a number in [1, 10] (the "
                              "gains start at the base MTS's, multiplier 1)")
        self.base_mts  # noqa: B018 (loads it: a bad name fails when the file is read)

    @property
    def base_mts(self) -> MotionTuningSet:
        """The CWA whose high-pass gains adapt (``settings.mts``: preset or TOML path)."""
        try:
            return load_mts(self.settings["mts"])
        except TuningError as exc:
            raise TuningError(f"{self._where}: settings.mts: {exc}") from None

    def run(self, prep: K.Prepared) -> np.ndarray:
        """The loop's outputs ``(N, N_AOUT)``: pose, rate, accel, tilt, gain multipliers."""
        v = self._values
        rate = np.array([v[f"rate_{c}"] for c in _CH])
        wp = np.array([v[f"wp_{c}"] for c in _CH])
        wv = np.array([v[f"wv_{c}"] for c in _CH[:3]])
        return _adaptive_loop(self.base_mts.to_params(), np.ascontiguousarray(prep.inputs),
                              prep.dt, prep.g, rate, wp, wv, float(v["w_delta"]),
                              float(self.settings["delta_max"]))

    def trajectory(self, prep: K.Prepared) -> Trajectory:
        o = self.run(prep)
        return Trajectory(pose=o[:, 0:6].copy(), rate=o[:, 6:12].copy(),
                          accel=o[:, 12:18].copy())


DRIVE = AdaptiveWashout
