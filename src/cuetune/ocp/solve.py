"""The solver call: a :class:`~cuetune.ocp.problem.ConicProblem` handed to Clarabel.

Clarabel (an interior-point solver for conic programs, PyPI ``clarabel``) takes the problem's
standard form ``b - A x ∈ K`` directly, second-order cones included, so the objective can be
the VMPE itself (a sum of norms) rather than a quadratic stand-in (the sum of squared NRMSEs
is the root-mean-square over the axes, not Eqn 14's mean); an interior-point method reaches
its default 1e-8 relative gap in a few tens of iterations, so that the solver's optimum can be
compared with the re-simulated value to far better than the 1 % the tests ask.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import sparse

from ..errors import CuetuneError
from .problem import ConicProblem


@dataclass(frozen=True)
class Solution:
    """What the solver returned: ``x``, its status, ``qᵀx``, the dual certificate, the effort.

    ``dual_objective`` is the dual problem's value at the solver's dual iterate (for this
    problem's form, ``−bᵀz`` with ``Aᵀz + q = 0``, ``z`` in the dual cone): by weak duality a
    lower bound of the primal optimum, up to ``dual_residual``.
    """

    x: np.ndarray
    status: str
    objective: float
    iterations: int
    seconds: float
    dual_objective: float = float("nan")
    primal_residual: float = float("nan")
    dual_residual: float = float("nan")

    @property
    def solved(self) -> bool:
        return self.status in ("Solved", "AlmostSolved")


def _cones(problem: ConicProblem) -> list:
    import clarabel

    make = {"zero": clarabel.ZeroConeT, "nonneg": clarabel.NonnegativeConeT,
            "soc": clarabel.SecondOrderConeT}
    return [make[kind](rows) for kind, rows in problem.cones]


#: passes of :func:`_prescale`
PRESCALE_PASSES = 10
#: entries of a row of ``A`` below this fraction of the row's largest are dropped by
#: :func:`_prescale` (products of finite differences and spline weights that are zero but
#: for rounding, down to 1e-49)
PRUNE_BELOW = 1e-12


def _segment_max(values: np.ndarray, indptr: np.ndarray) -> np.ndarray:
    """Largest of ``values`` in each segment ``indptr[i]:indptr[i+1]`` (0 when empty)."""
    out = np.zeros(indptr.size - 1)
    nonempty = np.flatnonzero(np.diff(indptr) > 0)
    if nonempty.size:
        out[nonempty] = np.maximum.reduceat(values, indptr[nonempty])
    return out


def _prescale(problem: ConicProblem) -> tuple[Any, np.ndarray, Any, np.ndarray, np.ndarray]:
    """Row and column scaling (Ruiz: each pass divides every row and column of ``A`` (and
    column of ``P``) by the square root of its largest entry) of a problem without
    second-order cones, whose rows may each be scaled by any positive factor.

    Returns ``P, q, A, b`` of the scaled problem in ``x'`` and the column scales ``D``:
    ``x = D x'``, the same objective values. Clarabel's own equilibration bounds each scale
    to [1e-4, 1e4]; the accelerations of a spline with a knot every 10 ms enter with 1e4
    and more, positions with 1. Entries below :data:`PRUNE_BELOW` of their row's largest
    are dropped first.
    """
    A = sparse.csr_matrix(problem.A, copy=True)
    A.sum_duplicates()
    rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
    rmax = _segment_max(np.abs(A.data), A.indptr)
    keep = np.abs(A.data) >= PRUNE_BELOW * rmax[rows]
    rows, cols, vals = rows[keep], A.indices[keep], A.data[keep]
    by_col = np.lexsort((rows, cols))
    col_ptr = np.searchsorted(cols[by_col], np.arange(A.shape[1] + 1))
    row_ptr = np.searchsorted(rows, np.arange(A.shape[0] + 1))
    Pf = sparse.coo_matrix(problem.P + sparse.triu(problem.P, k=1).T)
    p_ptr_order = np.argsort(Pf.col, kind="stable")
    p_col_ptr = np.searchsorted(Pf.col[p_ptr_order], np.arange(A.shape[1] + 1))
    p_vals = Pf.data.astype(float).copy()
    r_scale, d = np.ones(A.shape[0]), np.ones(A.shape[1])
    for _ in range(PRESCALE_PASSES):
        absv = np.abs(vals)
        rn = np.sqrt(_segment_max(absv, row_ptr))
        cn = np.sqrt(np.maximum(_segment_max(absv[by_col], col_ptr),
                                _segment_max(np.abs(p_vals)[p_ptr_order], p_col_ptr)))
        rn[rn == 0] = 1.0
        cn[cn == 0] = 1.0
        vals = vals / (rn[rows] * cn[cols])
        p_vals = p_vals / (cn[Pf.row] * cn[Pf.col])
        r_scale, d = r_scale / rn, d / cn
    A_s = sparse.csc_matrix((vals, (rows, cols)), shape=A.shape)
    P_s = sparse.triu(sparse.csc_matrix((p_vals, (Pf.row, Pf.col)), shape=Pf.shape),
                      format="csc")
    return P_s, problem.q * d, A_s, problem.b * r_scale, d


def solve(problem: ConicProblem, max_iter: int = 200, threads: int = 0,
          verbose: bool = False, tolerance: float | None = None,
          gap_abs: float | None = None, prescale: bool = False,
          equilibrate: bool = True) -> Solution:
    """Solve ``problem`` with Clarabel.

    Parameters
    ----------
    max_iter : interior-point iterations allowed
    threads : threads of the sparse factorisation (0: Clarabel's default)
    verbose : print Clarabel's iteration log
    tolerance : relative and absolute duality gap to stop at (default Clarabel's, 1e-8)
    gap_abs : absolute duality gap to stop at, in the objective's unit (overrides
        ``tolerance`` for the absolute gap)
    prescale : scale rows and columns first (:func:`_prescale`; a problem without
        second-order cones only); the dual values returned are then of the scaled problem
    equilibrate : Clarabel's own equilibration (its scales bounded to [1e-4, 1e4])

    Raises
    ------
    CuetuneError
        If Clarabel is not installed.
    """
    try:
        import clarabel
    except ImportError:  # pragma: no cover - a declared dependency
        raise CuetuneError("the bound needs the clarabel package: pip install clarabel") from None
    settings = clarabel.DefaultSettings()
    settings.verbose = verbose
    settings.max_iter = max_iter
    settings.equilibrate_enable = equilibrate
    # qdldl (single-threaded LDLᵀ): on these banded problems it was faster than faer, the
    # default of clarabel 0.11, whose 2-thread factorisation took seconds per iteration
    settings.direct_solve_method = "qdldl"
    if threads:
        settings.max_threads = threads
    if tolerance is not None:
        settings.tol_gap_rel = tolerance
        settings.tol_gap_abs = tolerance
    if gap_abs is not None:
        settings.tol_gap_abs = gap_abs
    t0 = time.perf_counter()
    if prescale:
        if any(kind == "soc" for kind, _ in problem.cones):
            raise CuetuneError("prescale scales rows one by one: not for second-order cones")
        P, q, A, b, d = _prescale(problem)
    else:
        P, q, A, b, d = problem.P, problem.q, problem.A, problem.b, None
    solver = clarabel.DefaultSolver(P, q, A, b, _cones(problem), settings)
    sol = solver.solve()
    seconds = time.perf_counter() - t0
    x = np.asarray(sol.x, dtype=float)
    return Solution(x=x if d is None else d * x, status=str(sol.status),
                    objective=float(sol.obj_val), iterations=int(sol.iterations),
                    seconds=seconds, dual_objective=float(sol.obj_val_dual),
                    primal_residual=float(sol.r_prim), dual_residual=float(sol.r_dual))
