"""The achievable optimum's optimal-control problem as data: variables, objective, constraints.

:func:`assemble` linearises the simulator kinematics and the hexapod IK about a reference
trajectory (a start trajectory plus a spline correction, see :mod:`cuetune.ocp.core`) and
returns a :class:`ConicProblem`, a second-order-cone program in the standard
form ``min qᵀx  s.t.  b - A x ∈ K`` (``K`` a product of zero, non-negative and second-order
cones); :mod:`cuetune.ocp.solve` hands it to a solver. Nothing here calls a solver.

Variables (``ConicProblem.layout``)
-----------------------------------
``coef``
    The free parameters of the cubic B-spline correction of each of the six DOFs (surge,
    sway, heave [m]; roll, pitch, yaw [rad]), DOF-major (:mod:`cuetune.ocp.spline`): every
    coefficient with free ends, fewer with the ends at rest or neutral.
``stim``
    The simulator's stimulus at the head on each objective axis at every record sample:
    specific force [m/s²] or body rate [rad/s].
``state``
    The two Tustin states of that axis's otolith or canal filter at every sample.
``t``
    One epigraph variable per objective axis: its NRMSE (or RMSE) [-].
``tau``
    The same for each chunk of :data:`CHUNK` samples of that axis.

Constraints
-----------
* zero cone: ``stim = h(q̄) + J (q - q̄)``, the head stimulus (Eqns 4, 5) linearised per sample
  about the reference ``q̄`` (pose, rate and acceleration of start plus spline); the filter recursion
  ``x[n] = A_d x[n-1] + B_d (u[n-1] + u[n])`` with ``x[0]`` in the steady state of ``u[0]``,
  the kernel's discretisation (:func:`cuetune.kernel.design_perception`) at the record's rate;
* non-negative cone: each DOF's displacement, velocity and acceleration inside its envelope
  (times ``1 − margin`` and ``env_scale``) and each actuator's length, linearised about the
  reference (``l ≈ l̄ + ∂l/∂pose · Δpose``), inside its stroke (at ``1 − margin`` of it from
  neutral) less ``leg_margin_m``, at the check times (the knots, every sample by default);
* second-order cones per objective axis: ``t_a ≥ w_a ‖C x + D u - p_a‖₂`` with
  ``w_a = 1 / (√N · range_a)`` so that ``t_a`` is that axis's NRMSE (Eqns 12, 13), written as
  one cone per chunk of samples, ``τ_k ≥ w_a ‖…‖`` on chunk ``k``, and ``t_a ≥ ‖τ‖``.

The objective is ``Σ_a t_a · 100 / n_axes``: the VMPE of Eqn 14 itself (the mean, not the
root-mean-square of the NRMSEs), exactly, for the linearised kinematics, plus an optional
small proximal term on the change of the correction's acceleration (:func:`assemble`). With
``rmse`` weights (:func:`objective_weights`) it is the mean RMSE of one channel (Eqns 10, 11).

With ``majorise_at`` (the rounds of :func:`cuetune.ocp.core.optimum` by default) the cones
and ``t``, ``tau`` give way to an ``err`` block, each axis's error relative to the
reference's, and a quadratic objective that majorises the VMPE and touches it at the
reference (:func:`majoriser_rows`): a QP, which Clarabel solves in a third of the
iterations (the cones' optimum sits at their apex where the chain can copy the aircraft).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as _spla  # noqa: F401  (sparse.linalg.lsqr)

from .. import kernel as K
from ..errors import CuetuneError
from ..metrics import AXES, axis_indices, exclusion_mask
from ..platform import Platform
from .chain import Trajectory, head_stimulus
from .spline import basis_matrices, end_conditions

#: relative step of the central differences of the linearisation (per unit of each input)
FD_STEP = 1e-6
#: the largest limits the problem imposes, (displacement, velocity, acceleration) for
#: translation [m, m/s, m/s²] and rotation [rad, rad/s, rad/s²]: a larger envelope (an
#: "unlimited" platform) is taken at these, which no simulator reaches, so that the problem
#: stays bounded and well scaled and the angles stay where 3-2-1 Euler angles are regular
LIMIT_CAP = ((100.0, 100.0, 100.0), (1.4, 10.0, 100.0))
#: the largest actuator travel from neutral imposed [m], for the same reason
LEG_TRAVEL_CAP_M = 10.0
#: samples per second-order cone of the objective (see the nested cones in :func:`assemble`)
CHUNK = 50


@dataclass(frozen=True)
class Grid:
    """The correction spline over a record and its maps to the record samples and check times.

    The knots are every ``knot_every`` record samples (``h = knot_every · dt``), so that with
    ``knot_every = 1`` the acceleration at the samples is free (the spline's acceleration is
    linear between knots): the correction has the record's whole bandwidth.

    Attributes
    ----------
    n_segments, h : int, float (s)
        Spline segments and their length.
    knot_every : int
        Record samples per segment.
    samples : tuple of three (N, K + 3) CSR matrices
        Value, first and second derivative at the record's samples.
    check_index : (M,) int array
        The record samples where the envelope and the stroke are imposed: the knots inside the
        record and its last sample.
    check : tuple of three (M, K + 3) CSR matrices
        ``samples`` at ``check_index``.
    ends : sparse (K + 3, F) matrix
        The free parameters to the coefficients (:func:`cuetune.ocp.spline.end_conditions`).
    """

    n_segments: int
    h: float
    knot_every: int
    samples: tuple[sparse.csr_matrix, sparse.csr_matrix, sparse.csr_matrix]
    check_index: np.ndarray
    check: tuple[sparse.csr_matrix, sparse.csr_matrix, sparse.csr_matrix]
    ends: sparse.csr_matrix

    @classmethod
    def build(cls, n: int, dt: float, knot_every: int = 1, ends: str = "free") -> Grid:
        """Grid for ``n`` samples at interval ``dt`` [s] with a knot every ``knot_every``.

        ``ends``: ``"free"``, ``"rest"`` or ``"neutral"`` (of the correction), see
        :func:`cuetune.ocp.spline.end_conditions`.
        """
        m = int(knot_every)
        if m < 1:
            raise CuetuneError(f"knots must be at least one sample apart, got {knot_every}")
        k = max(1, -(-(n - 1) // m))
        if ends != "free" and k < 4:
            raise CuetuneError(
                f"the record ({n} samples) is too short for a knot every {m} samples with the "
                f"ends {ends}: the correction needs at least 4 spline segments; use a longer "
                "record, closer knots or free ends")
        h = m * dt
        tau = np.arange(n) * dt
        samples = basis_matrices(tau, k, h)
        idx = np.unique(np.r_[np.arange(0, n, m), n - 1])
        return cls(n_segments=k, h=h, knot_every=m, samples=samples, check_index=idx,
                   check=tuple(s[idx] for s in samples),  # type: ignore[arg-type]
                   ends=end_conditions(k, ends))

    @property
    def n_free(self) -> int:
        return int(self.ends.shape[1])

    def coefficients(self, free_values: np.ndarray) -> np.ndarray:
        """All ``(6, K + 3)`` coefficients from the free parameters ``(6, F)``."""
        return (self.ends @ np.asarray(free_values).reshape(6, self.n_free).T).T

    def zero(self) -> np.ndarray:
        """Coefficients of no correction, ``(6, K + 3)``."""
        return np.zeros((6, self.n_segments + 3))

    def trajectory(self, coef: np.ndarray, base: Trajectory | None = None) -> Trajectory:
        """The :class:`Trajectory` at the samples: ``base`` plus the spline ``coef``."""
        s0, s1, s2 = self.samples
        t = Trajectory(pose=(s0 @ coef.T), rate=(s1 @ coef.T), accel=(s2 @ coef.T))
        if base is None:
            return t
        return Trajectory(pose=base.pose + t.pose, rate=base.rate + t.rate,
                          accel=base.accel + t.accel)


@dataclass(frozen=True)
class ConicProblem:
    """``min qᵀx + ½ xᵀPx  s.t.  b - A x ∈ K``; ``cones`` lists ``(kind, rows)`` in row order.

    ``kind`` is ``"zero"``, ``"nonneg"`` or ``"soc"``. ``layout`` names the variable blocks
    (slices of ``x``); ``axes`` the objective axes (index into :data:`cuetune.metrics.AXES`)
    in the order of the ``stim``/``state``/``t`` blocks; ``scale`` the objective weight of
    each ``t``.
    """

    P: sparse.csc_matrix
    q: np.ndarray
    A: sparse.csc_matrix
    b: np.ndarray
    cones: list[tuple[str, int]]
    layout: dict[str, slice]
    axes: np.ndarray
    scale: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_variables(self) -> int:
        return int(self.A.shape[1])

    @property
    def n_rows(self) -> int:
        return int(self.A.shape[0])


def objective_weights(prep: K.Prepared, axes: Sequence[str] | None, objective: str
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Objective axes, their error weights and their weights in the objective.

    ``objective="vmpe"``: axes with a non-zero aircraft range that the NRMSE VMPE keeps
    (:func:`cuetune.metrics.excluded_axes`), error weight
    ``1 / (√N range)`` (NRMSE), each ``100 / n`` (Eqn 14, percent). ``"rmse"``: the axes must
    be of one channel; weight ``1 / √N`` (RMSE), each ``1 / n`` (Eqns 10, 11; rotational in
    deg/s).

    Returns
    -------
    axes_idx (n,), error weight (n,), objective weight (n,)
    """
    try:
        idx = axis_indices(axes)
    except ValueError as exc:
        raise CuetuneError(str(exc)) from None
    n = prep.n
    rng = np.ptp(prep.perceived, axis=0)
    if objective == "vmpe":
        # the axes the NRMSE VMPE leaves out (metrics.excluded_axes) leave the bound too
        excluded = exclusion_mask(prep.perceived, prep.thresholds)
        idx = np.array([i for i in idx if rng[i] > 0 and not excluded[i]], dtype=np.int64)
        if idx.size == 0:
            raise CuetuneError("the aircraft's perceived motion is (nearly) constant on every "
                               "chosen axis (each below 2× its perception threshold): there is "
                               "no VMPE to bound")
        w = 1.0 / (np.sqrt(n) * rng[idx])
        return idx, w, np.full(idx.size, 100.0 / idx.size)
    if objective == "rmse":
        if len({i < 3 for i in idx}) != 1:
            raise CuetuneError("objective rmse needs axes of one channel (surge, sway, heave "
                               "or roll, pitch, yaw)")
        unit = 1.0 if idx[0] < 3 else np.degrees(1.0)
        return idx, np.full(idx.size, 1.0 / np.sqrt(n)), np.full(idx.size, unit / idx.size)
    raise CuetuneError(f"unknown objective {objective!r}; use vmpe or rmse")


def _q_columns(traj: Trajectory) -> np.ndarray:
    """Inputs of the head stimulus per sample, ``(M, 12)``: a_I, β, β̇, β̈."""
    return np.hstack([traj.accel[:, :3], traj.pose[:, 3:], traj.rate[:, 3:], traj.accel[:, 3:]])


def _stimulus_of_q(q: np.ndarray, prep: K.Prepared) -> np.ndarray:
    return head_stimulus(q[..., 0:3], q[..., 3:6], q[..., 6:9], q[..., 9:12], prep.r_z, prep.g)


def stimulus_jacobian(traj: Trajectory, prep: K.Prepared) -> tuple[np.ndarray, np.ndarray]:
    """Head stimulus ``(M, 6)`` and its Jacobian ``(M, 6, 12)`` w.r.t. (a_I, β, β̇, β̈).

    Central differences of :func:`cuetune.ocp.chain.head_stimulus`, step :data:`FD_STEP`.
    """
    q = _q_columns(traj)
    h0 = _stimulus_of_q(q, prep)
    jac = np.empty(q.shape[:1] + (6, 12))
    for i in range(12):
        dq = np.zeros(12)
        dq[i] = FD_STEP
        jac[:, :, i] = (_stimulus_of_q(q + dq, prep) - _stimulus_of_q(q - dq, prep)) / (
            2 * FD_STEP)
    return h0, jac


def leg_jacobian(pose: np.ndarray, platform: Platform) -> tuple[np.ndarray, np.ndarray]:
    """Leg lengths ``(M, 6)`` [m] and ``∂l/∂pose`` ``(M, 6 legs, 6 DOF)`` (central differences)."""
    l0 = platform.leg_lengths(pose[:, :3], pose[:, 3:])
    jac = np.empty(pose.shape[:1] + (6, 6))
    for d in range(6):
        dp = np.zeros(6)
        dp[d] = FD_STEP
        lp = platform.leg_lengths(pose[:, :3] + dp[:3], pose[:, 3:] + dp[3:])
        lm = platform.leg_lengths(pose[:, :3] - dp[:3], pose[:, 3:] - dp[3:])
        jac[:, :, d] = (lp - lm) / (2 * FD_STEP)
    return l0, jac


# inputs of the head stimulus: (DOF, derivative order) of each of the 12 columns of q
_Q_SOURCE = ([(d, 2) for d in range(3)] + [(3 + d, 0) for d in range(3)]
             + [(3 + d, 1) for d in range(3)] + [(3 + d, 2) for d in range(3)])


def row_block(pieces: Sequence[tuple[int, sparse.spmatrix]], rows: int, n_var: int
              ) -> sparse.csr_matrix:
    """``rows`` constraint rows over ``n_var`` variables, each ``(column offset, matrix)`` piece
    placed at its offset, zero elsewhere (duplicate entries add up)."""
    data, r, c = [], [], []
    for off, mat in pieces:
        coo = sparse.coo_matrix(mat)
        data.append(coo.data)
        r.append(coo.row)
        c.append(coo.col + off)
    if not data:
        return sparse.csr_matrix((rows, n_var))
    return sparse.csr_matrix((np.concatenate(data), (np.concatenate(r), np.concatenate(c))),
                             shape=(rows, n_var))


@dataclass
class Rows:
    """Constraint rows collected in the order of their cones: the blocks of ``A``, of ``b``,
    and the cones ``(kind, rows)``, over ``n_var`` variables."""

    n_var: int
    a: list[sparse.csr_matrix] = field(default_factory=list)
    b: list[np.ndarray] = field(default_factory=list)
    cones: list[tuple[str, int]] = field(default_factory=list)

    def add(self, pieces: Sequence[tuple[int, sparse.spmatrix]], rows: int,
            rhs: np.ndarray | float) -> sparse.csr_matrix:
        """Append ``rows`` rows ``b - A x`` (``A`` from :func:`row_block`); returns the block."""
        block = row_block(pieces, rows, self.n_var)
        self.add_matrix(block, rhs)
        return block

    def add_matrix(self, block: sparse.spmatrix, rhs: np.ndarray | float) -> None:
        """Append an assembled block of rows and its right-hand side."""
        self.a.append(block)
        self.b.append(np.broadcast_to(np.asarray(rhs, dtype=float), (block.shape[0],)).copy())

    def matrix(self) -> tuple[sparse.csc_matrix, np.ndarray]:
        """``A`` (CSC, explicit zeros removed) and ``b``."""
        A = sparse.vstack(self.a, format="csc")
        A.eliminate_zeros()
        return A, np.concatenate(self.b)


@dataclass(frozen=True)
class Banded:
    """The sparse operators of the Tustin recursions over ``n`` samples."""

    eye: sparse.csr_matrix
    shift: sparse.csr_matrix       # x[n-1] at row n (zero at row 0)
    eye_after0: sparse.csr_matrix  # identity but for row 0
    first: sparse.csr_matrix       # row 0, column 0

    @classmethod
    def build(cls, n: int) -> Banded:
        return cls(eye=sparse.identity(n, format="csr"),
                   shift=sparse.diags(np.ones(n - 1), -1, shape=(n, n), format="csr"),
                   eye_after0=sparse.diags(np.r_[0.0, np.ones(n - 1)], format="csr"),
                   first=sparse.csr_matrix(([1.0], ([0], [0])), shape=(n, n)))


def chunks_of(n: int) -> list[tuple[int, int]]:
    """The record's samples cut into chunks of :data:`CHUNK`: ``[(first, end), ...]``."""
    return [(r0, min(r0 + CHUNK, n)) for r0 in range(0, n, CHUNK)]


def perception_block(prep: K.Prepared, axis: int) -> np.ndarray:
    """The kernel's otolith (``axis < 3``) or canal coefficients (``K.P_BLK`` values)."""
    return prep.perc_coef[(0 if axis < 3 else 1) * K.P_BLK:][:K.P_BLK]


def filter_rows(rows: Rows, coef: np.ndarray, o_u: int, o_s0: int, ops: Banded) -> None:
    """Zero-cone rows of one axis's vestibular filter as the kernel steps it (Tustin, steady
    start): ``x[n] = A_d x[n-1] + B_d (u[n-1] + u[n])``, ``x[0] = g_ss u[0]`` on its first
    state; ``u`` at column ``o_u``, the two states at ``o_s0`` and ``o_s0 + n``."""
    a00, a01, a10, a11, b0, b1 = coef[:6]
    gss = coef[9]
    n = ops.eye.shape[0]
    e, s = ops.eye, ops.shift
    rows.add([(o_s0, e - a00 * s), (o_s0 + n, -a01 * s),
              (o_u, -b0 * (s + ops.eye_after0) - gss * ops.first)], n, 0.0)
    rows.add([(o_s0, -a10 * s), (o_s0 + n, e - a11 * s), (o_u, -b1 * (s + ops.eye_after0))],
             n, 0.0)


def objective_cones(rows: Rows, prep: K.Prepared, idx: np.ndarray, w_err: np.ndarray,
                    o_u: Sequence[int], o_s0: Sequence[int], o_t: int, o_tau: int) -> None:
    """Second-order cones ``t_a ≥ w_a ‖y_a - p_a‖₂`` of each objective axis ``a``.

    Nested over chunks of the record (``‖e‖ ≤ t  ⇔  ‖e_k‖ ≤ τ_k`` for each chunk ``k`` and
    ``‖τ‖ ≤ t``) so that no cone couples the whole record: one long cone becomes dense rows in
    the factorisation. ``y = c₀ s₀ + c₁ s₁ + d u`` is the filter's output (Eqns 6, 7).
    """
    n = prep.n
    chunks = chunks_of(n)
    n_chunk = len(chunks)
    eye = sparse.identity(n, format="csr")
    for a_i, j in enumerate(idx):
        c0, c1, d = perception_block(prep, j)[6:9]
        w = w_err[a_i]
        tau0 = o_tau + a_i * n_chunk
        for k, (r0, r1) in enumerate(chunks):
            m = r1 - r0
            sub = eye[r0:r1]
            rows.add_matrix(sparse.csr_matrix(([-1.0], ([0], [tau0 + k])),
                                              shape=(1, rows.n_var)), 0.0)
            rows.add([(o_s0[a_i], -w * c0 * sub), (o_s0[a_i] + n, -w * c1 * sub),
                      (o_u[a_i], -w * d * sub)], m, -w * prep.perceived[r0:r1, j])
            rows.cones.append(("soc", m + 1))
        rows.add_matrix(sparse.csr_matrix(
            (np.r_[-1.0, -np.ones(n_chunk)],
             (np.arange(n_chunk + 1), np.r_[o_t + a_i, tau0 + np.arange(n_chunk)])),
            shape=(n_chunk + 1, rows.n_var)), 0.0)
        rows.cones.append(("soc", n_chunk + 1))


def _layout(n_coef: int, n_axes: int, n: int, cones: bool = True
            ) -> tuple[dict[str, slice], int]:
    """Variable blocks of :func:`assemble` (module docstring) and their total size; without
    ``cones`` (the quadratic subproblem) the ``t`` and ``tau`` blocks are empty and the
    ``err`` block holds the weighted error of each axis at every sample."""
    o_stim = n_coef
    o_state = o_stim + n_axes * n
    o_t = o_state + 2 * n_axes * n
    o_tau = o_t + (n_axes if cones else 0)
    o_err = o_tau + (n_axes * len(chunks_of(n)) if cones else 0)
    n_var = o_err + (0 if cones else n_axes * n)
    return ({"coef": slice(0, n_coef), "stim": slice(o_stim, o_state),
             "state": slice(o_state, o_t), "t": slice(o_t, o_tau), "tau": slice(o_tau, o_err),
             "err": slice(o_err, n_var)}, n_var)


def majoriser_rows(rows: Rows, prep: K.Prepared, idx: np.ndarray, w_err: np.ndarray,
                   w_obj: np.ndarray, at: np.ndarray, o_u: Sequence[int], o_s0: Sequence[int],
                   o_err: int) -> tuple[np.ndarray, float, float]:
    """Zero-cone rows ``ε_a = w_a (y_a − p_a) / δ_a`` and the quadratic that majorises the
    objective ``Σ_a s_a ‖e_a‖`` (``e_a = w_a (y_a − p_a)``) and touches it at ``at``.

    For every ``δ > 0`` and every ``e``, ``‖e‖ ≤ ‖e‖² / (2δ) + δ / 2`` (the arithmetic-geometric
    mean inequality), with equality at ``‖e‖ = δ``. With ``δ_a`` = ``at[a]``, the axis's
    objective term (NRMSE or RMSE) at the reference, the majoriser is
    ``Σ_a s_a δ_a ‖ε_a‖² / 2 + Σ_a s_a δ_a / 2``. The error is a variable, relative to the
    reference's (``‖ε_a‖ = 1`` there), and the quadratic is divided by its value at the
    reference, ``v = Σ_a s_a δ_a``, so that every round's subproblem has the same scale
    whatever the reference's error (with the weights ``s_a / δ_a`` of ``e`` itself, 1e4 and
    more near the optimum, Clarabel failed at its first iteration).

    Returns
    -------
    diagonal of ``P`` over the ``err`` block (``(n_axes · N,)``, already divided by ``v``),
    the constant (``½``, divided by ``v``) and ``v``
    """
    n = prep.n
    eye = sparse.identity(n, format="csr")
    diag = np.empty(idx.size * n)
    v = float(np.sum(w_obj * at))
    for a_i, j in enumerate(idx):
        c0, c1, d = perception_block(prep, j)[6:9]
        w = w_err[a_i] / at[a_i]
        rows.add([(o_err + a_i * n, eye), (o_s0[a_i], -w * c0 * eye),
                  (o_s0[a_i] + n, -w * c1 * eye), (o_u[a_i], -w * d * eye)], n,
                 -w * prep.perceived[:, j])
        diag[a_i * n:(a_i + 1) * n] = w_obj[a_i] * at[a_i] / v
    rows.cones.append(("zero", idx.size * n))
    return diag, 0.5, v


def _stimulus_rows(rows: Rows, prep: K.Prepared, grid: Grid, reference: np.ndarray,
                   base: Trajectory | None, idx: np.ndarray, o_stim: int,
                   s_free: list[sparse.csr_matrix]) -> None:
    """Zero-cone rows ``u = h(q̄) + J (q - q̄)`` of the head stimulus (Eqns 4, 5), per axis.

    With ``q = q_base + S c`` the constant is ``h(q̄) - J S c̄`` (``c̄`` the reference).
    """
    n, f = prep.n, grid.n_free
    h0, jac = stimulus_jacobian(grid.trajectory(reference, base), prep)
    q_ref = _q_columns(grid.trajectory(reference))
    for a_i, j in enumerate(idx):
        per_dof: dict[int, sparse.spmatrix] = {}
        for i, (dof, order) in enumerate(_Q_SOURCE):
            col = jac[:, j, i]
            if not np.any(np.abs(col) > 1e-12):
                continue
            term = sparse.diags(col) @ s_free[order]
            per_dof[dof] = per_dof[dof] + term if dof in per_dof else term
        pieces = [(dof * f, -mat) for dof, mat in per_dof.items()]
        pieces.append((o_stim + a_i * n, sparse.identity(n)))
        rows.add(pieces, n, h0[:, j] - np.einsum("ni,ni->n", jac[:, j, :], q_ref))
    rows.cones.append(("zero", idx.size * n))


def _envelope_rows(rows: Rows, prep: K.Prepared, grid: Grid, base: Trajectory | None,
                   env_scale: np.ndarray, keep: float) -> int:
    """Non-negative rows: each DOF's displacement, velocity and acceleration (start plus
    correction) inside its envelope limit (capped at :data:`LIMIT_CAP`) times ``env_scale``
    and ``keep`` at the check times; returns the number of rows."""
    f, ci = grid.n_free, grid.check_index
    base_check = None if base is None else (base.pose[ci], base.rate[ci], base.accel[ci])
    count = 0
    for order in range(3):
        m = (grid.check[order] @ grid.ends).tocsr()
        mc = m.shape[0]
        for dof in range(6):
            cap = LIMIT_CAP[dof >= 3][order]
            lo, hi = np.clip(prep.envelope[dof, order], -cap, cap) * env_scale[dof, order] * keep
            off = 0.0 if base_check is None else base_check[order][:, dof]
            rows.add([(dof * f, m)], mc, hi - off + np.zeros(mc))
            rows.add([(dof * f, -m)], mc, off - lo + np.zeros(mc))
            count += 2 * mc
    return count


def _stroke_rows(rows: Rows, platform: Platform, grid: Grid, reference: np.ndarray,
                 base: Trajectory | None, leg_margin: np.ndarray, keep: float) -> int:
    """Non-negative rows: each actuator's length, linearised about the reference
    (``l ≈ l̄ + ∂l/∂pose · Δpose``), inside ``keep`` of its stroke from neutral (travel capped
    at :data:`LEG_TRAVEL_CAP_M`) less ``leg_margin``, at the check times; returns the count."""
    f = grid.n_free
    chk0 = grid.check[0]
    corr_ref = chk0 @ reference.T
    pose_ref = corr_ref if base is None else base.pose[grid.check_index] + corr_ref
    l_ref, l_jac = leg_jacobian(pose_ref, platform)
    l_const = l_ref - np.einsum("mld,md->ml", l_jac, corr_ref)
    m0 = (chk0 @ grid.ends).tocsr()
    mc = m0.shape[0]
    hexa = platform.hexapod
    l_hi = np.minimum(hexa.leg_max_m, hexa.leg_neutral_m + LEG_TRAVEL_CAP_M)
    l_lo = np.maximum(hexa.leg_min_m, hexa.leg_neutral_m - LEG_TRAVEL_CAP_M)
    l_hi = hexa.leg_neutral_m + keep * (l_hi - hexa.leg_neutral_m)
    l_lo = hexa.leg_neutral_m - keep * (hexa.leg_neutral_m - l_lo)
    for leg in range(6):
        upper = rows.add([(dof * f, sparse.diags(l_jac[:, leg, dof]) @ m0) for dof in range(6)],
                         mc, l_hi[leg] - leg_margin[leg] - l_const[:, leg])
        rows.add_matrix(-upper, l_const[:, leg] - l_lo[leg] - leg_margin[leg])
    return 12 * mc


def _proximal(grid: Grid, reference: np.ndarray, s_free: list[sparse.csr_matrix],
              proximal: float, n: int, n_var: int) -> tuple[sparse.csc_matrix, np.ndarray]:
    """``P`` (upper triangle) and the linear term of ``½ (ρ/N) ‖S₂ (z − z_ref)‖²``.

    The correction's change of acceleration at the samples, per DOF. Among equally good
    corrections it picks the gentlest (no gratuitous motion of a DOF outside the objective, no
    cancelling pair of large motions), where the linearisation holds; the value reported is
    re-simulated whatever the term, so it only steers the search.
    """
    nc = 6 * grid.n_free
    z_ref = np.stack([np.asarray(
        sparse.linalg.lsqr(grid.ends, reference[d], atol=1e-14, btol=1e-14)[0])
        for d in range(6)]) if grid.ends.shape[0] != grid.ends.shape[1] else reference
    s2 = s_free[2]
    p_blk = (proximal / n) * (s2.T @ s2)
    p_coef = sparse.block_diag([p_blk] * 6, format="csc")
    q = np.zeros(n_var)
    q[:nc] = -(p_coef @ z_ref.ravel())
    p_full = sparse.block_diag([p_coef, sparse.csc_matrix((n_var - nc, n_var - nc))],
                               format="csc")
    return sparse.triu(p_full, format="csc"), q


def assemble(prep: K.Prepared, platform: Platform, grid: Grid, reference: np.ndarray,
             axes: Sequence[str] | None = None, objective: str = "vmpe",
             env_scale: np.ndarray | None = None,
             leg_margin_m: np.ndarray | None = None, base: Trajectory | None = None,
             margin: float = 0.0, proximal: float = 0.0,
             majorise_at: np.ndarray | None = None) -> ConicProblem:
    """Build the conic problem linearised about ``base + spline(reference)``.

    Parameters
    ----------
    prep : the record on the platform (:func:`cuetune.assess.prepare_record`)
    platform : the platform (envelope and hexapod)
    grid : :class:`Grid` of this record
    reference : spline coefficients ``(6, K + 3)`` of the correction the model is linearised
        about
    axes, objective : see :func:`objective_weights`
    env_scale : (6, 3) array, fraction of each envelope limit allowed (default 1)
    leg_margin_m : (6,) array, m, kept from each stroke end (default 0)
    base : the trajectory the spline corrects (default none: the spline is the trajectory)
    margin : fraction of every limit kept free, as the optimiser's ``margin``: each envelope
        limit times ``1 - margin``, each stroke from neutral towards either end likewise
    proximal : weight ``ρ`` of ``½ (ρ/N) ‖S₂ (z − z_ref)‖²``, the mean square change of the
        correction's acceleration at the samples (objective units per (m/s²)² or
        (rad/s²)²; 0: none), see :func:`_proximal`
    majorise_at : (n_axes,) array or None
        None: the objective is the VMPE (or mean RMSE) itself, a sum of second-order cones.
        Otherwise each axis's objective term (NRMSE or RMSE, > 0) at the reference: the
        objective is the quadratic :func:`majoriser` touching the VMPE there, a QP (no cones,
        no ``t``/``tau`` variables; ``info["objective_constant"]`` its constant)
    """
    n = prep.n
    env_scale = np.ones((6, 3)) if env_scale is None else np.asarray(env_scale, dtype=float)
    leg_margin = np.zeros(6) if leg_margin_m is None else np.asarray(leg_margin_m, dtype=float)
    idx, w_err, w_obj = objective_weights(prep, axes, objective)
    na = idx.size
    cones = majorise_at is None
    layout, n_var = _layout(6 * grid.n_free, na, n, cones)
    o_stim, o_state = layout["stim"].start, layout["state"].start
    keep = 1.0 - float(margin)
    s_free = [(m @ grid.ends).tocsr() for m in grid.samples]
    rows = Rows(n_var)
    _stimulus_rows(rows, prep, grid, reference, base, idx, o_stim, s_free)
    ops = Banded.build(n)
    o_u = [o_stim + a_i * n for a_i in range(na)]
    o_s0 = [o_state + 2 * a_i * n for a_i in range(na)]
    for a_i, j in enumerate(idx):
        filter_rows(rows, perception_block(prep, j), o_u[a_i], o_s0[a_i], ops)
    rows.cones.append(("zero", 2 * na * n))
    if not cones:
        at = np.asarray(majorise_at, dtype=float)
        if at.shape != (na,) or not np.all(at > 0):
            raise CuetuneError(f"majorise_at needs {na} positive values (one per objective "
                               f"axis), got {at}")
        p_err, const, v_ref = majoriser_rows(rows, prep, idx, w_err, w_obj, at, o_u, o_s0,
                                      layout["err"].start)
    n_nonneg = _envelope_rows(rows, prep, grid, base, env_scale, keep)
    n_nonneg += _stroke_rows(rows, platform, grid, reference, base, leg_margin, keep)
    rows.cones.append(("nonneg", n_nonneg))
    info = {"samples": n, "segments": grid.n_segments, "knot_interval_s": grid.h,
            "axes": [AXES[i] for i in idx], "objective": objective,
            "error_weights": w_err, "subproblem": "cone" if cones else "quadratic"}
    if cones:
        objective_cones(rows, prep, idx, w_err, o_u, o_s0, layout["t"].start,
                        layout["tau"].start)
    A, b = rows.matrix()
    P, q = _proximal(grid, reference, s_free, proximal, n, n_var)
    if cones:
        q[layout["t"]] = w_obj
    else:
        d = np.zeros(n_var)
        d[layout["err"]] = p_err
        kappa = 1.0 / v_ref  # the proximal term too: the same minimiser (majoriser_rows)
        P = sparse.csc_matrix(P * kappa + sparse.diags(d))
        q = q * kappa
        info["objective_constant"] = const
        info["objective_scale"] = kappa
    return ConicProblem(P=P, q=q, A=A, b=b, cones=rows.cones, layout=layout, axes=idx,
                        scale=w_obj, info=info)


def model_objective(problem: ConicProblem, x: np.ndarray, prep: K.Prepared) -> np.ndarray:
    """Each objective axis's term (NRMSE or RMSE, :func:`objective_weights`) of the
    linearised model at the solution ``x``: ``w_a ‖y_a − p_a‖`` (``(n_axes,)``)."""
    n = prep.n
    o_stim, o_state = problem.layout["stim"].start, problem.layout["state"].start
    w_err = problem.info["error_weights"]
    out = np.empty(problem.axes.size)
    for a_i, j in enumerate(problem.axes):
        c0, c1, d = perception_block(prep, j)[6:9]
        s0 = x[o_state + 2 * a_i * n:o_state + (2 * a_i + 1) * n]
        s1 = x[o_state + (2 * a_i + 1) * n:o_state + (2 * a_i + 2) * n]
        u = x[o_stim + a_i * n:o_stim + (a_i + 1) * n]
        out[a_i] = w_err[a_i] * np.linalg.norm(c0 * s0 + c1 * s1 + d * u
                                               - prep.perceived[:, j])
    return out
