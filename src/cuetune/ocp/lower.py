"""A certified lower bound ``L`` of the VMPE: the global optimum of a convex relaxation.

No platform motion inside the limits, from any algorithm, causal or not, can give a VMPE
(Eqn 14, or the mean RMSE of one channel) below ``L`` on that record and platform. ``L`` is
the dual objective value of a second-order-cone program solved by Clarabel, so it is a lower
bound of that program's optimum up to the solver's residuals (reported), and the program is a
relaxation: its feasible set contains the head stimulus of every platform motion inside the
limits. The argument, per axis of the objective (``docs/bound.md`` states it in full):

The class of platform motions
-----------------------------
Sample sequences of pose ``β``, rate and acceleration of the six DOFs inside the envelope at
every sample (the limits :func:`cuetune.ocp.chain.envelope_use` and the kernel check), whose
translational samples obey the trapezoidal relations up to a small position offset ``σ``:
there is ``x̃`` with ``|x̃[n] − x[n]| ≤ σ``, ``x̃[n] − x̃[n−1] = dt (v[n] + v[n−1]) / 2`` and
``v[n] − v[n−1] = dt (a[n] + a[n−1]) / 2``. The kernel's CWA integrates by Tustin, which obeys
both exactly (σ = 0, checked in the tests); a trajectory with acceleration linear between the
samples (the optimum ``U``'s cubic spline) obeys the velocity relation exactly and the position
one with ``x̃ = x + dt² a / 12`` (the difference telescopes), and the sum of the two with
``σ = dt² · max|a_spline| / 12``; as ``U`` and its start are both inside the acceleration
limit ``A``, ``|a_spline| ≤ 2 A`` (:data:`SIGMA_ACCEL_FACTOR`).

The relaxation
--------------
* specific force at the head, body axes (Eqns 4, 5):
  ``f = L_SI (a − g e₃) + ω̇ × r + ω × (ω × r) = a + d`` with
  ``d = (L_SI − I) a + g [sin θ, −sin φ cos θ, −cos φ cos θ] + ω̇ × r + ω × (ω × r)``;
  ``a`` (per axis) is the translational DOF's acceleration, tied to its velocity and position
  by the relations above and boxed by the envelope; ``d`` is bounded per sample by constants
  that hold for every pose inside the envelope: ``‖L_SI − I‖₂ = 2 sin(γ/2)`` with the rotation
  angle ``γ ≤ |φ| + |θ| + |ψ|``, ``|g sin θ| ≤ g sin θ_max`` (the tilt range), ``cos φ cos θ ∈
  [cos φ_max cos θ_max, 1]`` and the lever-arm terms from the bounds of the body rates and
  their derivatives (:func:`stimulus_bounds`). The tilt is therefore free, within its range,
  of the rotational cue it causes: the main looseness of ``L``;
* body rates ``ω = T⁻¹(β) β̇`` (3-2-1): boxed per sample by the Euler rate limits,
  ``|p| ≤ φ̇_max + ψ̇_max sin θ_max`` and so on;
* the otolith and canal models (Eqns 6, 7) as the kernel steps them, exactly (linear);
* the objective, Eqn 14 as a sum of second-order cones, exactly (convex);
* the actuator strokes are left out (dropping constraints only enlarges the set).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import sparse

from .. import kernel as K
from ..metrics import AXES, finite_or_none
from .problem import (
    Banded,
    ConicProblem,
    Rows,
    chunks_of,
    filter_rows,
    objective_cones,
    objective_weights,
    perception_block,
    row_block,
)
from .solve import solve

#: the spline part of a trajectory may accelerate up to this multiple of the envelope's
#: acceleration limit for the position offset ``σ`` (module docstring): the correction of
#: ``U`` is the difference of two trajectories inside the limit
SIGMA_ACCEL_FACTOR = 2.0
#: a limit above this (SI) is left out of the relaxation (an "unlimited" platform): dropping a
#: constraint keeps it a relaxation and keeps the interior-point method well scaled
DROP_ABOVE = 1e4


def _smax(angle: float) -> float:
    """``max |sin|`` over ``[-angle, angle]``."""
    return math.sin(min(angle, math.pi / 2))


def _cmin(angle: float) -> float:
    """``min cos`` over ``[-angle, angle]``."""
    return math.cos(min(angle, math.pi))


def stimulus_bounds(envelope: np.ndarray, r_z: np.ndarray, g: float
                    ) -> dict[str, np.ndarray]:
    """Per-sample bounds of the stimulus terms that the relaxation does not model exactly.

    Parameters
    ----------
    envelope : (6, 3, 2) array
        The platform's envelope (DOF × displacement, velocity, acceleration × min, max), SI.
    r_z : (3,) array, m
        The head from the rotation centre, cab body axes.
    g : float, m/s²

    Returns
    -------
    dict
        ``d_lo``, ``d_hi`` (3,) [m/s²]: bounds of ``d = f − a`` (module docstring) per body
        axis; ``omega`` (3,) [rad/s]: bound of ``|ω|`` per body axis.
    """
    mx = np.max(np.abs(envelope), axis=2)  # (6, 3): largest |value| per DOF and kind
    fm, tm, pm = mx[3:, 0]
    fd, td, pd = mx[3:, 1]
    fdd, tdd, pdd = mx[3:, 2]
    sf, st = _smax(fm), _smax(tm)
    # body rates (T⁻¹ β̇) and their derivative (cuetune.ocp.chain.body_rate_derivative)
    w = np.array([fd + pd * st, td + pd * sf, td * sf + pd])
    wd = np.array([fdd + pdd * st + pd * td,
                   tdd + td * fd * sf + pdd * sf + pd * fd + pd * td * sf * st,
                   tdd * sf + td * fd + pdd + pd * fd * sf + pd * td * st])
    r = np.abs(np.asarray(r_z, dtype=float))
    cross_wd = np.array([wd[1] * r[2] + wd[2] * r[1], wd[2] * r[0] + wd[0] * r[2],
                         wd[0] * r[1] + wd[1] * r[0]])
    centripetal = w * float(w @ r) + r * float(w @ w)
    gamma = min(fm + tm + pm, math.pi)
    rot = 2.0 * math.sin(gamma / 2.0) * float(np.linalg.norm(mx[:3, 2]))
    lever = cross_wd + centripetal
    c_lo = _cmin(fm) * _cmin(tm) if max(fm, tm) <= math.pi / 2 else -1.0
    grav_lo = np.array([-g * st, -g * sf, -g])
    grav_hi = np.array([g * st, g * sf, -g * c_lo])
    return {"d_lo": grav_lo - rot - lever, "d_hi": grav_hi + rot + lever, "omega": w}


@dataclass(frozen=True)
class LowerBound:
    """``L`` and its certificate (see the module docstring).

    Attributes
    ----------
    value : float
        The dual objective value: the certified lower bound, in the objective's unit (VMPE
        [%] or mean RMSE [m/s² or deg/s]).
    primal_value : float
        The relaxation's primal objective at the solver's last iterate.
    duality_gap : float
        ``primal_value − value`` (≥ 0 up to rounding).
    primal_residual, dual_residual : float
        Clarabel's residuals of the two problems.
    status : str
    iterations : int
    seconds : float
    tolerance : float
        The relative gap the solver was asked for.
    """

    value: float
    primal_value: float
    duality_gap: float
    primal_residual: float
    dual_residual: float
    status: str
    iterations: int
    seconds: float
    tolerance: float
    size: dict[str, int]

    def to_dict(self) -> dict[str, Any]:
        return {k: (finite_or_none(v) if isinstance(v, float) else v)
                for k, v in self.__dict__.items()}


def _relaxation_layout(idx: np.ndarray, n: int) -> tuple[list[int], int, int, int]:
    """Offsets of each axis's block (``[u, s0, s1]``, ``+ [a, v, x̃]`` when translational),
    of ``t`` and ``τ``, and the number of variables."""
    offs, o = [], 0
    for j in idx:
        offs.append(o)
        o += (6 if j < 3 else 3) * n
    o_t = o
    o_tau = o_t + idx.size
    return offs, o_t, o_tau, o_tau + idx.size * len(chunks_of(n))


def _box_rows(rows: Rows, pieces: list[tuple[int, sparse.spmatrix]], n: int, lo: float,
              hi: float) -> int:
    """Non-negative rows ``lo ≤ M x ≤ hi`` per sample (a side beyond :data:`DROP_ABOVE` left
    out); returns the number of rows."""
    m = row_block(pieces, n, rows.n_var)
    count = 0
    if hi < DROP_ABOVE:
        rows.add_matrix(m, hi)
        count += n
    if lo > -DROP_ABOVE:
        rows.add_matrix(-m, -lo)
        count += n
    return count


def _boxes(rows: Rows, prep: K.Prepared, idx: np.ndarray, offs: list[int],
           bnd: dict[str, np.ndarray]) -> int:
    """The envelope boxes of ``a, v, x̃`` and of ``d = f − a`` per translational axis, of the
    body rate per rotational axis (module docstring); returns the number of rows."""
    n, dt, env = prep.n, prep.dt, prep.envelope
    eye = sparse.identity(n, format="csr")
    count = 0
    for a_i, j in enumerate(idx):
        ou = offs[a_i]
        if j < 3:
            oa, ov, ox = ou + 3 * n, ou + 4 * n, ou + 5 * n
            (x_lo, x_hi), (v_lo, v_hi), (a_lo, a_hi) = env[j]
            sigma = SIGMA_ACCEL_FACTOR * max(abs(a_lo), abs(a_hi)) * dt * dt / 12.0
            count += _box_rows(rows, [(oa, eye)], n, a_lo, a_hi)
            count += _box_rows(rows, [(ov, eye)], n, v_lo, v_hi)
            count += _box_rows(rows, [(ox, eye)], n, x_lo - sigma, x_hi + sigma)
            count += _box_rows(rows, [(ou, eye), (oa, -eye)], n, bnd["d_lo"][j],
                               bnd["d_hi"][j])
        else:
            w = bnd["omega"][j - 3]
            count += _box_rows(rows, [(ou, eye)], n, -w, w)
    return count


def assemble_relaxation(prep: K.Prepared, axes: Sequence[str] | None = None,
                        objective: str = "vmpe") -> ConicProblem:
    """The relaxation of the module docstring as a :class:`ConicProblem`.

    Variables, per objective axis (in the order of ``objective_weights``): the stimulus ``u``
    (N), the two filter states (2N); for a specific-force axis also the DOF's acceleration,
    velocity and trapezoidal position ``x̃`` (3N); then the epigraph variables ``t`` and ``τ``
    as in :func:`cuetune.ocp.problem.assemble`.
    """
    n, dt = prep.n, prep.dt
    idx, w_err, w_obj = objective_weights(prep, axes, objective)
    bnd = stimulus_bounds(prep.envelope, prep.r_z, prep.g)
    offs, o_t, o_tau, n_var = _relaxation_layout(idx, n)
    rows = Rows(n_var)
    ops = Banded.build(n)
    diff = (ops.eye - ops.shift)[1:]          # x[n] - x[n-1], n >= 1
    avg = 0.5 * dt * (ops.eye + ops.shift)[1:]  # dt (x[n] + x[n-1]) / 2
    # ---- zero cone: filter recursions; trapezoidal kinematics of the translational DOFs
    for a_i, j in enumerate(idx):
        ou, os0 = offs[a_i], offs[a_i] + n
        filter_rows(rows, perception_block(prep, j), ou, os0, ops)
        rows.cones.append(("zero", 2 * n))
        if j < 3:
            oa, ov, ox = os0 + 2 * n, os0 + 3 * n, os0 + 4 * n
            rows.add([(ov, diff), (oa, -avg)], n - 1, 0.0)
            rows.add([(ox, diff), (ov, -avg)], n - 1, 0.0)
            rows.cones.append(("zero", 2 * (n - 1)))
    # ---- non-negative cone: boxes (a limit above DROP_ABOVE is left out)
    n_nonneg = _boxes(rows, prep, idx, offs, bnd)
    if n_nonneg:
        rows.cones.append(("nonneg", n_nonneg))
    # ---- second-order cones: the objective, exactly as in problem.assemble
    objective_cones(rows, prep, idx, w_err, offs, [o + n for o in offs], o_t, o_tau)
    A, b = rows.matrix()
    q = np.zeros(n_var)
    q[o_t:o_tau] = w_obj
    layout = {"axes": slice(0, o_t), "t": slice(o_t, o_tau), "tau": slice(o_tau, n_var)}
    return ConicProblem(P=sparse.csc_matrix((n_var, n_var)), q=q, A=A, b=b, cones=rows.cones,
                        layout=layout, axes=idx, scale=w_obj,
                        info={"offsets": offs, "bounds": bnd})


#: relative duality gap asked of Clarabel for ``L``
GAP_TOLERANCE = 1e-8


def lower_bound(prep: K.Prepared, axes: Sequence[str] | None = None, objective: str = "vmpe",
                threads: int = 0) -> LowerBound:
    """Solve the relaxation (:func:`assemble_relaxation`) and return its dual certificate."""
    t0 = time.perf_counter()
    prob = assemble_relaxation(prep, axes, objective)
    sol = solve(prob, threads=threads, tolerance=GAP_TOLERANCE)
    dual = float(sol.dual_objective)
    return LowerBound(value=max(dual, 0.0) if sol.solved else float("nan"),
                      primal_value=sol.objective, duality_gap=sol.objective - dual,
                      primal_residual=sol.primal_residual, dual_residual=sol.dual_residual,
                      status=sol.status, iterations=sol.iterations,
                      seconds=time.perf_counter() - t0, tolerance=GAP_TOLERANCE,
                      size={"variables": prob.n_variables, "rows": prob.n_rows,
                            "nonzeros": int(prob.A.nnz)})


__all__ = ["AXES", "GAP_TOLERANCE", "LowerBound", "assemble_relaxation", "lower_bound",
           "stimulus_bounds"]
