"""The compiled per-step pieces of the MPC family: QP vectors, stroke Jacobian, clamp, update.

Everything a step does except the QP solve itself (a C solver called from Python) runs here,
compiled with numba, on preallocated arrays. Frames and units as in DESIGN.md §2: inertial NED
at the rotation centre (RC) in the neutral pose, heave positive down, Euler angles 3-2-1, SI.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def rotation(e: np.ndarray, out: np.ndarray) -> None:
    """``L_IB`` (body to inertial, 3-2-1) of Euler angles ``e = (φ, θ, ψ)`` into ``out`` (3, 3)."""
    sf, cf = math.sin(e[0]), math.cos(e[0])
    st, ct = math.sin(e[1]), math.cos(e[1])
    sp, cp = math.sin(e[2]), math.cos(e[2])
    out[0, 0] = ct * cp
    out[0, 1] = sf * st * cp - cf * sp
    out[0, 2] = cf * st * cp + sf * sp
    out[1, 0] = ct * sp
    out[1, 1] = sf * st * sp + cf * cp
    out[1, 2] = cf * st * sp - sf * cp
    out[2, 0] = -st
    out[2, 1] = sf * ct
    out[2, 2] = cf * ct


@nb.njit(**_JIT)
def transfer(f: np.ndarray, w: np.ndarray, wd: np.ndarray, r: np.ndarray, out: np.ndarray
             ) -> None:
    """``out = f + ω̇ × r + ω × (ω × r)`` (Eqns 2, 3, 5), 3-vectors."""
    cx = w[1] * r[2] - w[2] * r[1]
    cy = w[2] * r[0] - w[0] * r[2]
    cz = w[0] * r[1] - w[1] * r[0]
    out[0] = f[0] + (wd[1] * r[2] - wd[2] * r[1]) + (w[1] * cz - w[2] * cy)
    out[1] = f[1] + (wd[2] * r[0] - wd[0] * r[2]) + (w[2] * cx - w[0] * cz)
    out[2] = f[2] + (wd[0] * r[1] - wd[1] * r[0]) + (w[0] * cy - w[1] * cx)


@nb.njit(**_JIT)
def sim_stimulus(pose: np.ndarray, rate: np.ndarray, acc: np.ndarray, r_z: np.ndarray,
                 g: float, out: np.ndarray) -> None:
    """Simulator stimulus at the head, exact (Eqns 4, 5): ``f_s,P`` [m/s², body] then ``ω_s``.

    The formulas of :func:`cuetune.ocp.chain.head_stimulus` for one sample.
    """
    rot = np.empty((3, 3))
    rotation(pose[3:6], rot)
    f = np.empty(3)
    for i in range(3):  # f_s = L_SI (a_I - g_I), L_SI = L_IB^T
        f[i] = rot[0, i] * acc[0] + rot[1, i] * acc[1] + rot[2, i] * (acc[2] - g)
    sf, cf = math.sin(pose[3]), math.cos(pose[3])
    st, ct = math.sin(pose[4]), math.cos(pose[4])
    fd, td, pd = rate[3], rate[4], rate[5]
    fdd, tdd, pdd = acc[3], acc[4], acc[5]
    w = np.empty(3)
    w[0] = fd - pd * st
    w[1] = td * cf + pd * sf * ct
    w[2] = -td * sf + pd * cf * ct
    wd = np.empty(3)
    wd[0] = fdd - pdd * st - pd * td * ct
    wd[1] = tdd * cf - td * fd * sf + pdd * sf * ct + pd * fd * cf * ct - pd * td * sf * st
    wd[2] = -tdd * sf - td * fd * cf + pdd * cf * ct - pd * fd * sf * ct - pd * td * cf * st
    fp = np.empty(3)
    transfer(f, w, wd, r_z, fp)
    out[0:3] = fp
    out[3:6] = w


@nb.njit(**_JIT)
def legs_and_jacobian(pose: np.ndarray, base: np.ndarray, top: np.ndarray, legs: np.ndarray,
                      jac: np.ndarray) -> None:
    """Leg lengths ``|t + L_IB p_i - b_i|`` [m] and their Jacobian ``∂l/∂pose`` (6, 6).

    Translational columns: the unit leg vector; rotational: central differences of ``L_IB``
    (step 1e-6 rad: truncation ~1e-12, far below the stroke margin).
    """
    rot = np.empty((3, 3))
    rp = np.empty((3, 3))
    rm = np.empty((3, 3))
    rotation(pose[3:6], rot)
    h = 1e-6
    e = pose[3:6].copy()
    for i in range(6):
        d = np.empty(3)
        for r in range(3):
            d[r] = (pose[r] + rot[r, 0] * top[i, 0] + rot[r, 1] * top[i, 1]
                    + rot[r, 2] * top[i, 2] - base[i, r])
        ln = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        legs[i] = ln
        for r in range(3):
            jac[i, r] = d[r] / ln
    for j in range(3):
        e[j] += h
        rotation(e, rp)
        e[j] -= 2 * h
        rotation(e, rm)
        e[j] += h
        for i in range(6):
            s = 0.0
            for r in range(3):
                dr = ((rp[r, 0] - rm[r, 0]) * top[i, 0] + (rp[r, 1] - rm[r, 1]) * top[i, 1]
                      + (rp[r, 2] - rm[r, 2]) * top[i, 2]) / (2 * h)
                s += jac[i, r] * dr
            jac[i, 3 + j] = s


@nb.njit(**_JIT)
def qp_vectors(x: np.ndarray, q0: np.ndarray, g_x: np.ndarray, g_u: np.ndarray,
               env_lo: np.ndarray, env_hi: np.ndarray, leg_lo: np.ndarray,
               leg_hi: np.ndarray, base: np.ndarray, top: np.ndarray, n_u: int,
               relin: bool, a_mat: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               jac: np.ndarray) -> None:
    """Constraint rows and bounds of one step (the cost vector ``q0`` comes from the caller).

    Layout: ``lo``/``hi`` hold the ``n_u`` input bounds (left as set up) then, per constraint
    point, 12 envelope rows (pose 6, rate 6: ``g_u U ∈ [env - g_x x]``) and, after all of
    them, 6 stroke rows per point: the leg lengths linearised about the current pose ``p̂``,
    ``l(p̂) + J (p - p̂) ∈ [leg_lo, leg_hi]``. With ``relin`` the Jacobian ``jac`` is recomputed
    and the stroke rows of ``a_mat`` rewritten; else the last ones are kept (their bounds
    still use the current legs and predictions).
    """
    n_pts = g_x.shape[0] // 12
    pose = x[0:6]
    legs = np.empty(6)
    jtmp = np.empty((6, 6))
    legs_and_jacobian(pose, base, top, legs, jtmp)
    if relin:
        jac[:, :] = jtmp
    gx = g_x @ x
    for k in range(n_pts):
        for r in range(12):
            row = 12 * k + r
            lo[n_u + row] = env_lo[r] - gx[row]
            hi[n_u + row] = env_hi[r] - gx[row]
    s0 = n_pts * 12
    for k in range(n_pts):
        for i in range(6):
            off = 0.0  # J (P_k x - p̂) (prediction of the pose from the free response)
            for j in range(6):
                off += jac[i, j] * (gx[12 * k + j] - pose[j])
            row = s0 + 6 * k + i
            lo[n_u + row] = leg_lo[i] - legs[i] - off
            hi[n_u + row] = leg_hi[i] - legs[i] - off
            if relin:
                for c in range(n_u):
                    s = 0.0
                    for j in range(6):
                        s += jac[i, j] * g_u[12 * k + j, c]
                    a_mat[row, c] = s


@nb.njit(**_JIT)
def brake_stop(p: float, v: float, a_brk_pos: float, a_brk_neg: float, dt: float) -> float:
    """Where a DOF at ``p`` moving at ``v`` stops when braked at its limit: ``p + v|v|/2a``
    plus one step's travel (a bound of the discrete stopping distance)."""
    if v > 0:
        return p + v * v / (2.0 * a_brk_pos) + v * dt
    return p - v * v / (2.0 * a_brk_neg) + v * dt


@nb.njit(**_JIT)
def clamp(x: np.ndarray, u: np.ndarray, dt: float, env: np.ndarray, base: np.ndarray,
          top: np.ndarray, leg_min: np.ndarray, leg_max: np.ndarray, stroke_tol: float,
          out: np.ndarray) -> int:
    """The safety clamp after the solver: ``out`` = ``u`` when the next state is inside.

    Per DOF: acceleration in its limits; next rate in its limits; next pose, and the pose where
    it stops braked at its acceleration limit (:func:`brake_stop`), inside its displacement
    limits (the largest admissible acceleration, by bisection). Then the stroke (the true
    inverse kinematics): if a leg of the next pose is within ``tol`` of a stroke end, the
    command is blended towards braking every DOF (``-v/dt`` within its acceleration limits),
    the largest blend whose next pose is inside (bisection). The stroke's own braking is the
    QP's business (its linearised stroke rows over the horizon); this only stops a leg at the
    end of its stroke when the linearisation errs.

    Returns
    -------
    int
        0: ``u`` kept; 1: some DOF limited for the envelope; 2: blended for the stroke.
    """
    flag = 0
    for j in range(6):
        p, v = x[j], x[6 + j]
        plo, phi = env[j, 0, 0], env[j, 0, 1]
        vlo, vhi = env[j, 1, 0], env[j, 1, 1]
        alo, ahi = env[j, 2, 0], env[j, 2, 1]
        a_min = max(alo, (vlo - v) / dt)
        a_max = min(ahi, (vhi - v) / dt)
        if a_min > a_max:  # rate outside its limit: brake
            a_min = a_max = alo if v > vhi else ahi
        a = min(max(u[j], a_min), a_max)
        for side in range(2):
            v1 = v + a * dt
            p1 = p + v * dt + 0.5 * a * dt * dt
            st = brake_stop(p1, v1, -alo, ahi, dt)
            ok = (st <= phi and p1 <= phi) if side == 0 else (st >= plo and p1 >= plo)
            if not ok:
                # bisect the largest (side 0) / smallest (side 1) acceleration that stops inside
                if side == 0:
                    lo_a, hi_a = a_min, a
                else:
                    lo_a, hi_a = a, a_max
                for _ in range(40):
                    m = 0.5 * (lo_a + hi_a)
                    v1 = v + m * dt
                    p1 = p + v * dt + 0.5 * m * dt * dt
                    st = brake_stop(p1, v1, -alo, ahi, dt)
                    inside = (st <= phi and p1 <= phi) if side == 0 else (st >= plo
                                                                          and p1 >= plo)
                    if side == 0:
                        lo_a, hi_a = (m, hi_a) if inside else (lo_a, m)
                    else:
                        lo_a, hi_a = (lo_a, m) if inside else (m, hi_a)
                a = lo_a if side == 0 else hi_a
        if abs(a - u[j]) > 1e-9 * (1.0 + abs(u[j])):
            flag = 1
        out[j] = a
    # stroke: the next pose inside, else the largest blend towards braking that is
    if _outside(x, out, 1.0, out, dt, base, top, leg_min, leg_max, stroke_tol):
        brk = np.empty(6)
        for j in range(6):
            brk[j] = min(max(-x[6 + j] / dt, env[j, 2, 0]), env[j, 2, 1])
        lo_l, hi_l = 0.0, 1.0
        for _ in range(30):
            m = 0.5 * (lo_l + hi_l)
            if _outside(x, out, m, brk, dt, base, top, leg_min, leg_max, stroke_tol):
                hi_l = m
            else:
                lo_l = m
        for j in range(6):
            out[j] = brk[j] + lo_l * (out[j] - brk[j])
        flag = 2
    return flag


@nb.njit(**_JIT)
def _outside(x: np.ndarray, u: np.ndarray, lam: float, brk: np.ndarray, dt: float,
             base: np.ndarray, top: np.ndarray, leg_min: np.ndarray, leg_max: np.ndarray,
             tol: float) -> bool:
    """Whether the next pose under ``brk + lam (u - brk)`` has a leg within ``tol`` of (or
    beyond) a stroke end."""
    p1 = np.empty(6)
    for j in range(6):
        a = brk[j] + lam * (u[j] - brk[j])
        p1[j] = x[j] + x[6 + j] * dt + 0.5 * a * dt * dt
    legs = np.empty(6)
    jac = np.empty((6, 6))
    legs_and_jacobian(p1, base, top, legs, jac)
    for i in range(6):
        if legs[i] < leg_min[i] + tol or legs[i] > leg_max[i] - tol:
            return True
    return False


@nb.njit(**_JIT)
def advance(x: np.ndarray, z: np.ndarray, u: np.ndarray, w: np.ndarray, pa: np.ndarray,
            pb: np.ndarray, r_z: np.ndarray, g: float, dt: float, out: np.ndarray) -> None:
    """Write this sample's ``pose, rate, accel`` (18) into ``out`` and step the states.

    ``x``: platform pose, rate and the simulator's perception states, stepped with the exact
    stimulus of this sample (:func:`sim_stimulus`, deviation from level at rest); ``z``: the
    aircraft's perception states, stepped with its stimulus deviation ``w``. ``pa`` (12, 12),
    ``pb`` (12, 6): the discrete perception filters.
    """
    out[0:6] = x[0:6]
    out[6:12] = x[6:12]
    out[12:18] = u
    s = np.empty(6)
    sim_stimulus(x[0:6], x[6:12], u, r_z, g, s)
    s[2] += g
    xo = pa @ x[12:24] + pb @ s
    zn = pa @ z + pb @ w
    for j in range(6):
        x[j] = x[j] + x[6 + j] * dt + 0.5 * u[j] * dt * dt
        x[6 + j] = x[6 + j] + u[j] * dt
    x[12:24] = xo
    z[:] = zn


@nb.njit(**_JIT)
def aircraft_stimulus(f_rc: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray,
                      r_z: np.ndarray, g: float, out: np.ndarray) -> None:
    """The aircraft's stimulus at the pilot's head as a deviation from level flight: specific
    force moved from the RC by ``r_z`` (Eqn 3 from the RC), plus ``(0, 0, g)``, then ω."""
    f = np.empty(3)
    transfer(f_rc, omega, omega_dot, r_z, f)
    out[0] = f[0]
    out[1] = f[1]
    out[2] = f[2] + g
    out[3:6] = omega


@nb.njit(**_JIT)
def weighted_product(a: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``aᵀ diag(w) b`` by plain loops (built once per controller; the loops keep a shared
    machine's threaded BLAS, slow on these small products under load, out of it)."""
    n, p = a.shape
    q = b.shape[1]
    out = np.zeros((p, q))
    for r in range(n):
        wr = w[r]
        if wr == 0.0:
            continue
        for i in range(p):
            ai = a[r, i] * wr
            if ai != 0.0:
                for j in range(q):
                    out[i, j] += ai * b[r, j]
    return out


@nb.njit(**_JIT)
def cost_vector(f_x: np.ndarray, x: np.ndarray, f_z: np.ndarray, z: np.ndarray,
                f_w: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """``out = F_x x − F_z z − F_w w``: the QP's cost vector under a hold or decay prediction
    (``F_w`` may stand for the stacked future ``G`` and ``w`` for its deviations, ``F_z`` then
    empty)."""
    for i in range(out.size):
        s = 0.0
        for j in range(x.size):
            s += f_x[i, j] * x[j]
        for j in range(z.size):
            s -= f_z[i, j] * z[j]
        for j in range(w.size):
            s -= f_w[i, j] * w[j]
        out[i] = s


@nb.njit(**_JIT)
def predictor_features(w: np.ndarray, gains: np.ndarray, first: bool, h: np.ndarray) -> None:
    """The fitted predictor's features in ``h`` (feature-major: ``w``, then each low-pass
    ``s⁺ = α s + (1 − α) w``, started at ``w`` on the first sample;
    :mod:`cuetune.mda.mpc_predict`). With no gains ``h`` is ``w`` (hold, decay)."""
    h[0:6] = w
    for i in range(gains.size):
        a = gains[i]
        for j in range(6):
            o = 6 * (i + 1) + j
            h[o] = w[j] if first else a * h[o] + (1.0 - a) * w[j]
