"""The compiled time loop: CWA, simulator kinematics, hexapod IK, perception and error sums.

One per-sample step function (:func:`_step`, a block of ``LANES`` candidates in SIMD lanes) is
the only implementation of the dynamics. It is called by

* :func:`evaluate_batch`, P candidate MTSs on one record, metric sums only, the blocks split
  over threads (the compiled loop runs without the GIL); :func:`evaluate_records` the same on
  several records in one call; ``counts=False`` runs the scoring copy of the loop;
* :func:`run` / :func:`run_single`, one MTS, every signal (the same compiled loop);
* :class:`Streamer`, one sample at a time (for a real-time drive).

Every continuous block (the 8 washout channels and the 6 vestibular filters) is a companion-form
state-space system discretised with the bilinear (Tustin) transform for the record's own sample
interval, so that the discrete transfer function is exactly ``H((2/T)(z-1)/(z+1))``. No
pre-warping is applied: at 100 Hz the warping of a 5 rad/s break frequency is below 0.01 %.
Every block starts in the steady state of its first input sample. Derivatives of the platform
motion (velocities, accelerations, simulator angular acceleration) come from the filter states,
not from finite differences; only a rate-limited tilt that is acceleration-limited too is
differenced.

Array layouts are fixed by the module constants (``S_*`` state slots, ``C_*`` coefficient slots,
``O_*`` output slots, ``M_*`` metric-sum slots). Units are SI, axes as in DESIGN.md §2.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numba as nb
import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

if nb.config.DISABLE_JIT:  # plain-Python reference runs (benchmarks): the intrinsic needs numba

    def to_fixed_tuple(a: np.ndarray, n: int) -> tuple:  # noqa: F811
        return tuple(float(v) for v in a[:n])

from .tuning import (
    CH_K,
    CH_WB,
    CH_WN,
    CH_ZETA,
    N_CH_SLOTS,
    N_PARAMS,
    P_LIM_KIND,
    P_LIM_LEVEL,
    P_TILT_ACCEL,
    P_TILT_RATE,
)

# fast-math without nnan/ninf (the metric sums start at ±inf and NaN must stay visible) and
# without reassoc (the range reduction of sincos and fdlibm's compensated sums rely on the
# written order); nothing here needs reassociation: the lanes carry the parallelism
_JIT = dict(cache=True, fastmath={"nsz", "arcp", "contract", "afn"}, error_model="numpy",
            boundscheck=False)

# ----- coefficient vector (per candidate), built by _design -------------------------------------
# 3-state blocks (translational 0..2, rotational 3..5): Ad (9), Bd (3), k, a0, a1, a2
C_BLK3 = 16
C_TRANS = 0
C_ROT = 3 * C_BLK3
# 2-state tilt blocks (pitch from surge, roll from sway): Ad (4), Bd (2), k wn², wn², 2 zeta wn
C_BLK2 = 9
C_TILT = 6 * C_BLK3
C_TILT_RATE = C_TILT + 2 * C_BLK2
C_TILT_ACCEL = C_TILT_RATE + 1
C_LIM_LEVEL = C_TILT_ACCEL + 1
C_LIM_KIND = C_LIM_LEVEL + 6
N_COEF = C_LIM_KIND + 6

# ----- perception coefficient vector (common): 2 blocks (otolith, canal) -------------------------
# Ad (4), Bd (2), C (2), D, steady-state gain
P_BLK = 10
N_PERC = 2 * P_BLK

# ----- state vector (per candidate) ----------------------------------------------------------
S_TRANS = 0  # 3 axes x 3 states
S_TRANS_U = 9  # 3 previous inputs
S_ROT = 12  # 3 axes x 3 states
S_ROT_U = 21
S_TILT = 24  # 2 channels x 2 states
S_TILT_U = 28  # 2
S_TILT_ANG = 30  # 2: tilt pitch, tilt roll [rad]
S_TILT_RATE = 32  # 2 [rad/s]
S_BETA = 34  # simulator Euler angles (3)
S_BETA_D = 37  # their rates (3)
S_OTO = 40  # 3 axes x 2 states
S_OTO_U = 46
S_CAN = 49  # 3 axes x 2 states
S_CAN_U = 55
S_TRIG = 58  # sin, cos of the simulator's roll and pitch at the previous sample
N_STATE = 62

# ----- outputs of one sample ------------------------------------------------------------------
O_POS = 0  # platform position surge, sway, heave [m], inertial
O_VEL = 3  # [m/s]
O_ACC = 6  # [m/s²]
O_BETA = 9  # roll, pitch, yaw [rad]
O_BETA_D = 12  # [rad/s]
O_BETA_DD = 15  # [rad/s²]
O_FSP = 18  # simulator specific force at the pilot's head [m/s²], body
O_WS = 21  # simulator body rates [rad/s]
O_WS_D = 24  # [rad/s²]
O_PF = 27  # perceived specific force, simulator [m/s²]
O_PW = 30  # perceived angular rate, simulator [rad/s]
O_LEG = 33  # 6 actuator lengths [m]
O_TILT = 39  # tilt pitch, tilt roll [rad]
O_TILT_D = 41  # their rates [rad/s]
N_OUT = 43

# ----- metric sums (per candidate) ------------------------------------------------------------
M_SSE = 0  # 6: sum of squared perceived error per axis
M_SUM_S = 6  # 6: sum of the simulator's perceived signal
M_SUM_SS = 12  # 6: sum of its squares
M_SUM_AS = 18  # 6: sum of aircraft x simulator perceived signals
M_ENV_MIN = 24  # 18: min of out[0:18]: (pos, vel, acc) x surge..heave, then rotational
M_ENV_MAX = 42  # 18
M_LEG_MIN = 60  # 6
M_LEG_MAX = 66  # 6
M_N_ENV = 72  # samples with any envelope limit exceeded
M_N_LEG = 73  # samples with any actuator beyond its stroke
M_N_THR = 74  # 6: samples with |perceived error| above threshold per axis
M_S0 = 80  # 6: first-sample simulator perceived signal, the shift of the sums above
N_METRIC = 86

# ----- per-sample inputs ----------------------------------------------------------------------
I_FRC = 0  # aircraft specific force at the rotation centre (3)
I_W = 3  # aircraft body rates (3)
I_WD = 6  # aircraft body angular accelerations (3)
N_IN = 9



# ----- block workspace: LANES candidates stepped together, layout [slot, lane] (flat) ----------
LANES = 8  # one AVX-512 register of float64; the lane loops are compiled for exactly this
W_ST = 0  # state (N_STATE)
W_CF = W_ST + N_STATE  # coefficients (N_COEF)
W_OUT = W_CF + N_COEF  # outputs of the sample (N_OUT)
W_TANH = W_OUT + N_OUT  # 6: tanh(x/level) of the smooth-limited inputs
W_M = W_TANH + 6  # metric sums (N_METRIC)
N_WS = W_M + N_METRIC

# =============================================================================================
# design: continuous blocks -> Tustin coefficients
# =============================================================================================
@nb.njit(**_JIT)
def _tustin3(a0: float, a1: float, a2: float, dt: float, cf: np.ndarray, off: int) -> None:
    """Tustin discretisation of the companion form of ``1/(s³ + a2 s² + a1 s + a0)``.

    Solves ``(I - hA) [Ad | Bd] = [(I + hA) | h B]`` with ``h = dt/2`` by Gaussian elimination
    (the matrix is diagonally dominant for any positive coefficients and small ``dt``).
    """
    h = 0.5 * dt
    m = np.zeros((3, 7))
    # I - hA and, beside it, I + hA and h B, for A = [[0,1,0],[0,0,1],[-a0,-a1,-a2]]
    m[0, 0], m[0, 1] = 1.0, -h
    m[1, 1], m[1, 2] = 1.0, -h
    m[2, 0], m[2, 1], m[2, 2] = h * a0, h * a1, 1.0 + h * a2
    m[0, 3], m[0, 4] = 1.0, h
    m[1, 4], m[1, 5] = 1.0, h
    m[2, 3], m[2, 4], m[2, 5] = -h * a0, -h * a1, 1.0 - h * a2
    m[2, 6] = h
    for col in range(3):
        piv = m[col, col]
        for j in range(7):
            m[col, j] /= piv
        for row in range(3):
            if row != col:
                fac = m[row, col]
                for j in range(7):
                    m[row, j] -= fac * m[col, j]
    for i in range(3):
        for j in range(3):
            cf[off + 3 * i + j] = m[i, 3 + j]
        cf[off + 9 + i] = m[i, 6]


@nb.njit(**_JIT)
def _tustin2(a0: float, a1: float, dt: float, cf: np.ndarray, off: int) -> None:
    """Tustin discretisation of the companion form of ``1/(s² + a1 s + a0)``."""
    h = 0.5 * dt
    # M = I - hA with A = [[0, 1], [-a0, -a1]]
    m00, m01, m10, m11 = 1.0, -h, h * a0, 1.0 + h * a1
    det = m00 * m11 - m01 * m10
    i00, i01, i10, i11 = m11 / det, -m01 / det, -m10 / det, m00 / det
    n00, n01, n10, n11 = 1.0, h, -h * a0, 1.0 - h * a1
    cf[off + 0] = i00 * n00 + i01 * n10
    cf[off + 1] = i00 * n01 + i01 * n11
    cf[off + 2] = i10 * n00 + i11 * n10
    cf[off + 3] = i10 * n01 + i11 * n11
    cf[off + 4] = i01 * h
    cf[off + 5] = i11 * h


@nb.njit(**_JIT)
def _design(params: np.ndarray, dt: float, cf: np.ndarray) -> None:
    """Fill the coefficient vector ``cf`` (length :data:`N_COEF`) from an MTS parameter vector."""
    for c in range(6):
        p = c * N_CH_SLOTS
        k, wn = params[p + CH_K], params[p + CH_WN]
        zeta, wb = params[p + CH_ZETA], params[p + CH_WB]
        # (s² + 2ζωn s + ωn²)(s + ωb) = s³ + a2 s² + a1 s + a0
        a2 = 2.0 * zeta * wn + wb
        a1 = wn * wn + 2.0 * zeta * wn * wb
        a0 = wn * wn * wb
        off = c * C_BLK3
        _tustin3(a0, a1, a2, dt, cf, off)
        cf[off + 12] = k
        cf[off + 13] = a0
        cf[off + 14] = a1
        cf[off + 15] = a2
    for c in range(2):
        p = (6 + c) * N_CH_SLOTS
        k, wn, zeta = params[p + CH_K], params[p + CH_WN], params[p + CH_ZETA]
        off = C_TILT + c * C_BLK2
        _tustin2(wn * wn, 2.0 * zeta * wn, dt, cf, off)
        cf[off + 6] = k * wn * wn
        cf[off + 7] = wn * wn
        cf[off + 8] = 2.0 * zeta * wn
    cf[C_TILT_RATE] = params[P_TILT_RATE]
    cf[C_TILT_ACCEL] = params[P_TILT_ACCEL]
    for j in range(6):
        cf[C_LIM_LEVEL + j] = params[P_LIM_LEVEL + j]
        cf[C_LIM_KIND + j] = params[P_LIM_KIND + j]


def design_perception(otolith, canal, dt: float) -> np.ndarray:
    """Tustin coefficients of the two vestibular models (any proper 2nd-order TFs).

    Parameters
    ----------
    otolith, canal : :class:`cuetune.perception.TransferFunction`
        Numerator of degree ≤ 2 over a 2nd-order denominator.
    dt : float, s
    """
    out = np.zeros(N_PERC)
    for b, tf in enumerate((otolith, canal)):
        den = np.asarray(tf.den, dtype=float)
        num = np.zeros(3)
        num[3 - len(tf.num):] = tf.num
        if len(den) != 3:
            raise ValueError(f"{tf.name}: the kernel takes 2nd-order vestibular models")
        num, den = num / den[0], den / den[0]
        a1, a0 = den[1], den[2]
        # H = d + (c1 s + c0)/(s² + a1 s + a0), companion states xi, xi'
        d = num[0]
        c1 = num[1] - d * a1
        c0 = num[2] - d * a0
        off = b * P_BLK
        _tustin2(a0, a1, dt, out, off)
        out[off + 6] = c0
        out[off + 7] = c1
        out[off + 8] = d
        out[off + 9] = 1.0 / a0  # state xi per unit steady input
    return out


# =============================================================================================
# branch-free elementary functions (they vectorise across lanes; libm calls would not)
# =============================================================================================
# pi/2 in three parts (fdlibm): the first two have 33 significant bits, so k·part is exact for
# |k| < 2^20, i.e. the reduction is exact to ~1 ulp for |x| up to ~1.6e6 rad
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
# fdlibm __kernel_sin / __kernel_cos minimax coefficients on [-pi/4, pi/4]
_S1, _S2 = -1.66666666666666324348e-01, 8.33333333332248946124e-03
_S3, _S4 = -1.98412698298579493134e-04, 2.75573137070700676789e-06
_S5, _S6 = -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2 = 4.16666666666666019037e-02, -1.38888888888741095749e-03
_C3, _C4 = 2.48015872894767294178e-05, -2.75573143513906633035e-07
_C5, _C6 = 2.08757232129817482790e-09, -1.13596475577881948265e-11
# fdlibm asin: rational approximation of (asin(x) - x)/x³ in x², and pi/2 in two parts
_PS0, _PS1 = 1.66666666666666657415e-01, -3.25565818622400915405e-01
_PS2, _PS3 = 2.01212532134862925881e-01, -4.00555345006794114027e-02
_PS4, _PS5 = 7.91534994289814532176e-04, 3.47933107596021167570e-05
_QS1, _QS2 = -2.40339491173441421878e+00, 2.02094576023350569471e+00
_QS3, _QS4 = -6.88283971605453293030e-01, 7.70381505559019352791e-02
_PIO2_HI = 1.57079632679489655800e+00
_PIO2_LO = 6.12323399573676603587e-17


@nb.njit(forceinline=True, **_JIT)
def euler_rate_demand(p: float, q: float, r: float, pd: float, qd: float, rd: float,
                      sf: float, cfi: float, st_: float, ct_: float, phd0: float, thd0: float
                      ) -> tuple[float, float, float, float, float, float]:
    """Euler-angle rates ``T_s(beta) omega`` [rad/s] and their derivatives [rad/s²].

    ``p, q, r`` body rates and ``pd, qd, rd`` their derivatives; ``sf, cfi`` sin and cos of
    roll, ``st_, ct_`` of pitch (the attitude they are taken at); ``phd0, thd0`` that
    attitude's roll and pitch rates (the derivative of ``T_s`` along it). Returns
    ``(phi', theta', psi', phi'', theta'', psi'')`` (Euler 3-2-1, DESIGN.md §2).
    """
    tn = st_ / ct_
    a = q * sf + r * cfi
    b = q * cfi - r * sf
    ad = qd * sf + rd * cfi + b * phd0
    bd = qd * cfi - rd * sf - a * phd0
    return (p + a * tn, b, a / ct_, pd + ad * tn + a * thd0 / (ct_ * ct_), bd,
            ad / ct_ + a * tn * thd0 / ct_)


@nb.njit(forceinline=True, **_JIT)
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` without branches or calls, so that a loop over lanes vectorises.

    Cody-Waite reduction by pi/2 (exact for ``|x| < ~1.6e6``) and the fdlibm kernels on
    ``[-pi/4, pi/4]``: within 2 ulp of libm there (tested to 1e5 rad); NaN and inf give NaN.
    """
    k = np.floor(x * _TWO_OVER_PI + 0.5)  # a float (math.floor would convert to int)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_2T
    z = r * r
    sr = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cr = w + (((1.0 - w) - hz)
              + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    q = k - 4.0 * np.floor(0.25 * k)  # quadrant 0..3, exact
    odd = (q == 1.0) | (q == 3.0)
    s = cr if odd else sr
    c = sr if odd else cr
    s = -s if q >= 2.0 else s
    c = -c if (q == 1.0) | (q == 2.0) else c
    return s, c


@nb.njit(forceinline=True, **_JIT)
def asin(x: float) -> float:
    """``asin x`` for ``|x| <= 1`` without branches or calls (fdlibm's approximation).

    ``|x| < 0.5``: ``x + x·R(x²)``; otherwise ``pi/2 - 2 asin(sqrt((1-|x|)/2))`` with the same
    ``R``. Within 2 ulp of libm; NaN outside [-1, 1].
    """
    ax = abs(x)
    big = ax >= 0.5
    t = 0.5 * (1.0 - ax) if big else x * x
    p = t * (_PS0 + t * (_PS1 + t * (_PS2 + t * (_PS3 + t * (_PS4 + t * _PS5)))))
    q = 1.0 + t * (_QS1 + t * (_QS2 + t * (_QS3 + t * _QS4)))
    rr = p / q
    s = math.sqrt(t)
    hi = _PIO2_HI - (2.0 * (s + s * rr) - _PIO2_LO)
    hi = hi if x >= 0.0 else -hi
    return hi if big else x + x * rr


# =============================================================================================
# the per-sample step on a block of LANES candidates
# =============================================================================================
@nb.njit(forceinline=True, **_JIT)
def _ld(ws: np.ndarray, slot: int, l: int) -> float:
    """Slot ``slot`` of lane ``l`` in a block workspace (layout ``[slot, lane]``)."""
    return ws[slot * LANES + l]


@nb.njit(forceinline=True, **_JIT)
def _put(ws: np.ndarray, slot: int, l: int, v: float) -> None:
    ws[slot * LANES + l] = v


@nb.njit(forceinline=True, **_JIT)
def _limit(x: float, level: float, kind: float, th: float) -> tuple[float, float]:
    """Input limiter: value and slope d(out)/d(in). kind 0 none, 1 hard clip, 2 tanh.

    ``th = tanh(x/level)`` comes precomputed (:func:`_tanh_prepass`), so this is all selects.
    """
    hard = level if x > level else (-level if x < -level else x)
    hs = 0.0 if (x > level) | (x < -level) else 1.0
    v = hard if kind == 1.0 else (level * th if kind == 2.0 else x)
    s = hs if kind == 1.0 else (1.0 - th * th if kind == 2.0 else 1.0)
    return v, s


@nb.njit(forceinline=True, **_JIT)
def _step3(ws: np.ndarray, so: int, su: int, co: int, l: int, u: float, init: bool) -> None:
    """Tustin update of a 3-state block, x <- Ad x + Bd (u_prev + u), or (``init``) its steady
    state for a constant input ``u`` (slots: state, held input, coefficients).

    Branch-free: every load is unconditional and ``init`` only selects, so that the lane loop
    vectorises with plain (not masked) loads and stores.
    """
    x0, x1, x2 = _ld(ws, so, l), _ld(ws, so + 1, l), _ld(ws, so + 2, l)
    w = _ld(ws, su, l) + u
    y0 = (_ld(ws, co, l) * x0 + _ld(ws, co + 1, l) * x1 + _ld(ws, co + 2, l) * x2
          + _ld(ws, co + 9, l) * w)
    y1 = (_ld(ws, co + 3, l) * x0 + _ld(ws, co + 4, l) * x1 + _ld(ws, co + 5, l) * x2
          + _ld(ws, co + 10, l) * w)
    y2 = (_ld(ws, co + 6, l) * x0 + _ld(ws, co + 7, l) * x1 + _ld(ws, co + 8, l) * x2
          + _ld(ws, co + 11, l) * w)
    # steady state of the high-pass; wb = 0: a pure integrator in the denominator, the
    # observed states settle
    a0, a1 = _ld(ws, co + 13, l), _ld(ws, co + 14, l)
    pos = a0 > 0.0
    i0 = u / a0
    i1 = u / a1
    i0 = i0 if pos else 0.0
    i1 = 0.0 if pos else i1
    _put(ws, so, l, i0 if init else y0)
    _put(ws, so + 1, l, i1 if init else y1)
    _put(ws, so + 2, l, 0.0 if init else y2)
    _put(ws, su, l, u)


@nb.njit(forceinline=True, **_JIT)
def _perc(ws: np.ndarray, so: int, su: int, l: int, u: float, init: bool,
          k: tuple) -> float:
    """Step (or initialise) one vestibular filter and return its output.

    ``k`` is one block of :func:`design_perception` as a 10-tuple (uniform over lanes).
    """
    a00, a01, a10, a11, b0, b1, c0, c1, d, gss = k
    x0p, x1p = _ld(ws, so, l), _ld(ws, so + 1, l)  # unconditional: branch-free (see _step3)
    w = _ld(ws, su, l) + u
    x0 = u * gss if init else a00 * x0p + a01 * x1p + b0 * w
    x1 = 0.0 if init else a10 * x0p + a11 * x1p + b1 * w
    _put(ws, so, l, x0)
    _put(ws, so + 1, l, x1)
    _put(ws, su, l, u)
    return c0 * x0 + c1 * x1 + d * u


@nb.njit(forceinline=True, **_JIT)
def _tilt_target(y: float, yd: float, ydd: float, g: float) -> tuple[float, float, float]:
    """``asin(y/g)`` and its first two time derivatives (argument clipped to ±1)."""
    s = y / g
    sat = (s >= 1.0) | (s <= -1.0)
    sc = 0.0 if sat else s  # keeps the unused lanes finite
    c = math.sqrt(1.0 - sc * sc)
    sd = yd / g
    sdd = ydd / g
    ang = (0.5 * math.pi if s >= 1.0 else -0.5 * math.pi) if sat else asin(sc)
    d1 = 0.0 if sat else sd / c
    d2 = 0.0 if sat else sdd / c + sd * sd * sc / (c * c * c)
    return ang, d1, d2


@nb.njit(forceinline=True, **_JIT)
def _rate_limit(target: float, td: float, tdd: float, prev: float, prev_rate: float,
                rlim: float, alim: float, dt: float) -> tuple[float, float, float]:
    """Tilt angle after the rate (and optional acceleration) limiter: angle, rate, accel.

    Rate limit only: the output follows the target exactly (with its exact derivatives) when
    the step needed is within ``rlim·dt``, else it moves at ``±rlim``; it therefore settles
    on the target instead of hunting around it in fixed steps. With an acceleration limit the
    rate demand follows a braking curve ``sqrt(2·alim·|e|)`` so that it stops on the target.
    Every case is evaluated and one is selected (no branches: lanes differ in their limits).
    """
    e = target - prev
    # acceleration limited
    r_max = rlim if rlim > 0.0 else 1e300
    ae = abs(e)
    want = min(ae / dt, r_max, math.sqrt(2.0 * abs(alim) * ae))
    want = want if e >= 0.0 else -want
    lim = alim * dt
    dr = want - prev_rate
    dr = lim if dr > lim else (-lim if dr < -lim else dr)
    a_rate = prev_rate + dr
    a_ang = prev + a_rate * dt
    a_acc = dr / dt
    # rate limited only; an ideal rate limiter jumps in rate when it saturates or lets go:
    # the jump is differenced over one sample so that the head sees the lever-arm impulse
    step = rlim * dt
    up = e > step
    dn = e < -step
    r_ang = prev + step if up else (prev - step if dn else target)
    r_rate = rlim if up else (-rlim if dn else td)
    was_sat = (prev_rate == rlim) | (prev_rate == -rlim)
    r_acc = ((rlim - prev_rate) / dt if up else ((-rlim - prev_rate) / dt if dn
             else ((td - prev_rate) / dt if was_sat else tdd)))
    acc_lim = alim > 0.0
    no_lim = rlim <= 0.0
    ang = a_ang if acc_lim else (target if no_lim else r_ang)
    rate = a_rate if acc_lim else (td if no_lim else r_rate)
    acc = a_acc if acc_lim else (tdd if no_lim else r_acc)
    return ang, rate, acc


@nb.njit(forceinline=True, **_JIT)
def _tilt_lp(ws: np.ndarray, l: int, c: int, u: float, init: bool
             ) -> tuple[float, float, float]:
    """Tilt low-pass ``c`` (0 pitch from surge, 1 roll from sway): output and 2 derivatives."""
    co = W_CF + C_TILT + c * C_BLK2
    so = W_ST + S_TILT + 2 * c
    su = W_ST + S_TILT_U + c
    x0p, x1p = _ld(ws, so, l), _ld(ws, so + 1, l)  # unconditional: branch-free (see _step3)
    w = _ld(ws, su, l) + u
    y0 = _ld(ws, co, l) * x0p + _ld(ws, co + 1, l) * x1p + _ld(ws, co + 4, l) * w
    y1 = _ld(ws, co + 2, l) * x0p + _ld(ws, co + 3, l) * x1p + _ld(ws, co + 5, l) * w
    i0 = u / _ld(ws, co + 7, l)
    x0 = i0 if init else y0
    x1 = 0.0 if init else y1
    _put(ws, so, l, x0)
    _put(ws, so + 1, l, x1)
    _put(ws, su, l, u)
    kw2 = _ld(ws, co + 6, l)
    return kw2 * x0, kw2 * x1, kw2 * (u - _ld(ws, co + 7, l) * x0 - _ld(ws, co + 8, l) * x1)


@nb.njit(forceinline=True, **_JIT)
def _hp3(ws: np.ndarray, l: int, co: int, so: int, su: int, u: float, init: bool
         ) -> tuple[float, float, float, float, float, float, float, float]:
    """Step (or initialise) a 3-state high-pass block: k, a0, a1, a2, x0, x1, x2 and x3 = x2'."""
    _step3(ws, so, su, co, l, u, init)
    k, a0, a1, a2 = _ld(ws, co + 12, l), _ld(ws, co + 13, l), _ld(ws, co + 14, l), \
        _ld(ws, co + 15, l)
    x0, x1, x2 = _ld(ws, so, l), _ld(ws, so + 1, l), _ld(ws, so + 2, l)
    return k, a0, a1, a2, x0, x1, x2, u - a0 * x0 - a1 * x1 - a2 * x2


@nb.njit(forceinline=True, **_JIT)
def _hp_rot(ws: np.ndarray, l: int, c: int, u: float, ud: float, init: bool
            ) -> tuple[float, float, float]:
    """Rotational high-pass on Euler rate ``u`` (with its derivative ``ud``), integrated.

    Companion states of ``1/D(s)``: angle ``k s²/D`` = k x2, rate ``k s³/D`` = k x2', angular
    acceleration ``k s⁴/D`` from the input derivative.
    """
    k, a0, a1, a2, x0, x1, x2, x3 = _hp3(ws, l, W_CF + C_ROT + c * C_BLK3,
                                         W_ST + S_ROT + 3 * c, W_ST + S_ROT_U + c, u, init)
    return k * x2, k * x3, k * (ud - a0 * x1 - a1 * x2 - a2 * x3)


@nb.njit(forceinline=True, **_JIT)
def _hp_trans(ws: np.ndarray, l: int, c: int, u: float, init: bool
              ) -> tuple[float, float, float]:
    """Translational high-pass on inertial acceleration demand ``u``: position, velocity, accel.

    Position ``k s/D`` = k x1, velocity ``k s²/D`` = k x2, acceleration ``k s³/D`` = k x2'.
    """
    k, a0, a1, a2, x0, x1, x2, x3 = _hp3(ws, l, W_CF + C_TRANS + c * C_BLK3,
                                         W_ST + S_TRANS + 3 * c, W_ST + S_TRANS_U + c, u, init)
    return k * x1, k * x2, k * x3


@nb.njit(forceinline=True, **_JIT)
def _leg2(px: float, py: float, pz: float, lis: tuple, geo: tuple, i: int) -> float:
    """Squared length of actuator ``i`` [m²], ``|t + L_IS p_i - b_i|²`` (``geo``:
    :func:`_geo_tuple`).

    The metric sums keep the squared lengths' min/max (``sqrt`` is monotonic and correctly
    rounded, so ``sqrt(min x) == min sqrt(x)`` exactly; :func:`_block_metrics` takes the root)
    and compare them with the stroke ends mapped exactly into the squared domain
    (:func:`stroke_limits_sq`): the scoring loop needs no square root.
    """
    tx, ty, tz = geo[3 * i], geo[3 * i + 1], geo[3 * i + 2]
    bx, by, bz = geo[18 + 3 * i], geo[18 + 3 * i + 1], geo[18 + 3 * i + 2]
    l00, l01, l02, l10, l11, l12, l20, l21, l22 = lis
    dx = px + l00 * tx + l01 * ty + l02 * tz - bx
    dy = py + l10 * tx + l11 * ty + l12 * tz - by
    dz = pz + l20 * tx + l21 * ty + l22 * tz - bz
    return dx * dx + dy * dy + dz * dz


@nb.njit(forceinline=True, **_JIT)
def _acc_axis(ws: np.ndarray, l: int, j: int, init: bool, an: float, a0: float, s_raw: float,
              thr: float) -> None:
    """Perceived-error sums of axis ``j`` (``M_SSE``, ``M_SUM_*``; ``M_N_THR`` is counted by
    :func:`_count_thr`, only in the counting copies of the loop: ``thr`` is not used here, the
    call names each axis's threshold beside its sums).

    The signals are summed shifted by their first sample (``M_S0``, set at ``init``), so that
    variances do not cancel (heave carries a -0.4 g bias).
    """
    m = W_M
    s0 = _ld(ws, m + M_S0 + j, l)
    s0 = s_raw if init else s0  # load, then select (not a masked load)
    _put(ws, m + M_S0 + j, l, s0)
    e = an - s_raw
    s = s_raw - s0
    a = an - a0
    _put(ws, m + M_SSE + j, l, _ld(ws, m + M_SSE + j, l) + e * e)
    _put(ws, m + M_SUM_S + j, l, _ld(ws, m + M_SUM_S + j, l) + s)
    _put(ws, m + M_SUM_SS + j, l, _ld(ws, m + M_SUM_SS + j, l) + s * s)
    _put(ws, m + M_SUM_AS + j, l, _ld(ws, m + M_SUM_AS + j, l) + a * s)


@nb.njit(forceinline=True, **_JIT)
def _count_thr(ws: np.ndarray, l: int, j: int, an: float, s_raw: float, thr: float) -> None:
    """``M_N_THR``: one more sample whose perceived error on axis ``j`` exceeds ``thr``."""
    e = an - s_raw
    _put(ws, W_M + M_N_THR + j, l, _ld(ws, W_M + M_N_THR + j, l) + (1.0 if abs(e) > thr else 0.0))


@nb.njit(forceinline=True, **_JIT)
def _acc_minmax(ws: np.ndarray, l: int, s_min: int, s_max: int, v: float) -> None:
    """Running min and max of ``v`` in slots ``s_min``, ``s_max`` (NaN never enters them).

    ``min(old, v)`` stored back where ``old`` came from is ``store(select(v < old, v,
    load))``, which LLVM turns into a masked store (``vmaskmovpd``, slow on AMD cores). The
    outer ``max(-inf, ·)`` / ``min(inf, ·)`` changes no value (the running min is never NaN)
    but hides the load from that fold: both become plain ``vminpd``/``vmaxpd`` and a store.
    """
    mn = min(_ld(ws, s_min, l), v)
    mx = max(_ld(ws, s_max, l), v)
    _put(ws, s_min, l, max(-np.inf, mn))
    _put(ws, s_max, l, min(np.inf, mx))


@nb.njit(forceinline=True, **_JIT)
def _acc_env(ws: np.ndarray, l: int, j: int, v: float, lim: tuple, beyond: float) -> float:
    """Min/max of envelope output ``j`` (``out`` order); returns ``beyond`` or 1 if outside."""
    _acc_minmax(ws, l, W_M + M_ENV_MIN + j, W_M + M_ENV_MAX + j, v)
    return max(beyond, 1.0 if (v < lim[j]) | (v > lim[18 + j]) else 0.0)


@nb.njit(forceinline=True, **_JIT)
def _acc_leg(ws: np.ndarray, l: int, i: int, v2: float, lim: tuple, beyond: float) -> float:
    """Min/max of actuator ``i``'s squared length ``v2`` [m²]; returns ``beyond`` or 1 if
    beyond its stroke (``lim``'s stroke ends are in the squared domain,
    :func:`stroke_limits_sq`)."""
    _acc_minmax(ws, l, W_M + M_LEG_MIN + i, W_M + M_LEG_MAX + i, v2)
    return max(beyond, 1.0 if (v2 < lim[36 + i]) | (v2 > lim[42 + i]) else 0.0)


@nb.njit(**_JIT)
def _geo_tuple(base: np.ndarray, top: np.ndarray) -> tuple:
    """The joints as one 36-tuple: top (6 x 3, row-major) [m], then base [m]."""
    v = np.empty(36)
    for i in range(6):
        for k in range(3):
            v[3 * i + k] = top[i, k]
            v[18 + 3 * i + k] = base[i, k]
    return to_fixed_tuple(v, 36)


@nb.njit(**_JIT)
def _lim_tuple(env_lo: np.ndarray, env_hi: np.ndarray, leg_min: np.ndarray,
               leg_max: np.ndarray, thr: np.ndarray) -> tuple:
    """The limits as one 54-tuple: envelope minima (18, ``out`` order), maxima (18), actuator
    minima (6) and maxima (6) [m²: the squared-length domain of :func:`stroke_limits_sq`],
    perceived-error thresholds (6)."""
    v = np.empty(54)
    v[0:18] = env_lo
    v[18:36] = env_hi
    v[36:42] = leg_min
    v[42:48] = leg_max
    v[48:54] = thr
    return to_fixed_tuple(v, 54)


def _sq_lower(lim: float) -> float:
    """The smallest ``x`` with ``sqrt(x) >= lim``: ``sqrt(x) < lim`` exactly when ``x`` is
    below it (-inf when nothing is below ``lim``, e.g. ``lim <= 0`` or NaN)."""
    if not lim > 0.0:
        return -math.inf
    t = np.float64(lim) * np.float64(lim)
    if not math.isfinite(t):
        return math.inf
    while np.sqrt(t) >= lim:
        t = np.nextafter(t, -np.inf)
    while np.sqrt(np.nextafter(t, np.inf)) < lim:
        t = np.nextafter(t, np.inf)
    return float(np.nextafter(t, np.inf))


def _sq_upper(lim: float) -> float:
    """The largest ``x`` with ``sqrt(x) <= lim``: ``sqrt(x) > lim`` exactly when ``x`` is
    above it (+inf when nothing is above, e.g. NaN; -inf for ``lim < 0``)."""
    if math.isnan(lim):
        return math.inf
    if lim < 0.0:
        return -math.inf
    t = np.float64(lim) * np.float64(lim)
    if not math.isfinite(t):
        return math.inf
    while np.sqrt(t) > lim:
        t = np.nextafter(t, -np.inf)
    while np.sqrt(np.nextafter(t, np.inf)) <= lim:
        t = np.nextafter(t, np.inf)
    return float(t)


def stroke_limits_sq(leg_min: np.ndarray, leg_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Actuator stroke ends [m] mapped into the squared-length domain of the loop [m²].

    For a squared length ``x >= 0`` and correctly rounded ``sqrt``: ``sqrt(x) < leg_min``
    exactly when ``x < lo`` and ``sqrt(x) > leg_max`` exactly when ``x > hi`` (the ends found
    ulp by ulp, not as ``leg_min²``, whose rounding could move a sample across the limit).
    """
    lo = np.array([_sq_lower(float(v)) for v in np.asarray(leg_min, dtype=float)])
    hi = np.array([_sq_upper(float(v)) for v in np.asarray(leg_max, dtype=float)])
    return lo, hi


@nb.njit(forceinline=True, **_JIT)
def _limited_inputs(ws: np.ndarray, l: int, uin: tuple, g: float) -> tuple:
    """This sample's inputs through lane ``l``'s optional limiters (translational on the
    increment from the 1 g level): ``(fx, fy, fz, p, q, r, pd, qd, rd)``, f_RC [m/s²], omega
    [rad/s], omega_dot [rad/s²] (the rate derivatives scaled by the rate limiters' slopes)."""
    fxi, fyi, fzi, pin, qin, rin, pdin, qdin, rdin = uin
    cl, ck = W_CF + C_LIM_LEVEL, W_CF + C_LIM_KIND
    fx, _ = _limit(fxi, _ld(ws, cl, l), _ld(ws, ck, l), _ld(ws, W_TANH, l))
    fy, _ = _limit(fyi, _ld(ws, cl + 1, l), _ld(ws, ck + 1, l), _ld(ws, W_TANH + 1, l))
    fz, _ = _limit(fzi + g, _ld(ws, cl + 2, l), _ld(ws, ck + 2, l), _ld(ws, W_TANH + 2, l))
    p, sp_ = _limit(pin, _ld(ws, cl + 3, l), _ld(ws, ck + 3, l), _ld(ws, W_TANH + 3, l))
    q, sq_ = _limit(qin, _ld(ws, cl + 4, l), _ld(ws, ck + 4, l), _ld(ws, W_TANH + 4, l))
    r, sr_ = _limit(rin, _ld(ws, cl + 5, l), _ld(ws, ck + 5, l), _ld(ws, W_TANH + 5, l))
    return fx, fy, fz - g, p, q, r, pdin * sp_, qdin * sq_, rdin * sr_


@nb.njit(forceinline=True, **_JIT)
def _tilt_coordination(ws: np.ndarray, l: int, fx: float, fy: float, init: bool, dt: float,
                       g: float) -> tuple:
    """Tilt coordination of lane ``l``: low-pass on body specific force [m/s²], asin, rate
    and acceleration limits; stores the tilt states.

    Returns ``(theta, theta', theta'', phi, phi', phi'', sin theta, cos theta)`` of the tilt
    [rad, rad/s, rad/s²] (at the first sample the unlimited target, at rest).
    """
    yx, yxd, yxdd = _tilt_lp(ws, l, 0, fx, init)
    yy, yyd, yydd = _tilt_lp(ws, l, 1, fy, init)
    rlim, alim = _ld(ws, W_CF + C_TILT_RATE, l), _ld(ws, W_CF + C_TILT_ACCEL, l)
    tt, ttd, ttdd = _tilt_target(yx, yxd, yxdd, g)
    rl_t, rl_td, rl_tdd = _rate_limit(tt, ttd, ttdd, _ld(ws, W_ST + S_TILT_ANG, l),
                                      _ld(ws, W_ST + S_TILT_RATE, l), rlim, alim, dt)
    th_t = tt if init else rl_t
    th_td = 0.0 if init else rl_td
    th_tdd = 0.0 if init else rl_tdd
    # roll tilt: phi = -asin(w), w = f_y,LP / (g cos theta_tc), with the theta dependence
    sth_t, ct = sincos(th_t)
    tnt = sth_t / ct
    gc = g * ct
    w_ = yy / gc
    wd = (yyd + yy * tnt * th_td) / gc
    wdd = (yydd + 2.0 * yyd * tnt * th_td + yy * (1.0 + 2.0 * tnt * tnt) * th_td * th_td
           + yy * tnt * th_tdd) / gc
    pt, ptd, ptdd = _tilt_target(w_ * g, wd * g, wdd * g, g)
    rl_p, rl_pd, rl_pdd = _rate_limit(-pt, -ptd, -ptdd, _ld(ws, W_ST + S_TILT_ANG + 1, l),
                                      _ld(ws, W_ST + S_TILT_RATE + 1, l), rlim, alim, dt)
    ph_t = -pt if init else rl_p
    ph_td = 0.0 if init else rl_pd
    ph_tdd = 0.0 if init else rl_pdd
    _put(ws, W_ST + S_TILT_ANG, l, th_t)
    _put(ws, W_ST + S_TILT_ANG + 1, l, ph_t)
    _put(ws, W_ST + S_TILT_RATE, l, th_td)
    _put(ws, W_ST + S_TILT_RATE + 1, l, ph_td)
    return th_t, th_td, th_tdd, ph_t, ph_td, ph_tdd, sth_t, ct


@nb.njit(forceinline=True, **_JIT)
def _rotational_demand(ws: np.ndarray, l: int, init: bool, p: float, q: float, r: float,
                       pd: float, qd: float, rd: float, ph_t: float, sth_t: float,
                       ct: float) -> tuple:
    """Euler-rate demand ``T_s(beta_prev) omega`` of the rotational channels [rad/s] and its
    derivative [rad/s²] (:func:`euler_rate_demand`) at lane ``l``'s previous attitude.

    At the first sample the attitude is the tilt's (``ph_t`` and ``sin``/``cos`` of the pitch
    tilt), at rest: one sincos more per sample than a branch would need, but no masked loads
    (a load inside a conditional expression would be a masked load: load, then select).
    """
    sf_i, cf_i = sincos(ph_t)
    phd0, thd0 = _ld(ws, W_ST + S_BETA_D, l), _ld(ws, W_ST + S_BETA_D + 1, l)
    sf, cfi = _ld(ws, W_ST + S_TRIG, l), _ld(ws, W_ST + S_TRIG + 1, l)
    st_, ct_ = _ld(ws, W_ST + S_TRIG + 2, l), _ld(ws, W_ST + S_TRIG + 3, l)
    phd0 = 0.0 if init else phd0
    thd0 = 0.0 if init else thd0
    sf = sf_i if init else sf
    cfi = cf_i if init else cfi
    st_ = sth_t if init else st_
    ct_ = ct if init else ct_
    return euler_rate_demand(p, q, r, pd, qd, rd, sf, cfi, st_, ct_, phd0, thd0)


@nb.njit(forceinline=True, **_JIT)
def _attitude(ws: np.ndarray, l: int, phi: float, the: float, psi: float, phid: float,
              thed: float, psid: float) -> tuple:
    """The simulator's attitude [rad] as ``(sin phi, cos phi, sin theta, cos theta, L_IS)``,
    ``L_IS`` body to inertial (Euler 3-2-1) as a row-major 9-tuple; stores the Euler rates
    [rad/s] and the trigonometry for the next sample's rotational demand."""
    _put(ws, W_ST + S_BETA_D, l, phid)
    _put(ws, W_ST + S_BETA_D + 1, l, thed)
    _put(ws, W_ST + S_BETA_D + 2, l, psid)
    sf, cfi = sincos(phi)
    sth, cth = sincos(the)
    sps, cps = sincos(psi)
    _put(ws, W_ST + S_TRIG, l, sf)
    _put(ws, W_ST + S_TRIG + 1, l, cfi)
    _put(ws, W_ST + S_TRIG + 2, l, sth)
    _put(ws, W_ST + S_TRIG + 3, l, cth)
    lis = (cth * cps, sf * sth * cps - cfi * sps, cfi * sth * cps + sf * sps,
           cth * sps, sf * sth * sps + cfi * cps, cfi * sth * sps - sf * cps,
           -sth, sf * cth, cfi * cth)
    return sf, cfi, sth, cth, lis


@nb.njit(forceinline=True, **_JIT)
def _head_motion(lis: tuple, ax: float, ay: float, az: float, g: float, sf: float,
                 cfi: float, sth: float, cth: float, phid: float, thed: float, psid: float,
                 phidd: float, thedd: float, psidd: float, rz3: tuple) -> tuple:
    """The simulator's motion at the pilot's head: ``(f_p, omega_s, omega_dot_s)`` as nine
    floats, body axes [m/s², rad/s, rad/s²].

    Specific force at the RC (Eqn 4) ``f_s = L_SI (a_I - g_I)`` from the inertial
    acceleration ``a`` [m/s²], body rates from the Euler rates and their exact derivative,
    and the head's lever arm ``r_z`` [m] (Eqn 5): ``f_p = f_s + w_dot x r_z + w x (w x r_z)``.
    """
    l00, l01, l02, l10, l11, l12, l20, l21, l22 = lis
    azg = az - g
    fsx = l00 * ax + l10 * ay + l20 * azg
    fsy = l01 * ax + l11 * ay + l21 * azg
    fsz = l02 * ax + l12 * ay + l22 * azg
    wsx = phid - psid * sth
    wsy = thed * cfi + psid * sf * cth
    wsz = -thed * sf + psid * cfi * cth
    wdx = phidd - psidd * sth - psid * thed * cth
    wdy = (thedd * cfi - thed * phid * sf + psidd * sf * cth + psid * phid * cfi * cth
           - psid * thed * sf * sth)
    wdz = (-thedd * sf - thed * phid * cfi + psidd * cfi * cth - psid * phid * sf * cth
           - psid * thed * cfi * sth)
    rx, ry, rz = rz3
    cx = wsy * rz - wsz * ry
    cy = wsz * rx - wsx * rz
    cz = wsx * ry - wsy * rx
    fpx = fsx + (wdy * rz - wdz * ry) + (wsy * cz - wsz * cy)
    fpy = fsy + (wdz * rx - wdx * rz) + (wsz * cx - wsx * cz)
    fpz = fsz + (wdx * ry - wdy * rx) + (wsx * cy - wsy * cx)
    return fpx, fpy, fpz, wsx, wsy, wsz, wdx, wdy, wdz


@nb.njit(forceinline=True, **_JIT)
def _store_outputs(ws: np.ndarray, l: int, perc: tuple, env: tuple, head: tuple, tilt: tuple,
                   legs2: tuple) -> None:
    """Lane ``l``'s signals into their ``O_*`` slots: the perceived ``perc`` (f [m/s²], omega
    [rad/s]), the envelope's ``env`` (out[0:18] order), the head's motion ``head`` (f_p,
    omega_s, omega_dot_s), the tilt ``tilt`` (theta, phi [rad], their rates [rad/s]) and the
    squared leg lengths ``legs2`` [m²] (stored as lengths [m])."""
    o = W_OUT
    _put(ws, o + O_PF, l, perc[0])
    _put(ws, o + O_PF + 1, l, perc[1])
    _put(ws, o + O_PF + 2, l, perc[2])
    _put(ws, o + O_PW, l, perc[3])
    _put(ws, o + O_PW + 1, l, perc[4])
    _put(ws, o + O_PW + 2, l, perc[5])
    _put(ws, o + O_POS, l, env[0])
    _put(ws, o + O_POS + 1, l, env[1])
    _put(ws, o + O_POS + 2, l, env[2])
    _put(ws, o + O_VEL, l, env[3])
    _put(ws, o + O_VEL + 1, l, env[4])
    _put(ws, o + O_VEL + 2, l, env[5])
    _put(ws, o + O_ACC, l, env[6])
    _put(ws, o + O_ACC + 1, l, env[7])
    _put(ws, o + O_ACC + 2, l, env[8])
    _put(ws, o + O_BETA, l, env[9])
    _put(ws, o + O_BETA + 1, l, env[10])
    _put(ws, o + O_BETA + 2, l, env[11])
    _put(ws, o + O_BETA_D, l, env[12])
    _put(ws, o + O_BETA_D + 1, l, env[13])
    _put(ws, o + O_BETA_D + 2, l, env[14])
    _put(ws, o + O_BETA_DD, l, env[15])
    _put(ws, o + O_BETA_DD + 1, l, env[16])
    _put(ws, o + O_BETA_DD + 2, l, env[17])
    _put(ws, o + O_FSP, l, head[0])
    _put(ws, o + O_FSP + 1, l, head[1])
    _put(ws, o + O_FSP + 2, l, head[2])
    _put(ws, o + O_WS, l, head[3])
    _put(ws, o + O_WS + 1, l, head[4])
    _put(ws, o + O_WS + 2, l, head[5])
    _put(ws, o + O_WS_D, l, head[6])
    _put(ws, o + O_WS_D + 1, l, head[7])
    _put(ws, o + O_WS_D + 2, l, head[8])
    _put(ws, o + O_TILT, l, tilt[0])
    _put(ws, o + O_TILT + 1, l, tilt[1])
    _put(ws, o + O_TILT_D, l, tilt[2])
    _put(ws, o + O_TILT_D + 1, l, tilt[3])
    _put(ws, o + O_LEG, l, math.sqrt(legs2[0]))
    _put(ws, o + O_LEG + 1, l, math.sqrt(legs2[1]))
    _put(ws, o + O_LEG + 2, l, math.sqrt(legs2[2]))
    _put(ws, o + O_LEG + 3, l, math.sqrt(legs2[3]))
    _put(ws, o + O_LEG + 4, l, math.sqrt(legs2[4]))
    _put(ws, o + O_LEG + 5, l, math.sqrt(legs2[5]))


@nb.njit(forceinline=True, **_JIT)
def _perception_sums(ws: np.ndarray, l: int, init: bool, counts: bool, ac: tuple, ac0: tuple,
                     perc: tuple, lim: tuple) -> None:
    """Lane ``l``'s error sums of the six perceived axes ``perc`` against the aircraft's
    ``ac`` (``ac0`` its first sample); with ``counts`` also the samples whose error is beyond
    the perception thresholds (``lim[48:54]``)."""
    _acc_axis(ws, l, 0, init, ac[0], ac0[0], perc[0], lim[48])
    _acc_axis(ws, l, 1, init, ac[1], ac0[1], perc[1], lim[49])
    _acc_axis(ws, l, 2, init, ac[2], ac0[2], perc[2], lim[50])
    _acc_axis(ws, l, 3, init, ac[3], ac0[3], perc[3], lim[51])
    _acc_axis(ws, l, 4, init, ac[4], ac0[4], perc[4], lim[52])
    _acc_axis(ws, l, 5, init, ac[5], ac0[5], perc[5], lim[53])
    if counts:  # (else dead code, compiled away)
        _count_thr(ws, l, 0, ac[0], perc[0], lim[48])
        _count_thr(ws, l, 1, ac[1], perc[1], lim[49])
        _count_thr(ws, l, 2, ac[2], perc[2], lim[50])
        _count_thr(ws, l, 3, ac[3], perc[3], lim[51])
        _count_thr(ws, l, 4, ac[4], perc[4], lim[52])
        _count_thr(ws, l, 5, ac[5], perc[5], lim[53])


@nb.njit(forceinline=True, **_JIT)
def _limit_sums(ws: np.ndarray, l: int, counts: bool, env: tuple, legs2: tuple,
                lim: tuple) -> None:
    """Lane ``l``'s minima and maxima of the envelope's signals ``env`` (out[0:18] order:
    (pos, vel, acc) x (surge, sway, heave), then (angle, rate, acceleration) x (roll, pitch,
    yaw)) and of the squared leg lengths ``legs2`` [m²]; with ``counts`` also the samples
    beyond the envelope and beyond the stroke."""
    be = _acc_env(ws, l, 0, env[0], lim, 0.0)
    be = _acc_env(ws, l, 1, env[1], lim, be)
    be = _acc_env(ws, l, 2, env[2], lim, be)
    be = _acc_env(ws, l, 3, env[3], lim, be)
    be = _acc_env(ws, l, 4, env[4], lim, be)
    be = _acc_env(ws, l, 5, env[5], lim, be)
    be = _acc_env(ws, l, 6, env[6], lim, be)
    be = _acc_env(ws, l, 7, env[7], lim, be)
    be = _acc_env(ws, l, 8, env[8], lim, be)
    be = _acc_env(ws, l, 9, env[9], lim, be)
    be = _acc_env(ws, l, 10, env[10], lim, be)
    be = _acc_env(ws, l, 11, env[11], lim, be)
    be = _acc_env(ws, l, 12, env[12], lim, be)
    be = _acc_env(ws, l, 13, env[13], lim, be)
    be = _acc_env(ws, l, 14, env[14], lim, be)
    be = _acc_env(ws, l, 15, env[15], lim, be)
    be = _acc_env(ws, l, 16, env[16], lim, be)
    be = _acc_env(ws, l, 17, env[17], lim, be)
    bl = _acc_leg(ws, l, 0, legs2[0], lim, 0.0)
    bl = _acc_leg(ws, l, 1, legs2[1], lim, bl)
    bl = _acc_leg(ws, l, 2, legs2[2], lim, bl)
    bl = _acc_leg(ws, l, 3, legs2[3], lim, bl)
    bl = _acc_leg(ws, l, 4, legs2[4], lim, bl)
    bl = _acc_leg(ws, l, 5, legs2[5], lim, bl)
    if counts:  # (else the exceedance flags above are dead code: compiled away)
        _put(ws, W_M + M_N_ENV, l, _ld(ws, W_M + M_N_ENV, l) + be)
        _put(ws, W_M + M_N_LEG, l, _ld(ws, W_M + M_N_LEG, l) + bl)


@nb.njit(forceinline=True, **_JIT)
def _lane(ws: np.ndarray, l: int, init: bool, outs: bool, counts: bool, uin: tuple, ac: tuple,
          ac0: tuple, oto: tuple, can: tuple, rz3: tuple, geo: tuple, lim: tuple, dt: float,
          g: float) -> None:
    """One sample of lane ``l``: CWA, simulator kinematics, hexapod legs, simulator perception
    and the metric sums.

    Reads and writes only the block workspace ``ws``; the uniform data come as tuples (this
    sample's inputs ``uin``: f_RC [m/s²], omega [rad/s], omega_dot [rad/s²]; the aircraft's
    perceived signals of this sample ``ac`` and of the first ``ac0``; the vestibular
    coefficients; r_z [m]; the joints ``geo`` (:func:`_geo_tuple`) and the limits ``lim``
    (:func:`_lim_tuple`)), so that the loop over lanes has a single array to check for
    aliasing. The body is straight-line: ``init`` (block-uniform) only selects, every load is
    unconditional, so that the lane loop vectorises without masked loads or stores; the
    values stay in registers from the filters to the sums. ``outs`` (a constant in each copy
    of the lane loop) stores the ``O_*`` outputs; the scoring loop leaves them out. Without
    ``counts`` the samples beyond a limit or threshold are not counted (``M_N_*`` slots left
    as they are): an optimiser's score needs none of them.
    """
    fx, fy, fz, p, q, r, pd, qd, rd = _limited_inputs(ws, l, uin, g)
    th_t, th_td, th_tdd, ph_t, ph_td, ph_tdd, sth_t, ct = _tilt_coordination(
        ws, l, fx, fy, init, dt, g)
    # ----- rotational channel: Euler rates at the previous attitude, high-pass, integrate
    u_rot0, u_rot1, u_rot2, ud_rot0, ud_rot1, ud_rot2 = _rotational_demand(
        ws, l, init, p, q, r, pd, qd, rd, ph_t, sth_t, ct)
    a_r, ad_r, add_r = _hp_rot(ws, l, 0, u_rot0, ud_rot0, init)
    a_p, ad_p, add_p = _hp_rot(ws, l, 1, u_rot1, ud_rot1, init)
    a_y, ad_y, add_y = _hp_rot(ws, l, 2, u_rot2, ud_rot2, init)

    # ----- simulator attitude = high-passed angles + tilt
    phi = a_r + ph_t
    the = a_p + th_t
    psi = a_y
    phid = ad_r + ph_td
    thed = ad_p + th_td
    psid = ad_y
    phidd = add_r + ph_tdd
    thedd = add_p + th_tdd
    psidd = add_y
    sf, cfi, sth, cth, lis = _attitude(ws, l, phi, the, psi, phid, thed, psid)
    l00, l01, l02, l10, l11, l12, l20, l21, l22 = lis

    # ----- translational channel: a_I = L_IS f + g_I, high-pass, double integration
    px, vx, ax = _hp_trans(ws, l, 0, l00 * fx + l01 * fy + l02 * fz, init)
    py, vy, ay = _hp_trans(ws, l, 1, l10 * fx + l11 * fy + l12 * fz, init)
    pz, vz, az = _hp_trans(ws, l, 2, l20 * fx + l21 * fy + l22 * fz + g, init)
    fpx, fpy, fpz, wsx, wsy, wsz, wdx, wdy, wdz = _head_motion(
        lis, ax, ay, az, g, sf, cfi, sth, cth, phid, thed, psid, phidd, thedd, psidd, rz3)

    # ----- perception in the simulator
    pf0 = _perc(ws, W_ST + S_OTO, W_ST + S_OTO_U, l, fpx, init, oto)
    pf1 = _perc(ws, W_ST + S_OTO + 2, W_ST + S_OTO_U + 1, l, fpy, init, oto)
    pf2 = _perc(ws, W_ST + S_OTO + 4, W_ST + S_OTO_U + 2, l, fpz, init, oto)
    pw0 = _perc(ws, W_ST + S_CAN, W_ST + S_CAN_U, l, wsx, init, can)
    pw1 = _perc(ws, W_ST + S_CAN + 2, W_ST + S_CAN_U + 1, l, wsy, init, can)
    pw2 = _perc(ws, W_ST + S_CAN + 4, W_ST + S_CAN_U + 2, l, wsz, init, can)
    perc = (pf0, pf1, pf2, pw0, pw1, pw2)

    # ----- hexapod inverse kinematics l_i = t + L_IS p_i - b_i [m]
    # (squared: the sums take min/max of the squares, see _leg2)
    legs2 = (_leg2(px, py, pz, lis, geo, 0), _leg2(px, py, pz, lis, geo, 1),
             _leg2(px, py, pz, lis, geo, 2), _leg2(px, py, pz, lis, geo, 3),
             _leg2(px, py, pz, lis, geo, 4), _leg2(px, py, pz, lis, geo, 5))
    # the envelope's signals in the order of out[0:18]
    env = (px, py, pz, vx, vy, vz, ax, ay, az, phi, the, psi, phid, thed, psid, phidd, thedd,
           psidd)
    if outs:  # (the outputs in their slots; a scoring loop only needs the sums)
        _store_outputs(ws, l, perc, env, (fpx, fpy, fpz, wsx, wsy, wsz, wdx, wdy, wdz),
                       (th_t, ph_t, th_td, ph_td), legs2)
    # ----- metric sums (the values are still in registers)
    _perception_sums(ws, l, init, counts, ac, ac0, perc, lim)
    _limit_sums(ws, l, counts, env, legs2, lim)


@nb.njit(**_JIT)
def _tanh_prepass(ws: np.ndarray, inp: np.ndarray, n: int, g: float) -> None:
    """``tanh(x/level)`` of the smooth-limited inputs of sample ``n`` into the W_TANH slots.

    Scalar libm calls, run only for blocks that have a smooth limiter (rare).
    """
    for j in range(6):
        x = inp[n, j] + (g if j == 2 else 0.0)
        for l in range(LANES):
            if _ld(ws, W_CF + C_LIM_KIND + j, l) == 2.0:
                _put(ws, W_TANH + j, l, math.tanh(x / _ld(ws, W_CF + C_LIM_LEVEL + j, l)))


@nb.njit(forceinline=True, **_JIT)
def _lanes(ws: np.ndarray, init: bool, outs: bool, counts: bool, uin: tuple, ac: tuple,
           ac0: tuple, oto: tuple, can: tuple, rz3: tuple, geo: tuple, lim: tuple, dt: float,
           g: float) -> None:
    """The loop over the lanes of a block (inlined, so that the constant flags fold)."""
    for l in range(LANES):
        _lane(ws, l, init, outs, counts, uin, ac, ac0, oto, can, rz3, geo, lim, dt, g)


@nb.njit(forceinline=True, **_JIT)
def _sample(ws: np.ndarray, inp: np.ndarray, n: int, init: bool, outs: bool, counts: bool,
            ac: tuple, ac0: tuple, oto: tuple, can: tuple, rz3: tuple, geo: tuple, lim: tuple,
            dt: float, g: float, has_tanh: bool) -> None:
    """Advance a block of LANES candidates by one sample and add it to the metric sums (the
    only implementation; inlined into its callers with constant ``init``, ``outs`` and
    ``counts``, see :func:`_lane`).

    Parameters
    ----------
    ws : (N_WS·LANES,) block workspace, layout ``[slot, lane]`` (see the ``W_*`` regions):
        coefficients of each lane's MTS, its state (updated in place; ``init`` sets it to the
        steady state of this sample), its outputs (written in place if ``outs``) and its
        metric sums (``init`` also sets the ``M_S0`` shift)
    inp : (N, 9) record inputs (f_RC [m/s²], omega [rad/s], omega_dot [rad/s²]); ``n`` the row
    ac, ac0 : the aircraft's perceived signals (6) at this sample and at the first
    oto, can : vestibular coefficients (:func:`design_perception`) as 10-tuples
    rz3 : head position from the rotation centre in the cab [m]
    geo, lim : joints (:func:`_geo_tuple`) and limits (:func:`_lim_tuple`, stroke ends
        squared by :func:`stroke_limits_sq`)
    has_tanh : some lane has a smooth limiter
    """
    uin = to_fixed_tuple(inp[n], N_IN)
    if has_tanh:
        _tanh_prepass(ws, inp, n, g)
    _lanes(ws, init, outs, counts, uin, ac, ac0, oto, can, rz3, geo, lim, dt, g)


@nb.njit(**_JIT)
def _step(ws: np.ndarray, inp: np.ndarray, n: int, init: bool, ac: tuple, ac0: tuple,
          oto: tuple, can: tuple, rz3: tuple, geo: tuple, lim: tuple, dt: float, g: float,
          has_tanh: bool) -> None:
    """One sample with every output (:func:`_sample`), for the streaming caller.

    Two copies of the lane loop, each with a constant init flag: the first sample's selects
    fold away from the other samples' loop (a runtime flag there, uniform as it is, made LLVM
    mask the loads and stores it guards).
    """
    if init:
        _sample(ws, inp, n, True, True, True, ac, ac0, oto, can, rz3, geo, lim, dt, g,
                has_tanh)
    else:
        _sample(ws, inp, n, False, True, True, ac, ac0, oto, can, rz3, geo, lim, dt, g,
                has_tanh)


# =============================================================================================
# the three callers
# =============================================================================================
@nb.njit(**_JIT)
def _load_block(ws: np.ndarray, params: np.ndarray, first: int, dt: float) -> bool:
    """Design the MTSs ``params[first:first+LANES]`` into the lanes of a block workspace.

    Lanes past the end of ``params`` repeat the last candidate (their results are dropped).
    Returns whether any lane has a smooth (tanh) limiter.
    """
    cf = np.empty(N_COEF)
    has_tanh = False
    last = params.shape[0] - 1
    for l in range(LANES):
        _design(params[min(first + l, last)], dt, cf)
        for j in range(N_COEF):
            _put(ws, W_CF + j, l, cf[j])
        for j in range(6):
            has_tanh |= cf[C_LIM_KIND + j] == 2.0
    return has_tanh


def envelope_out_order(envelope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Envelope limits ``(6 DOF, 3 kinds, 2)`` rearranged in the order of ``out[0:18]``."""
    lo = np.empty(18)
    hi = np.empty(18)
    for d in range(6):
        for kind in range(3):
            j = (3 * kind + d) if d < 3 else (9 + 3 * kind + d - 3)
            lo[j] = envelope[d, kind, 0]
            hi[j] = envelope[d, kind, 1]
    return lo, hi


def env_sums_by_dof(v: np.ndarray) -> np.ndarray:
    """Metric min/max slots ``(..., 18)`` in ``out`` order as ``(..., 6 DOF, 3 kinds)``."""
    res = np.empty(v.shape[:-1] + (6, 3))
    for d in range(6):
        for kind in range(3):
            j = (3 * kind + d) if d < 3 else (9 + 3 * kind + d - 3)
            res[..., d, kind] = v[..., j]
    return res


@nb.njit(**_JIT)
def _reset_metrics(ws: np.ndarray) -> None:
    """Metric sums of every lane to zero, the min/max slots to ±inf."""
    for j in range(N_METRIC):
        v = 0.0
        if M_ENV_MIN <= j < M_ENV_MIN + 18 or M_LEG_MIN <= j < M_LEG_MIN + 6:
            v = np.inf
        elif M_ENV_MAX <= j < M_ENV_MAX + 18 or M_LEG_MAX <= j < M_LEG_MAX + 6:
            v = -np.inf
        for l in range(LANES):
            _put(ws, W_M + j, l, v)


@nb.njit(**_JIT)
def _perc_tuples(pc: np.ndarray) -> tuple[tuple, tuple]:
    """The two vestibular blocks of :func:`design_perception` as 10-tuples."""
    return to_fixed_tuple(pc[0:P_BLK], P_BLK), to_fixed_tuple(pc[P_BLK:2 * P_BLK], P_BLK)


@nb.njit(nogil=True, **_JIT)
def _evaluate_blocks(params: np.ndarray, pc: np.ndarray, inp: np.ndarray, perc_ac: np.ndarray,
                     dt: float, g: float, base: np.ndarray, top: np.ndarray, r_z: np.ndarray,
                     env_lo: np.ndarray, env_hi: np.ndarray, leg_min: np.ndarray,
                     leg_max: np.ndarray, thr: np.ndarray, sig: np.ndarray, metrics: np.ndarray,
                     b0: int, b1: int, counts: bool) -> None:
    """Blocks ``b0 <= b < b1`` of P candidates: metric sums into ``metrics`` ``(P, N_METRIC)``;
    with ``sig`` of shape ``(P, N, N_OUT)`` every output signal too (``(0, 0, 0)``: none).
    ``leg_min``, ``leg_max`` are the stroke ends squared (:func:`stroke_limits_sq`) [m²].

    The single run is this loop with one candidate and signals, so that the large step body is
    compiled once for every use but the streaming one. It runs without the GIL: the Python
    caller splits the blocks over threads (a numba ``prange`` costs 2 s more compile time).
    """
    n_cand = params.shape[0]
    n_samp = inp.shape[0]
    want_sig = sig.shape[0] > 0
    oto, can = _perc_tuples(pc)
    rz3 = to_fixed_tuple(r_z, 3)
    geo = _geo_tuple(base, top)
    lim = _lim_tuple(env_lo, env_hi, leg_min, leg_max, thr)
    ac0 = to_fixed_tuple(perc_ac[0], 6)
    ws = np.zeros(N_WS * LANES)
    for b in range(b0, b1):
        ws[:] = 0.0
        first = b * LANES
        live = min(LANES, n_cand - first)
        has_tanh = _load_block(ws, params, first, dt)
        _reset_metrics(ws)
        if n_samp > 0:
            _run_block(ws, inp, perc_ac, ac0, oto, can, rz3, geo, lim, dt, g, has_tanh, sig,
                       first, live, want_sig, counts)
        _block_metrics(ws, metrics, first, live)


@nb.njit(**_JIT)
def _run_block(ws: np.ndarray, inp: np.ndarray, perc_ac: np.ndarray, ac0: tuple, oto: tuple,
               can: tuple, rz3: tuple, geo: tuple, lim: tuple, dt: float, g: float,
               has_tanh: bool, sig: np.ndarray, first: int, live: int, want_sig: bool,
               counts: bool) -> None:
    """Every sample of one block (``N >= 1``): the first (``init``), then the rest, with the
    outputs copied into ``sig[first:first+live]`` if ``want_sig``, else without them (and
    without the ``M_N_*`` counts unless ``counts``).

    The sample loop is compiled here with the step inlined (four copies of the lane loop,
    each with constant flags), so that the uniform tuples are broadcast to the lanes once per
    block rather than once per sample.
    """
    _sample(ws, inp, 0, True, True, True, to_fixed_tuple(perc_ac[0], 6), ac0, oto, can, rz3,
            geo, lim, dt, g, has_tanh)
    n_samp = inp.shape[0]
    if want_sig:
        _copy_outputs(ws, sig, first, live, 0)
        for n in range(1, n_samp):
            _sample(ws, inp, n, False, True, True, to_fixed_tuple(perc_ac[n], 6), ac0, oto,
                    can, rz3, geo, lim, dt, g, has_tanh)
            _copy_outputs(ws, sig, first, live, n)
    elif counts:
        for n in range(1, n_samp):
            _sample(ws, inp, n, False, False, True, to_fixed_tuple(perc_ac[n], 6), ac0, oto,
                    can, rz3, geo, lim, dt, g, has_tanh)
    else:
        for n in range(1, n_samp):
            _sample(ws, inp, n, False, False, False, to_fixed_tuple(perc_ac[n], 6), ac0, oto,
                    can, rz3, geo, lim, dt, g, has_tanh)


@nb.njit(forceinline=True, **_JIT)
def _copy_outputs(ws: np.ndarray, sig: np.ndarray, first: int, live: int, n: int) -> None:
    """The ``O_*`` outputs of sample ``n`` of the live lanes into ``sig[first + l, n]``."""
    for l in range(live):
        for j in range(N_OUT):
            sig[first + l, n, j] = _ld(ws, W_OUT + j, l)


@nb.njit(**_JIT)
def _block_metrics(ws: np.ndarray, metrics: np.ndarray, first: int, live: int) -> None:
    """The metric sums of the live lanes into ``metrics[first + l]``; the actuators' min/max
    slots hold squared lengths in the loop (:func:`_leg2`) and get their root here."""
    for l in range(live):
        for j in range(N_METRIC):
            v = _ld(ws, W_M + j, l)
            if M_LEG_MIN <= j < M_LEG_MAX + 6 and v >= 0.0:  # (±inf of an empty run stays)
                v = math.sqrt(v)
            metrics[first + l, j] = v


@nb.njit(**_JIT)
def _perceive_aircraft(pc: np.ndarray, f_pilot: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Aircraft branch: otolith on the specific force at the pilot, canal on the body rates.

    The same filter step as the simulator's (:func:`_perc`), in lane 0 of a small workspace.
    """
    n_samp = f_pilot.shape[0]
    ws = np.zeros(18 * LANES)
    oto, can = _perc_tuples(pc)
    res = np.empty((n_samp, 6))
    for n in range(n_samp):
        if n == 0:
            for j in range(3):
                res[n, j] = _perc(ws, 2 * j, 12 + j, 0, f_pilot[n, j], True, oto)
                res[n, 3 + j] = _perc(ws, 6 + 2 * j, 15 + j, 0, omega[n, j], True, can)
        else:
            for j in range(3):
                res[n, j] = _perc(ws, 2 * j, 12 + j, 0, f_pilot[n, j], False, oto)
                res[n, 3 + j] = _perc(ws, 6 + 2 * j, 15 + j, 0, omega[n, j], False, can)
    return res


# =============================================================================================
# Python entry points
# =============================================================================================
@dataclass(frozen=True)
class Prepared:
    """A record made ready for the loop on one platform: everything that no MTS changes.

    Attributes
    ----------
    inputs : (N, 9) array
        Aircraft specific force at the simulator's rotation centre (Eqn 2) [m/s²], body rates
        [rad/s], body angular accelerations [rad/s²].
    f_pilot : (N, 3) array, m/s²
        Aircraft specific force at the pilot's head (Eqn 3).
    perceived : (N, 6) array
        Aircraft perceived specific force [m/s²] and angular rate [rad/s] (Eqns 6, 7).
    dt : float, s
    r_z, r_p : (3,) arrays, m
        The head from the RC (cab body axes) and from the aircraft's c.g. (body axes).
    """

    inputs: np.ndarray
    f_pilot: np.ndarray
    omega: np.ndarray
    perceived: np.ndarray
    perc_coef: np.ndarray
    dt: float
    g: float
    base: np.ndarray
    top: np.ndarray
    r_z: np.ndarray
    r_p: np.ndarray
    envelope: np.ndarray
    leg_min: np.ndarray
    leg_max: np.ndarray
    leg_neutral: np.ndarray
    thresholds: np.ndarray

    @property
    def n(self) -> int:
        return int(self.inputs.shape[0])

    @cached_property
    def memo(self) -> dict:
        """Values other modules derive from this record alone, kept once computed (e.g. the
        aircraft's perceived sums and ranges that :func:`cuetune.metrics.summarise_sums` needs
        for every batch). The arrays of a ``Prepared`` are not changed after it is made."""
        return {}

    @cached_property
    def _env_out(self) -> tuple[np.ndarray, np.ndarray]:
        return envelope_out_order(self.envelope)

    @property
    def env_lo(self) -> np.ndarray:
        """Envelope minima in the order of ``out[0:18]``."""
        return self._env_out[0]

    @property
    def env_hi(self) -> np.ndarray:
        """Envelope maxima in the order of ``out[0:18]``."""
        return self._env_out[1]

    @cached_property
    def stroke_sq(self) -> tuple[np.ndarray, np.ndarray]:
        """The stroke ends in the loop's squared-length domain [m²] (:func:`stroke_limits_sq`)."""
        return stroke_limits_sq(self.leg_min, self.leg_max)


def prepare(f_cg: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray, dt: float,
            platform: Any, thresholds: np.ndarray, otolith: Any, canal: Any,
            g: float, r_p: np.ndarray) -> Prepared:
    """Transfer the aircraft motion to the rotation centre and the head, perceive it.

    ``platform`` is anything with ``kernel_arrays()`` (see :mod:`cuetune.platform`); ``r_p``
    (3,) [m] is the pilot's head from the aircraft's c.g., body axes. With the head as the
    common point, the RC sits at ``R = r_p - r_z`` from the c.g. (Eqns 2, 3).
    """
    from .frames import transfer_specific_force

    ka = platform.kernel_arrays()
    r_p = np.asarray(r_p, dtype=np.float64).reshape(3)
    f_rc = transfer_specific_force(f_cg, omega, omega_dot, r_p - ka.r_z)
    f_p = transfer_specific_force(f_cg, omega, omega_dot, r_p)
    pc = design_perception(otolith, canal, dt)
    c = np.ascontiguousarray
    inputs = c(np.hstack([f_rc, omega, omega_dot]), dtype=np.float64)
    perceived = _perceive_aircraft(pc, c(f_p), c(omega, dtype=np.float64))
    return Prepared(inputs=inputs, f_pilot=f_p, omega=np.asarray(omega), perceived=perceived,
                    perc_coef=pc, dt=float(dt), g=float(g), base=c(ka.base), top=c(ka.top),
                    r_z=c(ka.r_z), r_p=c(r_p), envelope=c(ka.envelope), leg_min=c(ka.leg_min),
                    leg_max=c(ka.leg_max), leg_neutral=c(ka.leg_neutral),
                    thresholds=c(thresholds, dtype=np.float64))


def check_params(params: np.ndarray) -> np.ndarray:
    """Parameter array as C-contiguous float64, shape ``(P, N_PARAMS)`` or ``(N_PARAMS,)``."""
    arr = np.ascontiguousarray(params, dtype=np.float64)
    if arr.shape[-1] != N_PARAMS:
        raise ValueError(f"parameter vectors must have {N_PARAMS} entries, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("parameter vectors contain NaN or inf")
    return arr


_NO_SIGNALS = np.zeros((0, 0, 0))
#: threads the batch is split over (default: every core; ``CUETUNE_THREADS`` to choose)
THREADS = max(1, int(os.environ.get("CUETUNE_THREADS", os.cpu_count() or 1)))
_POOL: ThreadPoolExecutor | None = None


#: the metric slots that ``evaluate_batch(..., counts=False)`` leaves uncounted (NaN)
COUNT_SLOTS = np.r_[M_N_ENV, M_N_LEG, M_N_THR:M_N_THR + 6]


def _batch(params: np.ndarray, prep: Prepared, sig: np.ndarray, counts: bool = True
           ) -> np.ndarray:
    return _batches(params, [prep], [sig], counts)[0]


def _batches(params: np.ndarray, preps: list[Prepared], sigs: list[np.ndarray],
             counts: bool) -> list[np.ndarray]:
    """The candidates on every record, the blocks of all records split over the threads in
    one go (no barrier between two records); one metric array per record."""
    global _POOL
    n_blk = (params.shape[0] + LANES - 1) // LANES
    out, jobs_args = [], []
    for prep, sig in zip(preps, sigs, strict=True):
        metrics = np.empty((params.shape[0], N_METRIC))
        out.append(metrics)
        jobs_args.append((params, prep.perc_coef, prep.inputs, prep.perceived, prep.dt, prep.g,
                          prep.base, prep.top, prep.r_z, prep.env_lo, prep.env_hi,
                          *prep.stroke_sq, prep.thresholds, sig, metrics))
    n_thr = min(THREADS, n_blk * len(preps))
    if n_thr <= 1:
        for args in jobs_args:
            _evaluate_blocks(*args, 0, n_blk, counts)
        return [_uncounted(m, counts) for m in out]
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=THREADS, thread_name_prefix="cuetune-kernel")
    edges = np.linspace(0, n_blk, min(THREADS, n_blk) + 1).round().astype(int)
    jobs = [_POOL.submit(_evaluate_blocks, *args, int(a), int(b), counts)
            for args in jobs_args for a, b in zip(edges[:-1], edges[1:], strict=True)]
    try:
        for job in jobs:
            job.result()
    except BaseException:
        # interrupted (Ctrl-C) while waiting: drop the blocks not started and let the running
        # ones finish (one slice of the batch) so that no pool thread is busy at exit
        for job in jobs:
            job.cancel()
        wait(jobs)
        raise
    return [_uncounted(m, counts) for m in out]


def _uncounted(metrics: np.ndarray, counts: bool) -> np.ndarray:
    if not counts:
        metrics[:, COUNT_SLOTS] = np.nan  # not counted: NaN, never a plausible zero
    return metrics


def evaluate_batch(params: np.ndarray, prep: Prepared, counts: bool = True) -> np.ndarray:
    """Metric sums of P candidate MTSs on one record: ``(P, N_METRIC)``, parallel over P.

    ``counts=False`` (an optimiser's score: the sums, minima and maxima only) leaves out the
    counts of samples beyond a limit or above a threshold, which the loop then does not
    compute: their slots (:data:`COUNT_SLOTS`, so the ``*_time_beyond_s`` and
    ``time_above_threshold_s`` of :func:`cuetune.metrics.summarise_sums`) are NaN; every
    other slot is the same, bit for bit.
    """
    return _batch(check_params(np.atleast_2d(params)), prep, _NO_SIGNALS, counts)


def evaluate_records(params: np.ndarray, preps: list[Prepared], counts: bool = True
                     ) -> list[np.ndarray]:
    """:func:`evaluate_batch` of the same candidates on several records in one call: the
    blocks of every record share the threads without a barrier between records. Returns one
    ``(P, N_METRIC)`` array per record, equal to :func:`evaluate_batch`'s bit for bit."""
    return _batches(check_params(np.atleast_2d(params)), list(preps),
                    [_NO_SIGNALS] * len(preps), counts)


def run(params: np.ndarray, prep: Prepared) -> tuple[np.ndarray, np.ndarray]:
    """Metric sums ``(N_METRIC,)`` and all output signals ``(N, N_OUT)`` of one MTS, one pass."""
    p = check_params(np.atleast_2d(params))
    if p.shape[0] != 1:
        raise ValueError("run() takes one parameter vector")
    sig = np.empty((1, prep.n, N_OUT))
    return _batch(p, prep, sig)[0], sig[0]


def run_single(params: np.ndarray, prep: Prepared) -> np.ndarray:
    """Every output signal of one MTS on one record: ``(N, N_OUT)`` (see ``O_*`` slots)."""
    return run(params, prep)[1]


@nb.njit(**_JIT)
def _stream_step(ws: np.ndarray, pc: np.ndarray, inp: np.ndarray, init: bool, dt: float,
                 g: float, base: np.ndarray, top: np.ndarray, r_z: np.ndarray,
                 has_tanh: bool, out: np.ndarray) -> None:
    """One sample of the block in ``ws`` (all lanes carry the same MTS); lane 0 into ``out``."""
    oto, can = _perc_tuples(pc)
    # the metric sums in ws are not used here: zero signals and infinite limits
    zero6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    lim = _lim_tuple(np.full(18, -np.inf), np.full(18, np.inf), np.full(6, -np.inf),
                     np.full(6, np.inf), np.full(6, np.inf))
    _step(ws, inp, 0, init, zero6, zero6, oto, can, to_fixed_tuple(r_z, 3),
          _geo_tuple(base, top), lim, dt, g, has_tanh)
    for j in range(N_OUT):
        out[j] = _ld(ws, W_OUT + j, 0)


class Streamer:
    """The CWA and platform driven one sample at a time (e.g. from a real-time loop).

    ``step(f_rc, omega, omega_dot)`` takes the aircraft specific force at the rotation centre
    [m/s²], body rates [rad/s] and angular accelerations [rad/s²] of one sample and returns the
    ``N_OUT`` outputs (see the ``O_*`` slots). The first call starts every filter in the steady
    state of that sample, as the batch and single runs do.
    """

    def __init__(self, params: np.ndarray, prep: Prepared) -> None:
        self._ws = np.zeros(N_WS * LANES)
        self._has_tanh = bool(_load_block(self._ws, np.atleast_2d(check_params(params)),
                                          0, prep.dt))
        self._prep = prep
        self._inp = np.zeros((1, N_IN))
        self._first = True

    def step(self, f_rc: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray) -> np.ndarray:
        """Advance one sample and return its outputs ``(N_OUT,)``."""
        self._inp[0, 0:3] = f_rc
        self._inp[0, 3:6] = omega
        self._inp[0, 6:9] = omega_dot
        out = np.empty(N_OUT)
        p = self._prep
        _stream_step(self._ws, p.perc_coef, self._inp, self._first, p.dt, p.g, p.base, p.top,
                     p.r_z, self._has_tanh, out)
        self._first = False
        return out
