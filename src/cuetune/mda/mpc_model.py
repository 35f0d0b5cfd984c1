"""The prediction model of the model predictive cueing (MPC) family, built once per record.

Everything here is linear, discrete at the record's interval ``dt`` and built with numpy/scipy
before the first step; :mod:`cuetune.mda.mpc` only updates vectors per step.

Model (deviations from the cab level at rest; SI; axes surge, sway, heave, roll, pitch, yaw)
-----------------------------------------------------------------------------------------
* Platform: one double integrator per DOF, the acceleration ``u`` (6) held over each interval
  (exact zero-order hold): ``p⁺ = p + v dt + u dt²/2``, ``v⁺ = v + u dt``; translation of the
  rotation centre in the inertial frame [m], rotation as the Euler angles (3-2-1) [rad].
* Stimulus at the pilot's head, linearised about the neutral pose (Eqns 4, 5 at small angles):
  ``f = a + g (θ, -φ, 0) + β̈ × r_z`` (deviation from ``(0, 0, -g)``: the gravity component of
  pitch and roll is the tilt coordination) and ``ω = β̇``.
* Perception: the otolith on each specific-force axis and the canal on each rate axis (Eqns 6,
  7, :mod:`cuetune.perception`), discretised with the bilinear (Tustin) transform, the same
  discrete transfer functions as the kernel's (:func:`cuetune.kernel.design_perception`):
  ``x⁺ = A x + B s``, ``y = C x + D s`` per axis.
* Aircraft: the same perception filters on the aircraft's stimulus at the head, predicted over
  the horizon as ``w_j = ρ^j w_0`` (``ρ = 1``: hold the current input; ``ρ = exp(-dt/τ)``:
  exponential decay towards level, unaccelerated flight), or given sample by sample (a perfect
  prediction, offline only).

Condensed form with move blocking: the inputs of the horizon's ``N`` samples are constant over
blocks (``blocks``, lengths summing to ``N``), so the decision vector is ``U`` (``6 × n_blocks``,
block-major). Every stacked output is ``Φ x₀ + Γ U`` (+ the aircraft part).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete, tf2ss

from ..perception import TransferFunction

#: simulator state: platform pose (6), rate (6), otolith states (3 x 2), canal states (3 x 2)
NX = 24
#: aircraft perception state: otolith (3 x 2), canal (3 x 2)
NZ = 12
X_POS, X_VEL, X_OTO, X_CAN = 0, 6, 12, 18


def block_lengths(n_samples: int, n_blocks: int) -> np.ndarray:
    """Move-blocking lengths: ``n_blocks`` integer blocks growing geometrically, summing to
    ``n_samples``, the first one sample long (the input sent now is decided alone)."""
    if n_blocks < 1 or n_samples < n_blocks:
        raise ValueError(f"need 1 <= n_blocks ({n_blocks}) <= horizon samples ({n_samples})")
    if n_blocks == 1:
        return np.array([n_samples])
    # ratio r with sum_{b<n} r^b = n_samples (bisection; r = 1 gives n_blocks)
    lo, hi = 1.0, 2.0
    while (hi ** n_blocks - 1) / (hi - 1) < n_samples:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        s = n_blocks if mid == 1.0 else (mid ** n_blocks - 1) / (mid - 1)
        lo, hi = (mid, hi) if s < n_samples else (lo, mid)
    raw = lo ** np.arange(n_blocks)
    edges = np.round(np.cumsum(raw) / raw.sum() * n_samples).astype(int)
    edges = np.maximum(edges, np.arange(1, n_blocks + 1))  # every block at least one sample
    for b in range(1, n_blocks):
        edges[b] = max(edges[b], edges[b - 1] + 1)
    edges[-1] = n_samples
    return np.diff(np.concatenate([[0], edges]))


def discrete_filter(tf: TransferFunction, dt: float) -> tuple[np.ndarray, ...]:
    """Tustin discretisation ``(A, B, C, D)`` of a 2nd-order vestibular model, 2 states."""
    a, b, c, d = tf2ss(np.asarray(tf.num, float), np.asarray(tf.den, float))
    ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), dt, method="bilinear")
    return ad, bd[:, 0], cd[0], float(dd[0, 0])


@dataclass(frozen=True)
class Perception:
    """Both vestibular filters on three axes as one block-diagonal discrete system.

    ``A`` (12, 12), ``B`` (12, 6), ``C`` (6, 12), ``D`` (6, 6): stimulus ``s`` (6: specific
    force [m/s²] then rates [rad/s]) to perceived ``y`` (6), states otolith x, y, z then canal.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def steady_state(self, s: np.ndarray) -> np.ndarray:
        """The state at rest under a constant stimulus ``s`` (the kernel's start)."""
        return np.linalg.solve(np.eye(NZ) - self.A, self.B @ s)


def perception_model(otolith: TransferFunction, canal: TransferFunction, dt: float
                     ) -> Perception:
    """:class:`Perception` of the two models at interval ``dt`` [s]."""
    a = np.zeros((NZ, NZ))
    b = np.zeros((NZ, 6))
    c = np.zeros((6, NZ))
    d = np.zeros((6, 6))
    for j in range(6):
        ad, bd, cd, dd = discrete_filter(otolith if j < 3 else canal, dt)
        s = slice(2 * j, 2 * j + 2)
        a[s, s], b[s, j], c[j, s], d[j, j] = ad, bd, cd, dd
    return Perception(a, b, c, d)


def cross_matrix(r: np.ndarray) -> np.ndarray:
    """``[r×]`` such that ``[r×] v = r × v``."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def simulator_model(perc: Perception, dt: float, g: float, r_z: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
    """The simulator's discrete model ``x⁺ = A x + B u``, perceived ``y = C x + D u``, and the
    linear stimulus ``s = Cs x + Ds u`` (see the module docstring).

    Returns
    -------
    A (24, 24), B (24, 6), C (6, 24), D (6, 6), Cs (6, 24), Ds (6, 6)
    """
    cs = np.zeros((6, NX))
    ds = np.zeros((6, 6))
    ds[0:3, 0:3] = np.eye(3)                       # translational acceleration
    cs[0, X_POS + 4] = g                           # f_x += g θ
    cs[1, X_POS + 3] = -g                          # f_y -= g φ
    ds[0:3, 3:6] = -cross_matrix(np.asarray(r_z, float))  # β̈ × r_z = -[r_z×] β̈
    cs[3:6, X_VEL + 3:X_VEL + 6] = np.eye(3)       # ω = β̇
    a = np.zeros((NX, NX))
    b = np.zeros((NX, 6))
    a[0:6, 0:6] = np.eye(6)
    a[0:6, 6:12] = dt * np.eye(6)
    a[6:12, 6:12] = np.eye(6)
    b[0:6] = 0.5 * dt * dt * np.eye(6)
    b[6:12] = dt * np.eye(6)
    a[12:24] = perc.B @ cs
    a[12:24, 12:24] += perc.A
    b[12:24] = perc.B @ ds
    c = perc.D @ cs
    c[:, 12:24] += perc.C
    d = perc.D @ ds
    return a, b, c, d, cs, ds


@dataclass(frozen=True)
class Condensed:
    """Stacked predictions over the horizon as affine maps of ``x₀`` and ``U``.

    Attributes
    ----------
    blocks : (nb,) int
        Move-blocking lengths [samples].
    y_x, y_u : (N·6, 24), (N·6, 6nb)
        Simulator perceived signals at samples ``0..N-1`` (sample-major).
    m_x, m_u : (N·12, 24), (N·12, 6nb)
        Platform pose and rate at samples ``0..N-1`` (sample-major: pose 6 then rate 6).
    g_x, g_u : (K·12, 24), (K·12, 6nb)
        Pose and rate at the constraint samples ``points`` (K of them, each ≥ 1).
    points : (K,) int
        The constraint samples: 1, 2, 3 and every block end.
    u_rows : (N, 6nb)-shaped selection is implicit: block ``b`` covers its samples.
    """

    blocks: np.ndarray
    y_x: np.ndarray
    y_u: np.ndarray
    m_x: np.ndarray
    m_u: np.ndarray
    g_x: np.ndarray
    g_u: np.ndarray
    points: np.ndarray


def condense(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
             blocks: np.ndarray) -> Condensed:
    """Stack the model over the blocked horizon (see :class:`Condensed`)."""
    n = int(np.sum(blocks))
    nb_ = len(blocks)
    nu = 6 * nb_
    block_of = np.repeat(np.arange(nb_), blocks)
    ends = np.cumsum(blocks)
    points = np.unique(np.concatenate([[1, 2, 3], ends]))
    points = points[(points >= 1) & (points <= n)]
    y_x = np.empty((n * 6, NX))
    y_u = np.zeros((n * 6, nu))
    m_x = np.empty((n * 12, NX))
    m_u = np.zeros((n * 12, nu))
    g_x = np.empty((len(points) * 12, NX))
    g_u = np.zeros((len(points) * 12, nu))
    px = np.eye(NX)
    pu = np.zeros((NX, nu))
    gi = 0
    for k in range(n + 1):
        if k < n:
            sel = np.zeros((6, nu))
            sel[:, 6 * block_of[k]:6 * block_of[k] + 6] = np.eye(6)
            y_x[6 * k:6 * k + 6] = c @ px
            y_u[6 * k:6 * k + 6] = c @ pu + d @ sel
            m_x[12 * k:12 * k + 12] = px[0:12]
            m_u[12 * k:12 * k + 12] = pu[0:12]
        if gi < len(points) and k == points[gi]:
            g_x[12 * gi:12 * gi + 12] = px[0:12]
            g_u[12 * gi:12 * gi + 12] = pu[0:12]
            gi += 1
        if k < n:
            px, pu = a @ px, a @ pu + b @ sel
    return Condensed(np.asarray(blocks), y_x, y_u, m_x, m_u, g_x, g_u, points)


def aircraft_prediction(perc: Perception, n: int, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """Stacked aircraft perceived signals ``Ψ_z z₀ + Ψ_w w₀`` over ``n`` samples when the
    stimulus is ``w_j = ρ^j w₀`` (``ρ = 1``: held).

    Returns
    -------
    psi_z (n·6, 12), psi_w (n·6, 6)
    """
    psi_z = np.empty((n * 6, NZ))
    psi_w = np.empty((n * 6, 6))
    pz = np.eye(NZ)
    pw = np.zeros((NZ, 6))
    for k in range(n):
        scale = rho ** k
        psi_z[6 * k:6 * k + 6] = perc.C @ pz
        psi_w[6 * k:6 * k + 6] = perc.C @ pw + perc.D * scale
        pz, pw = perc.A @ pz, perc.A @ pw + perc.B * scale
    return psi_z, psi_w


def stimulus_response(perc: Perception, p: np.ndarray) -> np.ndarray:
    """The aircraft's perceived deviations over the horizon caused by each column of a
    stacked stimulus ``p`` (``(n·6, m)``, sample-major), from a zero filter state: the map
    ``Ψ_W P`` of a linear prediction ``Ŵ = P h`` (the state's part is ``Ψ_z z₀`` of
    :func:`aircraft_prediction`).

    Returns
    -------
    (n·6, m) array
    """
    n = p.shape[0] // 6
    out = np.empty_like(p, dtype=float)
    pz = np.zeros((NZ, p.shape[1]))
    for k in range(n):
        wk = p[6 * k:6 * k + 6]
        out[6 * k:6 * k + 6] = perc.C @ pz + perc.D @ wk
        pz = perc.A @ pz + perc.B @ wk
    return out
