"""Linear pieces shared by the families: state space of a transfer function, the algebraic
Riccati equation with its residual, the Tustin discretisation and the compiled LTI loop.

The loop is the kernel's discretisation (:mod:`cuetune.kernel`): bilinear (Tustin) for the
record's own step, ``x[k+1] = Ad x[k] + Bd (u[k] + u[k+1])`` with ``h = dt/2``,
``Ad = (I - hA)⁻¹ (I + hA)``, ``Bd = (I - hA)⁻¹ h B``, started in the steady state of the first
input sample; outputs ``y[k] = C x[k] + D u[k]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.linalg import solve_continuous_are
from scipy.signal import tf2ss

from ..perception import TransferFunction

_JIT = dict(cache=True, error_model="numpy", boundscheck=False)


def tf_state_space(tf: TransferFunction) -> tuple[np.ndarray, ...]:
    """``(A, B, C, D)`` of a SISO transfer function (controllable canonical form).

    A pure gain gives ``A`` of shape ``(0, 0)``.
    """
    num = np.trim_zeros(np.asarray(tf.num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den, dtype=float), "f")
    if den.size == 1:  # a pure gain (tf2ss would add a spurious state at s = 0)
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[-1] /
                                                                                den[0]]])
    a, b, c, d = tf2ss(num, den)
    return (np.atleast_2d(a).astype(float).reshape(a.shape[0], a.shape[0]),
            np.asarray(b, dtype=float).reshape(a.shape[0], 1),
            np.asarray(c, dtype=float).reshape(1, a.shape[0]),
            np.asarray(d, dtype=float).reshape(1, 1))


@dataclass(frozen=True)
class LQSolution:
    """The stabilising solution of ``A'P + PA - (PB + N) R⁻¹ (B'P + N') + Q = 0``.

    Attributes
    ----------
    P : (n, n) array
        Symmetric, positive semi-definite.
    K : (m, n) array
        Optimal gain, ``u = -K x``, ``K = R⁻¹ (B'P + N')``.
    residual : float
        ``max |ARE(P)|`` relative to ``max(1, max |Q|, max |P|)`` [-].
    """

    P: np.ndarray
    K: np.ndarray
    residual: float


def are_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, N: np.ndarray,
                 P: np.ndarray) -> np.ndarray:
    """The left-hand side of the algebraic Riccati equation with cross term at ``P``."""
    M = P @ B + N
    return A.T @ P + P @ A - M @ np.linalg.solve(R, M.T) + Q


def solve_lq(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
             N: np.ndarray | None = None) -> LQSolution:
    """Infinite-horizon LQ regulator by :func:`scipy.linalg.solve_continuous_are`.

    Cost ``∫ x'Qx + 2x'Nu + u'Ru dt``. One Newton-Kleinman refinement step follows the Schur
    solution (it brings the residual of a stiff problem, time constants from 0.016 s to 80 s,
    to round-off).
    """
    N = np.zeros((A.shape[0], B.shape[1])) if N is None else N
    P = solve_continuous_are(A, B, Q, R, s=N)
    P = 0.5 * (P + P.T)
    # Newton-Kleinman: solve the Lyapunov equation of the closed loop for the next P
    from scipy.linalg import solve_continuous_lyapunov

    K = np.linalg.solve(R, B.T @ P + N.T)
    Acl = A - B @ K
    rhs = -(Q - N @ K - K.T @ N.T + K.T @ R @ K)
    P2 = solve_continuous_lyapunov(Acl.T, rhs)
    P2 = 0.5 * (P2 + P2.T)
    r1 = np.max(np.abs(are_residual(A, B, Q, R, N, P)))
    r2 = np.max(np.abs(are_residual(A, B, Q, R, N, P2)))
    if np.all(np.isfinite(P2)) and r2 < r1:
        P = P2
    K = np.linalg.solve(R, B.T @ P + N.T)
    scale = max(1.0, float(np.max(np.abs(Q))), float(np.max(np.abs(P))))
    res = float(np.max(np.abs(are_residual(A, B, Q, R, N, P)))) / scale
    return LQSolution(P=P, K=K, residual=res)


def tustin(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``Ad = (I - hA)⁻¹ (I + hA)``, ``Bd = (I - hA)⁻¹ h B`` with ``h = dt/2`` (the kernel's
    form: ``x[k+1] = Ad x[k] + Bd (u[k] + u[k+1])``)."""
    h = 0.5 * dt
    n = A.shape[0]
    M = np.eye(n) - h * A
    return np.linalg.solve(M, np.eye(n) + h * A), np.linalg.solve(M, h * B)


@nb.njit(**_JIT)
def _run_lti(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, D: np.ndarray, u: np.ndarray,
             x0: np.ndarray) -> np.ndarray:
    """Outputs ``(N, n_out)`` of the discrete system from state ``x0`` (the compiled loop)."""
    n_samp, n_in = u.shape
    nx = x0.shape[0]
    n_out = C.shape[0]
    x = x0.copy()
    xn = np.empty(nx)
    out = np.empty((n_samp, n_out))
    for k in range(n_samp):
        for i in range(n_out):
            acc = 0.0
            for j in range(nx):
                acc += C[i, j] * x[j]
            for j in range(n_in):
                acc += D[i, j] * u[k, j]
            out[k, i] = acc
        if k + 1 < n_samp:
            for i in range(nx):
                acc = 0.0
                for j in range(nx):
                    acc += Ad[i, j] * x[j]
                for j in range(n_in):
                    acc += Bd[i, j] * (u[k, j] + u[k + 1, j])
                xn[i] = acc
            x[:] = xn
    return out


def simulate(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, u: np.ndarray,
             dt: float) -> np.ndarray:
    """Tustin-discretised response of ``(A, B, C, D)`` to ``u`` ``(N, n_in)``, started in the
    steady state of ``u[0]`` (``A`` must be invertible: a stable system)."""
    Ad, Bd = tustin(A, B, dt)
    u = np.ascontiguousarray(u, dtype=np.float64)
    x0 = -np.linalg.solve(A, B @ u[0]) if A.shape[0] else np.zeros(0)
    return _run_lti(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd),
                    np.ascontiguousarray(C, dtype=np.float64),
                    np.ascontiguousarray(D, dtype=np.float64), u, x0)
