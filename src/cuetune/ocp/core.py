"""``bound(record, platform)``: the achievable optimum ``U`` and a certified lower bound ``L``.

Two numbers answer the motion engineer's two questions (issue 21):

``U``, the achievable optimum (:func:`optimum`)
    The best platform trajectory found by offline, non-causal optimal control (it knows the
    record's future), re-simulated through the project's forward chain and the true hexapod
    IK, inside every limit at the same ``margin`` as the MTS it is compared with (default the
    optimiser's 5 %). It starts from an MTS's own platform trajectory and searches that
    trajectory plus a correction, so the start is in its search space: ``U ≤ VMPE(start)`` by
    construction (the start itself is the fallback), and, started from the better of the MTS
    and the start MTS, the share of the achievable gain is at most 1. It is a local optimum: an
    algorithm may exist that does better, none of the ones it was given.
``L``, the lower bound (:mod:`cuetune.ocp.lower`)
    The dual value of a convex relaxation whose feasible set holds every platform motion
    inside the limits: nothing, causal or not, gets below it.

Method of ``U`` (DESIGN.md §8: the problem as data, then the solver, then the forward chain)
----------------------------------------------------------------------------------------------
1. the start MTS's trajectory ``q_0`` comes from the kernel
   (:func:`cuetune.ocp.chain.mts_trajectory`), a drive's of another family from the drive
   itself (``drive.trajectory(prep)``, :class:`DriveLike`); the trajectory is
   ``q_0 + c(t)`` with ``c`` a cubic B-spline with a knot every ``knot_every`` samples
   (default 1: the acceleration at every sample is free, the whole bandwidth of the record)
   and free ends by default
   (:mod:`cuetune.ocp.spline`);
2. :func:`cuetune.ocp.problem.assemble` linearises the kinematics (Eqns 4, 5) and the
   hexapod IK about the current trajectory and builds a QP whose objective is the quadratic
   that majorises the VMPE (Eqn 14) of the linearised chain and touches it at the current
   trajectory (:func:`cuetune.ocp.problem.majoriser_rows`; ``subproblem="cone"``: the VMPE
   itself, second-order cones), every limit at ``1 − margin``;
3. :func:`cuetune.ocp.solve.solve` (Clarabel) solves it (:func:`_solve_quadratic`);
4. the step is judged by the forward chain and the true IK (:func:`cuetune.ocp.chain.judge`),
   with a line search (:func:`_line_search`): the full step; when it leaves a limit, the
   largest step inside every limit (bisection between the reference, inside, and the full
   step); then half, quarter, eighth steps. A step is taken only when the re-simulated
   trajectory is inside every limit at the margin and better than the best so far, which
   therefore only improves;
5. rounds: re-linearise about the best trajectory; where the full step exceeded a limit, that
   limit is tightened by the overshoot for the next rounds; the rounds stop when a full step
   was taken and the solver's optimum equals its re-simulated value within ``rtol``, or when
   the gains of the last two rounds contract so fast that the further gain they predict is at
   most ``stall`` of the gain so far (:func:`_contraction_stop`); if a limit was tightened, a
   last round solves with every limit back at ``1 − margin``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd

from .. import kernel as K
from ..assess import prepare_record
from ..errors import CuetuneError, TuningError
from ..fileio import save_frame, write_text_atomically
from ..metrics import AXES, DOFS, finite_or_none
from ..optimise import DEFAULT_MARGIN
from ..perception import Thresholds
from ..platform import Platform, load_platform
from ..presets import list_presets
from ..records import FlightRecord
from ..tuning import MotionTuningSet, load_mts
from .chain import Judgement, Trajectory, judge, mts_trajectory
from .lower import LowerBound, lower_bound
from .problem import ConicProblem, Grid, assemble, model_objective, objective_weights
from .solve import Solution, solve

#: steps of the line search along the solver's correction (after the largest step inside
#: the limits when the full step leaves one, :func:`_line_search`)
LINE_SEARCH = (1.0, 0.5, 0.25, 0.125)
#: bisection steps of the largest step inside the limits (to 2⁻¹⁰ of the full step)
BISECTION_STEPS = 10
#: the rounds stop when the further gain their contraction predicts is at most this fraction
#: of the gain so far (:func:`_contraction_stop`)
STALL = 1e-3
#: weight of the proximal term of each round (:func:`cuetune.ocp.problem.assemble`)
PROXIMAL = 1e-3
#: duality gap (absolute and relative) of each round's solve of the cone subproblem: the
#: re-simulated value is what counts, so the rounds need not wait for Clarabel's default 1e-8
ROUND_TOLERANCE = 1e-6
#: the subproblem of each round (:func:`optimum`): ``"quadratic"``, the quadratic majoriser
#: of the objective touching it at the reference (a QP), or ``"cone"``, the objective itself
#: (second-order cones)
SUBPROBLEM = "quadratic"
#: absolute duality gap of each round's quadratic subproblem, as a fraction of the objective
#: at the reference (the majoriser's value there)
ROUND_GAP = 1e-4
#: a quadratic subproblem that ends with ``NumericalError`` after at most this many
#: iterations failed at its first factorisation and is solved again, the next of
#: :data:`ATTEMPTS` (:func:`_solve_quadratic`)
FIRST_FAILURE = 2
#: (prescale, Clarabel's equilibration, objective scale) of each attempt in turn
ATTEMPTS = ((True, False, 1.0), (False, True, 1.0), (True, False, 0.1))
#: each axis's objective term where the majoriser touches is at least this fraction of the
#: largest (an axis copied perfectly at the reference would otherwise get an infinite weight)
MAJORISE_FLOOR = 1e-3
#: a DOF whose every envelope limit is below this (m, m/s, m/s²; rad, rad/s, rad/s²) is
#: locked: the correction leaves it as the start has it, as the solver's feasibility
#: tolerance (about 1e-8) is not below such limits
LOCK_BELOW = 1e-6


@dataclass(frozen=True)
class Round:
    """One assemble-solve-judge round of ``U``."""

    solver_status: str
    solver_objective: float
    solver_iterations: int
    solver_seconds: float
    assemble_seconds: float
    full_step_objective: float
    full_step_worst_limit_use: float
    step_taken: float
    best_objective: float
    limits: str

    def to_dict(self) -> dict[str, Any]:
        return {k: (finite_or_none(v) if isinstance(v, float) else v)
                for k, v in self.__dict__.items()}


@dataclass
class BoundResult:
    """``U`` and ``L`` of one record on one platform (see :func:`bound`).

    Attributes
    ----------
    optimum_value : float
        ``U`` in the objective's unit: VMPE_NRMSE [%] (objective ``vmpe``) or the channel's
        mean RMSE [m/s² or deg/s] (``rmse``); ``nan`` when not computed or when no trajectory
        inside the limits at the margin was found (``notes`` says why).
    judgement : :class:`cuetune.ocp.chain.Judgement` of ``U``'s trajectory
    trajectory : :class:`cuetune.ocp.chain.Trajectory` of ``U`` at the record's samples
    start_mts, start_value : the MTS ``U`` started from and its value (same unit; of its
        trajectory shrunk to fit the limits at the margin, if it had to be)
    lower : :class:`cuetune.ocp.lower.LowerBound` or None
    margin : fraction of every limit ``U`` keeps free
    comparison : dict
        With an MTS: its value, the start MTS's, ``share_of_achievable_gain`` (with ``U``) and
        ``gap_to_lower_bound`` (with ``L``).
    """

    record: FlightRecord
    platform: Platform
    axes: tuple[str, ...]
    objective: str
    margin: float
    knot_every: int
    ends: str
    start_mts: str
    start_value: float
    optimum_value: float
    judgement: Judgement | None
    trajectory: Trajectory | None
    solver_objective: float
    solver_vmpe_nrmse_percent: float
    rounds: list[Round]
    seconds: float
    optimum_seconds: float
    problem_size: dict[str, int]
    lower: LowerBound | None = None
    aircraft_perceived: np.ndarray | None = field(default=None, repr=False)
    comparison: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def optimum_vmpe_nrmse_percent(self) -> float:
        """VMPE_NRMSE (Eqn 14) of ``U``'s re-simulated trajectory [%]."""
        return self.judgement.vmpe_nrmse_percent if self.judgement else float("nan")

    @property
    def lower_bound_value(self) -> float:
        """``L`` in the objective's unit (``nan`` if not computed)."""
        return self.lower.value if self.lower else float("nan")

    @property
    def within_limits(self) -> bool:
        """``U``'s trajectory stays inside every limit at ``1 − margin`` (true IK)."""
        return (self.judgement is not None
                and self.judgement.worst_use <= 1.0 - self.margin + 1e-12)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (RMSE in m/s² and deg/s, uses in percent)."""
        j = self.judgement
        vmpe = self.objective == "vmpe"
        unit = "%" if vmpe else ("m/s^2" if AXES.index(self.axes[0]) < 3 else "deg/s")
        out: dict[str, Any] = {
            "record": {"name": self.record.name, "samples": self.record.n,
                       "rate_hz": self.record.rate_hz, "duration_s": self.record.duration},
            "platform": self.platform.name,
            "objective": self.objective,
            "objective_unit": unit,
            "axes_in_objective": list(self.axes),
            "optimum_vmpe_nrmse_percent": finite_or_none(self.optimum_vmpe_nrmse_percent),
            "optimum_objective": finite_or_none(self.optimum_value),
            "lower_bound_vmpe_nrmse_percent": finite_or_none(
                self.lower_bound_value if vmpe else float("nan")),
            "lower_bound_objective": finite_or_none(self.lower_bound_value),
            "optimum_minus_lower_bound": finite_or_none(
                self.optimum_value - self.lower_bound_value),
            "optimum_started_from": {"mts": self.start_mts,
                                     "objective": finite_or_none(self.start_value)},
            "solver_objective": finite_or_none(self.solver_objective),
            "solver_vmpe_nrmse_percent": finite_or_none(self.solver_vmpe_nrmse_percent),
            "margin_percent": 100.0 * self.margin,
            "within_limits": self.within_limits,
        }
        if j is not None:
            axes: dict[str, Any] = {}
            for i, a in enumerate(AXES):
                rot = i >= 3
                axes[a] = {
                    "nrmse_percent": finite_or_none(j.nrmse[i] * 100.0),
                    "rmse": finite_or_none(math.degrees(j.rmse[i]) if rot else j.rmse[i]),
                    "rmse_unit": "deg/s" if rot else "m/s^2",
                    "correlation": finite_or_none(j.correlation[i]),
                    "in_objective": a in self.axes,
                }
            env = {dof: {kind: finite_or_none(j.env_use[d, k] * 100.0) for k, kind in
                         enumerate(("displacement_use_percent", "velocity_use_percent",
                                    "acceleration_use_percent"))}
                   for d, dof in enumerate(DOFS)}
            out.update({
                "worst_limit_use_percent": finite_or_none(j.worst_use * 100.0),
                "max_stroke_use_percent": finite_or_none(j.max_stroke_use * 100.0),
                "correlation_mean": finite_or_none(np.nanmean(
                    [j.correlation[AXES.index(a)] for a in self.axes])),
                "axes": axes, "envelope": env})
        out["method"] = {
            "optimum": {"knot_every_samples": self.knot_every,
                        "knot_interval_s": self.knot_every * self.record.dt,
                        "ends": self.ends,
                        "solver": "clarabel (second-order cone program, linearised rounds)",
                        "rounds": [r.to_dict() for r in self.rounds],
                        "problem_size": self.problem_size,
                        "seconds": self.optimum_seconds},
            "lower_bound": (None if self.lower is None else
                            {"solver": "clarabel (second-order cone program, convex "
                                       "relaxation, dual value)", **self.lower.to_dict()}),
            "seconds": self.seconds}
        if self.comparison:
            out["comparison"] = self.comparison
        out["notes"] = list(self.notes)
        return out

    def signals(self) -> pd.DataFrame:
        """Time histories of ``U``'s trajectory, unit-suffixed columns as in assess."""
        tr, j = self.trajectory, self.judgement
        if tr is None or j is None:
            raise CuetuneError(f"{self.record.name}: no achievable optimum was computed or "
                               "found inside the limits: there are no signals to write")
        cols: dict[str, np.ndarray] = {"t": self.record.t}
        for i, a in enumerate(DOFS[:3]):
            cols[f"pos_{a}_m"] = tr.pose[:, i]
            cols[f"vel_{a}_m_s"] = tr.rate[:, i]
            cols[f"acc_{a}_m_s2"] = tr.accel[:, i]
        for i, a in enumerate(DOFS[3:]):
            cols[f"ang_{a}_rad"] = tr.pose[:, 3 + i]
            cols[f"rate_{a}_rad_s"] = tr.rate[:, 3 + i]
            cols[f"angacc_{a}_rad_s2"] = tr.accel[:, 3 + i]
        for i, a in enumerate(AXES[:3]):
            cols[f"sim_f_{a}_m_s2"] = j.stimulus[:, i]
        for i, a in enumerate(AXES[3:]):
            cols[f"sim_omega_{a}_rad_s"] = j.stimulus[:, 3 + i]
        prep_perc = self.aircraft_perceived
        for i, a in enumerate(AXES):
            unit = "m_s2" if i < 3 else "rad_s"
            cols[f"ac_perceived_{a}_{unit}"] = prep_perc[:, i]
            cols[f"sim_perceived_{a}_{unit}"] = j.perceived[:, i]
        legs = self.platform.leg_lengths(tr.pose[:, :3], tr.pose[:, 3:])
        for i in range(6):
            cols[f"leg{i + 1}_m"] = legs[:, i]
            cols[f"leg{i + 1}_stroke_use"] = j.stroke_use[:, i]
        return pd.DataFrame(cols)

    def save_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON (atomically)."""
        import json

        return write_text_atomically(path, json.dumps(self.to_dict(), indent=2))

    def save_signals(self, path: str | Path) -> Path:
        """Write :meth:`signals` as Parquet or CSV (by extension, atomically)."""
        return save_frame(self.signals(), path)


def _objective_value(j: Judgement, idx: np.ndarray, scale: np.ndarray, objective: str
                     ) -> float:
    """The objective of :func:`objective_weights` evaluated on a judged trajectory."""
    per_axis = j.nrmse[idx] if objective == "vmpe" else j.rmse[idx]
    return float(np.sum(per_axis * scale))


def _model_vmpe(problem: ConicProblem, sol: Solution, prep: K.Prepared) -> float:
    """VMPE (Eqn 14) over the objective axes of the solver's own (linearised) model."""
    n = prep.n
    x = sol.x
    rng = np.ptp(prep.perceived, axis=0)
    vals = []
    o_stim, o_state = problem.layout["stim"].start, problem.layout["state"].start
    for a_i, j in enumerate(problem.axes):
        if rng[j] <= 0:
            continue
        c0, c1, d = prep.perc_coef[(0 if j < 3 else 1) * K.P_BLK:][6:9]
        s0 = x[o_state + 2 * a_i * n:o_state + (2 * a_i + 1) * n]
        s1 = x[o_state + (2 * a_i + 1) * n:o_state + (2 * a_i + 2) * n]
        u = x[o_stim + a_i * n:o_stim + (a_i + 1) * n]
        y = c0 * s0 + c1 * s1 + d * u
        vals.append(np.sqrt(np.mean((y - prep.perceived[:, j]) ** 2)) / rng[j])
    return float(np.mean(vals) * 100.0) if vals else float("nan")


def _majorise_at(j: Judgement, idx: np.ndarray, objective: str) -> np.ndarray:
    """Each objective axis's term (NRMSE or RMSE) of the reference's judgement, the point
    where the round's quadratic majoriser touches the objective, floored at
    :data:`MAJORISE_FLOOR` of the largest (and 1e-12)."""
    terms = np.asarray(j.nrmse[idx] if objective == "vmpe" else j.rmse[idx], dtype=float)
    terms = np.where(np.isfinite(terms), terms, 0.0)
    return np.maximum(terms, max(MAJORISE_FLOOR * float(np.max(terms, initial=0.0)), 1e-12))


def _solve_quadratic(prob: ConicProblem, threads: int) -> Solution:
    """Solve a round's quadratic subproblem to the absolute gap :data:`ROUND_GAP` (its
    objective is 1 at the reference, :func:`cuetune.ocp.problem.majoriser_rows`).

    Scaled first by :func:`cuetune.ocp.solve._prescale` (rows and columns to unit size,
    unbounded) with Clarabel's own equilibration off: with Clarabel's equilibration alone
    (its scales bounded to [1e-4, 1e4]) the first factorisation failed now and then
    (status ``NumericalError`` after one iteration, no step: in 2 of the 3 rounds of a
    20 s hover; of the 5 problems of those rounds, retries included, 2 failed so with
    Clarabel's equilibration, 3 with none, none with the prescaling). Should an attempt
    still fail so, the next of :data:`ATTEMPTS` is tried (Clarabel's equilibration; then
    the objective scaled by 0.1, the gap alike: the same minimiser). The solution of the
    last attempt is returned, its seconds those of all.
    """
    sol, seconds = None, 0.0
    for pre, equilibrate, k in ATTEMPTS:
        scaled = prob if k == 1.0 else dataclasses.replace(prob, P=prob.P * k, q=prob.q * k)
        sol = solve(scaled, threads=threads, tolerance=1e-12, gap_abs=ROUND_GAP * k,
                    prescale=pre, equilibrate=equilibrate)
        seconds += sol.seconds
        if sol.status != "NumericalError" or sol.iterations > FIRST_FAILURE:
            break
    return dataclasses.replace(sol, seconds=seconds)


def _solve_round(prep: K.Prepared, platform: Platform, search: _Search, ref: np.ndarray,
                 ref_j: Judgement, es: np.ndarray, lm: np.ndarray, margin: float,
                 subproblem: str, threads: int) -> tuple[ConicProblem, Solution, float, float]:
    """Assemble and solve one round's subproblem about ``ref`` (judged ``ref_j``).

    Returns the problem, the solution, the linearised model's objective at the solution
    (the "solver's value") and the seconds spent assembling.
    """
    t0 = time.perf_counter()
    at = (_majorise_at(ref_j, search.idx, search.objective) if subproblem == "quadratic"
          else None)
    prob = assemble(prep, platform, search.grid, ref, search.axes, search.objective, es, lm,
                    base=search.base, margin=margin, proximal=PROXIMAL, majorise_at=at)
    t_asm = time.perf_counter() - t0
    if at is None:
        sol = solve(prob, threads=threads, tolerance=ROUND_TOLERANCE)
    else:
        sol = _solve_quadratic(prob, threads)
    model = (float(np.sum(model_objective(prob, sol.x, prep) * search.scale))
             if sol.x.size == prob.n_variables and np.all(np.isfinite(sol.x)) else math.nan)
    return prob, sol, model, t_asm


def _tighten(j: Judgement, traj: Trajectory, platform: Platform, keep: float,
             env_scale: np.ndarray, leg_margin: np.ndarray, slack: float = 2e-3) -> bool:
    """Tighten, in place, every limit (at ``keep`` of itself) the true chain found exceeded.

    Returns whether any was.
    """
    use = j.env_use / keep
    over = use > 1.0
    env_scale[over] *= (1.0 - slack) / use[over]
    h = platform.hexapod
    legs = platform.leg_lengths(traj.pose[:, :3], traj.pose[:, 3:])
    hi = h.leg_neutral_m + keep * (h.leg_max_m - h.leg_neutral_m)
    lo = h.leg_neutral_m - keep * (h.leg_neutral_m - h.leg_min_m)
    excess = np.maximum(legs.max(axis=0) - hi, lo - legs.min(axis=0))
    bad = excess > 0
    leg_margin[bad] += excess[bad] + slack * h.stroke_m * 0.5
    return bool(np.any(over) or np.any(bad))


def _shrink_to_fit(traj: Trajectory, prep: K.Prepared, platform: Platform,
                   axes: Sequence[str], keep: float) -> float:
    """Largest ``α ≤ 1`` (bisection, 40 steps) with ``α·traj`` inside every limit at ``keep``."""
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if judge(traj.scaled(mid), prep, platform, axes).worst_use <= keep:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass
class _Optimum:
    value: float
    coef: np.ndarray
    judgement: Judgement
    solver_objective: float = float("nan")
    solver_vmpe: float = float("nan")


@dataclass
class _Search:
    """What :func:`optimum`'s rounds share: the record, the grid, the start, the judge."""

    prep: K.Prepared
    platform: Platform
    grid: Grid
    base: Trajectory
    axes: tuple[str, ...]
    idx: np.ndarray
    scale: np.ndarray
    objective: str
    keep: float

    def evaluate(self, coef: np.ndarray) -> tuple[float, Judgement]:
        """The objective and judgement of ``base + spline(coef)`` by the true chain and IK."""
        jd = judge(self.grid.trajectory(coef, self.base), self.prep, self.platform, self.axes)
        return _objective_value(jd, self.idx, self.scale, self.objective), jd

    def inside(self, jd: Judgement) -> bool:
        """Inside every limit at ``keep`` (true IK)."""
        return jd.worst_use <= self.keep + 1e-12


def _largest_inside_step(search: _Search, ref: np.ndarray, coef: np.ndarray) -> float:
    """The largest step ``α`` in ``(0, 1)`` (bisection, :data:`BISECTION_STEPS`) along
    ``ref → coef`` whose trajectory is inside every limit at the margin, found between the
    reference (inside) and the full step (outside); 0 if none was."""
    lo, hi = 0.0, 1.0
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if search.inside(search.evaluate(ref + mid * (coef - ref))[1]):
            lo = mid
        else:
            hi = mid
    return lo


def _line_search(search: _Search, ref: np.ndarray, coef: np.ndarray, best: _Optimum | None,
                 solver: tuple[float, float]
                 ) -> tuple[float, float, Judgement, _Optimum | None]:
    """Judge the step ``ref → coef``: the full step, then (when the full step leaves a limit
    and the reference is inside) the largest step inside the limits, then halvings
    (:data:`LINE_SEARCH`). The first inside every limit at the margin and better than
    ``best`` is taken.

    Returns the step taken (0: none), the full step's value and judgement, and the new best
    (``None`` when no step was taken).
    """
    v_full, j_full = search.evaluate(coef)
    steps = [1.0]
    if not search.inside(j_full) and best is not None:
        alpha = _largest_inside_step(search, ref, coef)
        steps += [alpha] if alpha > 0.0 else []
    steps += [a for a in LINE_SEARCH[1:] if a < steps[-1]]
    for alpha in steps:
        c = ref + alpha * (coef - ref)
        val, jd = (v_full, j_full) if alpha == 1.0 else search.evaluate(c)
        if search.inside(jd) and (best is None or val < best.value):
            return alpha, v_full, j_full, _Optimum(val, c, jd, *solver)
    return 0.0, v_full, j_full, None


def _contraction_stop(gains: list[float], gained: float, stall: float) -> bool:
    """Whether the rounds have stalled: the last two gains ``g₁, g₂`` of the best value
    contract by ``ρ = g₂ / g₁ < 1`` and the further gain that contraction predicts,
    ``g₂ ρ / (1 − ρ)`` (the rest of the geometric series), is at most ``stall`` times the
    gain so far ``gained``."""
    if len(gains) < 2 or gains[-2] <= 0.0:
        return False
    rho = gains[-1] / gains[-2]
    return rho < 1.0 and gains[-1] * rho / (1.0 - rho) <= stall * gained


def _fitted_start(search: _Search, notes: list[str]) -> tuple[float, Judgement]:
    """The start's value and judgement; a start outside the limits at the margin (a platform
    smaller than the MTS was tuned for) is first shrunk towards neutral until it fits, so
    that ``U`` stays achievable (``search.base`` is replaced, a note says so)."""
    v0, j0 = search.evaluate(search.grid.zero())
    if not search.inside(j0):
        alpha = _shrink_to_fit(search.base, search.prep, search.platform, search.axes,
                               search.keep)
        notes.append(f"the start trajectory uses {100 * j0.worst_use:.1f} % of a limit, more "
                     f"than the {100 * search.keep:.0f} % allowed: U started from it shrunk "
                     f"by {alpha:.4f} towards neutral and is not bounded by its VMPE")
        search.base = search.base.scaled(alpha)
        v0, j0 = search.evaluate(search.grid.zero())
    return v0, j0


def optimum(prep: K.Prepared, platform: Platform, base: Trajectory, *,
            axes: Sequence[str] | None = None, objective: str = "vmpe",
            margin: float = DEFAULT_MARGIN, knot_every: int = 1, ends: str = "free",
            max_rounds: int = 4, rtol: float = 5e-3, stall: float = STALL, threads: int = 0,
            progress: Callable[[int, Round], None] | None = None,
            subproblem: str = SUBPROBLEM
            ) -> tuple[_Optimum | None, list[Round], list[str], dict[str, int], Trajectory, float]:
    """``U``'s rounds from the trajectory ``base`` (see the module docstring).

    ``stall``: the rounds stop when the further gain the last two rounds' contraction
    predicts is at most this fraction of the gain so far (:func:`_contraction_stop`; 0: never).
    ``subproblem``: ``"quadratic"`` or ``"cone"`` (:data:`SUBPROBLEM`).

    Returns the best (``None`` if neither ``base`` nor any step is inside the limits at the
    margin), the rounds, notes, the problem size, the trajectory of the best and the value of
    the start (after shrinking it to fit the limits, if it had to be).
    """
    idx, _, scale = objective_weights(prep, axes, objective)
    search = _Search(prep, platform, Grid.build(prep.n, prep.dt, knot_every, ends), base,
                     tuple(AXES[i] for i in idx), idx, scale, objective, 1.0 - margin)
    grid = search.grid
    locked = np.all(np.abs(prep.envelope) < LOCK_BELOW, axis=(1, 2))
    notes: list[str] = []
    v0, j0 = _fitted_start(search, notes)
    best = _Optimum(v0, grid.zero(), j0) if search.inside(j0) else None
    rounds: list[Round] = []
    gains: list[float] = []
    size: dict[str, int] = {}
    env_scale, leg_margin = np.ones((6, 3)), np.zeros(6)
    tightened, relax = False, False
    ref, ref_j = grid.zero(), j0
    for r in range(max_rounds):
        relax = relax or (tightened and r == max_rounds - 1)
        es, lm = (np.ones((6, 3)), np.zeros(6)) if relax else (env_scale, leg_margin)
        prob, sol, model, t_asm = _solve_round(prep, platform, search, ref, ref_j, es, lm,
                                               margin, subproblem, threads)
        size = {"variables": prob.n_variables, "rows": prob.n_rows,
                "nonzeros": int(prob.A.nnz)}
        if not np.all(np.isfinite(sol.x)) or sol.x.size != prob.n_variables:
            notes.append(f"round {r + 1}: the solver stopped with status {sol.status} and no "
                         "usable point")
            break
        if not sol.solved:
            notes.append(f"round {r + 1}: the solver stopped with status {sol.status}; its "
                         "last iterate was judged")
        coef = grid.coefficients(sol.x[prob.layout["coef"]])
        coef[locked] = ref[locked]
        before = best.value if best else float("nan")
        taken, v_full, j_full, new = _line_search(
            search, ref, coef, best, (model, _model_vmpe(prob, sol, prep)))
        best = new or best
        gains.append(before - best.value if new and np.isfinite(before) else 0.0)
        rd = Round(solver_status=sol.status, solver_objective=model,
                   solver_iterations=sol.iterations, solver_seconds=sol.seconds,
                   assemble_seconds=t_asm, full_step_objective=v_full,
                   full_step_worst_limit_use=j_full.worst_use, step_taken=taken,
                   best_objective=best.value if best else float("nan"),
                   limits="at the margin" if relax or not tightened else "tightened")
        rounds.append(rd)
        if progress:
            progress(r, rd)
        if relax:
            break
        converged = taken == 1.0 and abs(model - v_full) <= rtol * max(abs(v_full), 1e-12)
        converged |= best is not None and _contraction_stop(gains, v0 - best.value, stall)
        stalled = taken == 0.0 and search.inside(j_full)
        if not search.inside(j_full):
            tightened |= _tighten(j_full, grid.trajectory(coef, search.base), platform,
                                  search.keep, env_scale, leg_margin)
        if converged or stalled:
            if not tightened:
                break
            relax = True  # one last round with the limits back at the margin
        if best is not None:
            ref, ref_j = best.coef, best.judgement
    traj = grid.trajectory(best.coef, search.base) if best else search.base
    return best, rounds, notes, size, traj, v0


@dataclass(frozen=True)
class _Named:
    """A start that is not an MTS (a given trajectory): only its name is used."""

    name: str


@runtime_checkable
class DriveLike(Protocol):
    """A motion drive algorithm of any family (:class:`cuetune.mda.MotionDrive`): what the
    bound needs of it, its name and its platform trajectory at a prepared record's samples
    (the bound knows nothing of the families: ``cuetune.mda.load_drive`` reads their files)."""

    name: str

    def trajectory(self, prep: K.Prepared) -> Trajectory:
        """The platform's commanded motion at the rotation centre at every sample."""
        ...


#: what :func:`bound` takes as ``mts`` and ``start``
Start = MotionTuningSet | DriveLike | str | Path


def _load_start(source: Start) -> MotionTuningSet | DriveLike:
    """An MTS (its file or preset through :func:`cuetune.tuning.load_mts`, CWA only) or a
    drive of any family as it is; a CWA drive as its MTS (the kernel's trajectory, the same
    numbers)."""
    if isinstance(source, MotionTuningSet):
        return source
    if isinstance(source, str | Path):
        try:
            return load_mts(source)
        except TuningError as exc:
            family = str(source) in list_presets("mda")  # a family's preset (data/mda)
            if not family and "not a classical washout" not in str(exc):
                raise
            raise TuningError(f"{source}: a motion drive family's file: pass the drive, "
                              "cuetune.mda.load_drive(...), to the bound (`cuetune bound "
                              "--mts` reads it itself)") from None
    if getattr(source, "FAMILY", None) == "cwa" and isinstance(
            getattr(source, "mts", None), MotionTuningSet):
        return source.mts  # type: ignore[attr-defined]
    if isinstance(source, DriveLike):
        return source
    raise CuetuneError(f"cannot start the bound from a {type(source).__name__}: give an MTS, "
                       "its file or preset, or a drive of cuetune.mda.load_drive")


def _start_candidates(mts: MotionTuningSet | DriveLike | None,
                      start: MotionTuningSet | DriveLike) -> list[MotionTuningSet | DriveLike]:
    return [start] if mts is None else [mts, start]


def bound(
    record: FlightRecord,
    platform: Platform | str | Path = "heliflight-r",
    axes: Sequence[str] | None = None,
    objective: str = "vmpe",
    mts: Start | None = None,
    start: Start = "heliflight-r-baseline",
    margin: float = DEFAULT_MARGIN,
    knot_every: int = 1,
    ends: str = "free",
    max_rounds: int = 4,
    rtol: float = 5e-3,
    stall: float = STALL,
    start_trajectory: Trajectory | None = None,
    compute_optimum: bool = True,
    compute_lower: bool = True,
    thresholds: Thresholds | None = None,
    threads: int = 0,
    progress: Callable[[int, Round], None] | None = None,
    subproblem: str = SUBPROBLEM,
) -> BoundResult:
    """The achievable optimum ``U`` and the certified lower bound ``L`` of a record.

    Parameters
    ----------
    record : the flight record (its pilot offset is used as :func:`assess` uses it)
    platform : platform preset, TOML file or :class:`Platform`
    axes : axes of the objective (default all six, Eqn 14)
    objective : ``"vmpe"`` (Eqn 14, %) or ``"rmse"`` (mean RMSE of one channel's axes,
        Eqns 10, 11, in m/s² or deg/s)
    mts : an MTS (or a drive of any family, :func:`cuetune.mda.load_drive`) to compare
        with: its value, ``share_of_achievable_gain`` (with ``U``) and
        ``gap_to_lower_bound`` (with ``L``); a drive is judged by its own trajectory
        (``drive.trajectory(prep)``)
    start : the MTS (or drive) the gain is measured from (default the baseline). ``U``
        starts from the better of ``mts``'s and ``start``'s trajectories that is inside the
        limits at the margin, so that ``U`` is at most both
    margin : fraction of every limit ``U`` keeps free (default the optimiser's, 0.05)
    knot_every : record samples between the knots of ``U``'s correction (1: every sample,
        the record's whole bandwidth)
    ends : ``"free"`` (default), ``"rest"`` (the correction is at rest at both ends: the
        trajectory starts and ends moving as the start MTS's) or ``"neutral"`` (the
        correction is zero there too)
    max_rounds : assemble-solve-judge rounds of ``U`` at most
    rtol : relative agreement of solver and re-simulation at which the rounds stop
    stall : the rounds stop when the further gain the contraction of the last two rounds'
        gains predicts is at most this fraction of the gain so far (0: never)
    start_trajectory : a platform trajectory at the record's samples to start ``U`` from as
        well (e.g. another platform's ``U``), named ``"given trajectory"``; ``U`` starts from
        the best of it, ``mts`` and ``start`` that is inside the limits at the margin
    compute_optimum, compute_lower : which of ``U`` and ``L`` to compute
    thresholds : perception thresholds (only carried to the preparation)
    threads : threads of the solver's factorisation (0: its default)
    progress : ``progress(round_index, Round)`` after each round of ``U``
    subproblem : each round's subproblem, ``"quadratic"`` (the quadratic majoriser of the
        objective touching it at the reference, default) or ``"cone"`` (the objective itself,
        second-order cones; slower), :data:`SUBPROBLEM`

    Returns
    -------
    BoundResult
    """
    t_start = time.perf_counter()
    platform = platform if isinstance(platform, Platform) else load_platform(platform)
    _check_options(record, max_rounds, margin, ends, subproblem)
    prep = prepare_record(record, platform, thresholds)
    idx, _, scale = objective_weights(prep, axes, objective)
    axes_used = tuple(AXES[i] for i in idx)
    the_mts = None if mts is None else _load_start(mts)
    the_start = _load_start(start)
    judged = _judge_starts(prep, platform, axes_used, objective,
                           _start_candidates(the_mts, the_start), start_trajectory,
                           record.name)
    inside = [v for v in judged.values() if v[2].worst_use <= 1.0 - margin + 1e-12]
    pick = min(inside or judged.values(), key=lambda v: v[3])
    notes: list[str] = []
    best, rounds, size, traj, start_value = None, [], {}, None, pick[3]
    t_u = time.perf_counter()
    if compute_optimum:
        best, rounds, u_notes, size, traj, start_value = optimum(
            prep, platform, pick[1], axes=axes_used, objective=objective, margin=margin,
            knot_every=knot_every, ends=ends, max_rounds=max_rounds, rtol=rtol,
            stall=stall, threads=threads, progress=progress, subproblem=subproblem)
        notes += u_notes
    t_u = time.perf_counter() - t_u
    low = lower_bound(prep, axes_used, objective, threads=threads) if compute_lower else None
    if low is not None and not low.status.startswith("Solved"):
        notes.append(f"the lower bound's solver stopped with status {low.status}: L is not "
                     "certified and is left out")
    result = BoundResult(
        record=record, platform=platform, axes=axes_used, objective=objective, margin=margin,
        knot_every=knot_every, ends=ends, start_mts=pick[0].name, start_value=start_value,
        optimum_value=best.value if best else float("nan"),
        judgement=best.judgement if best else None, trajectory=traj if best else None,
        solver_objective=best.solver_objective if best else float("nan"),
        solver_vmpe_nrmse_percent=best.solver_vmpe if best else float("nan"),
        rounds=rounds, seconds=0.0, optimum_seconds=t_u, problem_size=size, lower=low,
        aircraft_perceived=prep.perceived, notes=notes)
    if the_mts is not None:
        result.comparison = _comparison(result, judged[the_mts.name], judged[the_start.name])
    result.seconds = time.perf_counter() - t_start
    return result


def _check_options(record: FlightRecord, max_rounds: int, margin: float, ends: str,
                   subproblem: str = SUBPROBLEM) -> None:
    """Refuse options :func:`bound` cannot honour, naming the option and its range."""
    if max_rounds < 1:
        raise CuetuneError("max_rounds must be at least 1")
    if not (0.0 <= margin < 1.0):
        raise CuetuneError(f"margin {margin} must be in [0, 1) (a fraction of each limit)")
    if subproblem not in ("quadratic", "cone"):
        raise CuetuneError(f"unknown subproblem {subproblem!r}; use quadratic or cone")
    if ends not in ("free", "rest", "neutral"):
        raise CuetuneError(f"unknown end condition {ends!r}; use free, rest or neutral")
    if record.n < 3:
        raise CuetuneError(f"{record.name}: the record is too short ({record.n} samples); "
                           "the bound needs at least 3")


def _judge_starts(prep: K.Prepared, platform: Platform, axes: tuple[str, ...], objective: str,
                  candidates: list[MotionTuningSet | DriveLike], given: Trajectory | None,
                  record_name: str) -> dict[str, tuple[Any, Trajectory, Judgement, float]]:
    """Each start candidate's trajectory (an MTS's from the kernel, a drive's its own), its
    judgement and objective value, by name; ``given`` (a trajectory at the record's samples)
    as ``"given trajectory"``."""
    idx, _, scale = objective_weights(prep, axes, objective)
    judged = {}
    for m in candidates:
        if isinstance(m, MotionTuningSet):
            tr = mts_trajectory(m.to_params(), prep)
        else:
            tr = _drive_trajectory(m, prep, record_name)
        jd = judge(tr, prep, platform, axes)
        judged[m.name] = (m, tr, jd, _objective_value(jd, idx, scale, objective))
    if given is not None:
        if given.pose.shape != (prep.n, 6):
            raise CuetuneError(f"{record_name}: the start trajectory has "
                               f"{given.pose.shape[0]} samples, the record {prep.n}")
        jd = judge(given, prep, platform, axes)
        judged["given trajectory"] = (_Named("given trajectory"), given, jd,
                                      _objective_value(jd, idx, scale, objective))
    return judged


def _drive_trajectory(drive: DriveLike, prep: K.Prepared, record_name: str) -> Trajectory:
    """``drive.trajectory(prep)``, refused when not ``(n, 6)`` or not finite (a diverging
    drive), naming the drive and the first bad sample."""
    tr = drive.trajectory(prep)
    for kind in ("pose", "rate", "accel"):
        a = np.asarray(getattr(tr, kind))
        if a.shape != (prep.n, 6):
            raise CuetuneError(f"{record_name}: drive {drive.name!r}: trajectory {kind} has "
                               f"shape {a.shape}, expected ({prep.n}, 6)")
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            raise CuetuneError(f"{record_name}: drive {drive.name!r}: trajectory {kind} is not "
                               f"finite at sample {bad[0][0]}: the drive diverged; check its "
                               "parameters")
    return tr


def share_of_achievable_gain(start_value: float, mts_value: float, optimum_value: float
                             ) -> float:
    """``(start - mts) / (start - U)``: the part of the achievable improvement an MTS made.

    1 means the MTS reaches the achievable optimum ``U``, 0 that it is no better than the
    start, negative that it is worse; ``nan`` when the start is already at or below ``U``
    (nothing to gain). With ``U`` at most both values (:func:`bound`) it is at most 1.
    """
    gap = start_value - optimum_value
    return float((start_value - mts_value) / gap) if gap > 0 else float("nan")


def _comparison(result: BoundResult, mts: tuple, start: tuple) -> dict[str, Any]:
    """The MTS and the start MTS, judged by the forward chain (their kernel trajectories, a
    drive's own)."""
    keep = 1.0 - result.margin
    m, _, jm, vm = mts
    s, _, js, vs = start
    low = result.lower_bound_value
    return {
        "mts": m.name, "start": s.name,
        "mts_value": finite_or_none(vm), "start_value": finite_or_none(vs),
        "mts_vmpe_nrmse_percent": finite_or_none(jm.vmpe_nrmse_percent),
        "start_vmpe_nrmse_percent": finite_or_none(js.vmpe_nrmse_percent),
        "mts_within_limits": bool(jm.worst_use <= keep + 1e-12),
        "start_within_limits": bool(js.worst_use <= keep + 1e-12),
        "share_of_achievable_gain": finite_or_none(
            share_of_achievable_gain(vs, vm, result.optimum_value)),
        "gap_to_lower_bound": finite_or_none(vm - low),
    }
