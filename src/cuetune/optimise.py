"""Find the Motion Tuning Set that minimises VMPE inside the platform's limits.

The search runs over the free subset of the 16 tuned coefficients (``k`` and ``wn`` of the 8
channels), each mapped to the unit interval (linearly for gains, logarithmically for break
frequencies, which span decades). Every candidate population is evaluated in one call of the
compiled batch loop per record (:func:`cuetune.kernel.evaluate_batch`).

Constraints hold on every record: the peak use of every envelope limit (displacement, velocity,
acceleration of each DOF) and of every actuator's stroke must stay at or below ``1 - margin``.
Infeasible candidates are ranked behind every feasible one (a constant offset plus their worst
violation), so the search is pulled into the feasible set first and then optimises within it.

Methods: the start is evaluated first; the polish's share of the budget is set aside (80
evaluations per free coefficient, at most a fifth); differential evolution
(``scipy.optimize.differential_evolution``, vectorised) or CMA-ES (``cma``) runs on half of the
rest, then CMA-ES with a small step from the best three distinct candidates on the other half
(it follows an active constraint boundary), then a batched pattern-search polish; what a phase
leaves unused goes to the next, and what the converged polish leaves to small CMA-ES restarts
from the best, each polished. The budget counts every evaluation of every phase and is never
exceeded (:func:`_plan`). For a given seed the result is reproducible (the batch loop is
deterministic).

Two things keep the compiled loop busy on what matters (a search spends nearly all its time
there): the CMA-ES strategies of the local phase run in lockstep, their generations scored in
one batch; and a candidate beyond the limits on one of the two records that the most
candidates have gone beyond so far is not run on the other records (the worst record decides
feasibility, so it is infeasible whatever they give; :meth:`Problem.evaluate` with
``prune``; ``bench_optimise.py`` measures what that saves).

References
----------
Seed paper, Eqns 10, 11 (channel RMSE objectives) and 14 (VMPE_NRMSE), Phase II.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from . import kernel as K
from .assess import Assessment, assess, prepare_record
from .errors import CuetuneError
from .metrics import (
    AXES,
    DOFS,
    KINDS,
    VMPE_KINDS,
    axis_indices,
    resolve_axes,
    summarise_sums,
    vmpe_kind,
    worst_margin,
)
from .platform import Platform, load_platform
from .records import FlightRecord
from .tuning import (
    CHANNELS,
    ROTATIONAL,
    TILT,
    TRANSLATIONAL,
    TUNED_INDEX,
    TUNED_NAMES,
    MotionTuningSet,
    load_mts,
)

OBJECTIVES = {
    "vmpe": ("vmpe_nrmse_percent", "%"),
    "rmse-translational": ("vmpe_rmse_translational", "m/s^2"),
    "rmse-rotational": ("vmpe_rmse_rotational", "deg/s"),
}
METHODS = ("de", "cmaes")
ROBUST = ("mean", "max")
#: offset that ranks every infeasible candidate behind every feasible one
INFEASIBLE = 1.0e6
#: default share of every limit kept free: at most 95 % of every envelope and stroke limit
DEFAULT_MARGIN = 0.05
LADDER_NAMES = {4: ("benign", "intermediate", "responsive", "optimised")}
#: a ladder's rungs meet their evenly spaced objective targets to within this fraction of the
#: step between two rungs (the path is bisected until they do)
LADDER_TOLERANCE = 0.02
#: the channels that cue each axis: a rotational axis its rotational channel, a translational
#: axis its translational channel and, for surge and sway, the tilt coordination that
#: sustains it (``--free dominant``)
AXIS_CHANNELS: dict[str, tuple[str, ...]] = {
    "surge": ("surge", "tilt_pitch"), "sway": ("sway", "tilt_roll"), "heave": ("heave",),
    "roll": ("roll",), "pitch": ("pitch",), "yaw": ("yaw",),
}

Progress = Callable[[int, int, float, bool], None]


def dominant_channels(axes: Sequence[str]) -> list[str]:
    """The MTS channels of ``axes`` (:data:`AXIS_CHANNELS`), in :data:`CHANNELS` order."""
    chosen = {c for a in axes for c in AXIS_CHANNELS[a]}
    return [c for c in CHANNELS if c in chosen]


def free_names(free: str | Sequence[str] = "all",
               dominant: Sequence[str] | None = None) -> list[str]:
    """Tuned coefficients left free by ``free``.

    ``"all"``, ``"gains"`` (every ``k``), ``"frequencies"`` (every ``wn``), channel names
    (``surge`` ... ``tilt_roll``), channel groups (``translational``, ``rotational``, ``tilt``),
    coefficient names (``surge.k``) or ``"dominant"``: the channels of the ``dominant`` axes
    (:func:`dominant_channels`; as Jones et al. varied only the dominant axis); a list
    combines them.
    """
    items = [free] if isinstance(free, str) else list(free)
    if not items:
        raise CuetuneError("nothing to optimise: give --free all|gains|frequencies|CHANNEL...")
    groups = {"translational": TRANSLATIONAL, "rotational": ROTATIONAL, "tilt": TILT}
    chosen: set[str] = set()
    for item in items:
        for part in str(item).split(","):
            part = part.strip()
            if part == "dominant":
                if not dominant:
                    raise CuetuneError("--free dominant needs the records' dominant_axes")
                chosen.update(f"{c}.{p}" for c in dominant_channels(dominant) for p in ("k", "wn"))
            elif part == "all":
                chosen.update(TUNED_NAMES)
            elif part == "gains":
                chosen.update(n for n in TUNED_NAMES if n.endswith(".k"))
            elif part == "frequencies":
                chosen.update(n for n in TUNED_NAMES if n.endswith(".wn"))
            elif part in groups:
                chosen.update(n for n in TUNED_NAMES if n.split(".")[0] in groups[part])
            elif part in CHANNELS:
                chosen.update((f"{part}.k", f"{part}.wn"))
            elif part in TUNED_NAMES:
                chosen.add(part)
            else:
                raise CuetuneError(
                    f"--free {part!r}: not all, dominant, gains, frequencies, a channel "
                    f"({', '.join(CHANNELS)}), a group (translational, rotational, tilt) or a "
                    "coefficient such as surge.k"
                )
    return [n for n in TUNED_NAMES if n in chosen]


@dataclass
class Problem:
    """The optimisation problem on a set of prepared records (see :func:`make_problem`)."""

    preps: list[K.Prepared]
    records: list[FlightRecord]
    platform: Platform
    start: MotionTuningSet
    names: list[str]
    lo: np.ndarray
    hi: np.ndarray
    objective: str = "vmpe"
    axes: list[str] | None = None
    robust: str = "mean"
    margin: float = DEFAULT_MARGIN
    #: the statistic over the records that the limit constraint holds: None for the worst
    #: record, else this quantile of the records' peak uses (:func:`limit_statistic`)
    limit_quantile: float | None = None
    evaluations: int = 0
    base_params: np.ndarray = field(init=False)
    _idx: np.ndarray = field(init=False)
    _log: np.ndarray = field(init=False)
    #: per record, how many candidates went beyond the limits on it (:meth:`_prune_order`)
    _beyond: np.ndarray = field(init=False)

    @property
    def objective_key(self) -> str:
        """Summary key of the objective: for ``"vmpe"`` the VMPE of the axes' kind (Eqn 10, 11
        or 14, :func:`cuetune.metrics.vmpe_kind`)."""
        if self.objective == "vmpe":
            return VMPE_KINDS[vmpe_kind(self.axes)][0]
        return OBJECTIVES[self.objective][0]

    @property
    def objective_unit(self) -> str:
        """Unit of the objective: ``"%"``, ``"m/s^2"`` or ``"deg/s"``."""
        if self.objective == "vmpe":
            return VMPE_KINDS[vmpe_kind(self.axes)][1]
        return OBJECTIVES[self.objective][1]

    def __post_init__(self) -> None:
        self.base_params = self.start.to_params()
        pos = [TUNED_NAMES.index(n) for n in self.names]
        self._idx = TUNED_INDEX[pos]
        self._log = np.array([n.endswith(".wn") for n in self.names])
        self._beyond = np.zeros(len(self.preps))

    @property
    def dim(self) -> int:
        return len(self.names)

    # unit cube <-> coefficients (log scale for frequencies)
    def decode(self, z: np.ndarray) -> np.ndarray:
        z = np.clip(np.atleast_2d(z), 0.0, 1.0)
        lin = self.lo + z * (self.hi - self.lo)
        with np.errstate(divide="ignore", invalid="ignore"):  # log of a zero gain bound
            lg = np.exp(np.log(self.lo) + z * (np.log(self.hi) - np.log(self.lo)))
        return np.where(self._log, lg, lin)

    def encode(self, values: np.ndarray) -> np.ndarray:
        v = np.atleast_2d(values)
        span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        lin = (v - self.lo) / span
        with np.errstate(divide="ignore", invalid="ignore"):
            lspan = np.where(self.hi > self.lo, np.log(self.hi) - np.log(self.lo), 1.0)
            lg = (np.log(v) - np.log(self.lo)) / lspan
        return np.clip(np.where(self._log, lg, lin), 0.0, 1.0)

    def params(self, z: np.ndarray) -> np.ndarray:
        """Kernel parameter vectors ``(P, N_PARAMS)`` for unit-cube points ``z`` ``(P, dim)``."""
        vals = self.decode(z)
        p = np.tile(self.base_params, (vals.shape[0], 1))
        p[:, self._idx] = vals
        return p

    def mts(self, z: np.ndarray, name: str) -> MotionTuningSet:
        """The MTS of one unit-cube point."""
        return self.start.with_tuned(dict(zip(self.names, self.decode(z)[0], strict=True)),
                                     name=name)

    def evaluate(self, z: np.ndarray, prune: bool = False) -> dict[str, np.ndarray]:
        """Objective, constraint use and penalised score of a population ``z`` ``(P, dim)``.

        ``prune`` (the search's scoring; worst-record limits only): the records run in three
        stages, the record that the most candidates have gone beyond so far, then the second,
        then the rest together, and a candidate beyond the limits on a stage's record is not
        run on the later stages. It is infeasible whatever they give (the worst record decides),
        and its penalty is its excess on the records run (a lower bound of the full one);
        its ``objective`` is NaN. Each other candidate is scored exactly as without
        ``prune``. With a limit quantile every candidate runs on every record.
        """
        params = self.params(z)
        n_rec, n_cand = len(self.preps), len(params)
        rows = {k: np.full((n_rec, n_cand), np.nan) for k in ("obj", "use", "vmpe", "rho")}
        limit = 1.0 - self.margin
        if prune and n_rec > 1 and self.limit_quantile is None:
            order = self._prune_order()
            alive = np.ones(n_cand, bool)
            # the two records most often beyond first, one at a time, then the rest together
            for stage in ([order[0]], [order[1]], order[2:]):
                self._fill(rows, stage, params, alive)
                for i in stage:
                    alive &= rows["use"][i] <= limit
        else:
            self._fill(rows, list(range(n_rec)), params, np.ones(n_cand, bool))
        self.evaluations += n_cand
        complete = ~np.isnan(rows["use"]).any(axis=0)
        obj = np.full(n_cand, np.nan)
        if complete.any():
            o = rows["obj"][:, complete]
            obj[complete] = o.mean(axis=0) if self.robust == "mean" else o.max(axis=0)
        use = np.full(n_cand, np.nan)
        use[complete] = limit_statistic(rows["use"][:, complete], self.limit_quantile)
        use[~complete] = np.nanmax(rows["use"][:, ~complete], axis=0)
        feasible = (use <= limit) & np.isfinite(obj)
        # a feasible score stays below INFEASIBLE even when the objective is absurd (an axis
        # the record hardly moves makes its NRMSE huge), so feasible always ranks first
        score = np.where(feasible, np.minimum(obj, 0.5 * INFEASIBLE),
                         INFEASIBLE + np.nan_to_num(use - limit, nan=1e3, posinf=1e3))
        with np.errstate(invalid="ignore"):
            self._beyond += np.nansum(rows["use"] > limit, axis=1)
        return {"score": score, "objective": obj, "use": use, "feasible": feasible,
                "vmpe": _nanmean_rows(rows["vmpe"]), "correlation": _nanmean_rows(rows["rho"]),
                "pruned": ~complete}

    def _fill(self, rows: dict[str, np.ndarray], recs: list[int], params: np.ndarray,
              which: np.ndarray) -> None:
        """Run the candidates ``which`` on the records ``recs`` (one call: the blocks of
        every record share the threads) and put their summaries into ``rows``."""
        if not recs or not which.any():
            return
        # the score needs no counts of samples beyond a limit
        sums = K.evaluate_records(params[which], [self.preps[i] for i in recs], counts=False)
        for i, m in zip(recs, sums, strict=True):
            s = summarise_sums(m, self.preps[i], self.axes)
            rows["obj"][i, which] = s[self.objective_key]
            rows["use"][i, which] = worst_margin(s)
            rows["vmpe"][i, which] = s["vmpe_nrmse_percent"]
            rows["rho"][i, which] = s["correlation_mean"]

    def _prune_order(self) -> list[int]:
        """The records, the one the most candidates went beyond the limits on first (ties: the
        order given): the record a pruned evaluation runs every candidate on."""
        return sorted(range(len(self.preps)), key=lambda i: -self._beyond[i])


def _nanmean_rows(x: np.ndarray) -> np.ndarray:
    """Mean over the records (rows) of what was run; NaN where nothing was."""
    n = np.sum(~np.isnan(x), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.nansum(x, axis=0) / np.maximum(n, 1), np.nan)


def limit_statistic(uses: np.ndarray, quantile: float | None = None) -> np.ndarray:
    """The records' peak limit uses ``(R, P)`` reduced to the one the constraint holds ``(P,)``.

    ``quantile=None`` takes the worst record. A quantile ``q`` takes the smallest record use
    that at least a share ``q`` of the records do not exceed (the empirical distribution's
    inverse, the ``ceil(q N)``-th smallest; never an interpolation below a record's value):
    with 20 records and ``q = 0.95`` the second-worst, so one record in 20 may go beyond.
    """
    uses = np.asarray(uses, dtype=float)
    if quantile is None or uses.shape[0] == 1:
        return np.max(uses, axis=0)
    return np.quantile(uses, quantile, axis=0, method="inverted_cdf")


def _check_quantile(q: float | None) -> None:
    if q is not None and not (0.5 <= q <= 1.0):
        raise CuetuneError(f"--limit-quantile {q}: must be in [0.5, 1] (the share of the "
                           "training flights that must stay inside the limits; 1 = every one)")


def _common_rate(records: Sequence[FlightRecord], warn: Callable[[str], None] | None
                 ) -> list[FlightRecord]:
    rates = [r.rate_hz for r in records]
    rate = rates[0]
    out = []
    for r in records:
        if abs(r.rate_hz - rate) > 1e-6 * rate:
            if warn:
                warn(f"{r.name}: resampled from {r.rate_hz:.6g} Hz to {rate:.6g} Hz, the rate "
                     f"of {records[0].name}")
            r = r.resample(rate)
        out.append(r)
    return out


def make_problem(
    records: Sequence[FlightRecord],
    start: MotionTuningSet | str = "heliflight-r-baseline",
    platform: Platform | str = "heliflight-r",
    free: str | Sequence[str] = "all",
    objective: str = "vmpe",
    axes: str | Sequence[str] | None = None,
    robust: str = "mean",
    margin: float = DEFAULT_MARGIN,
    bounds: dict[str, tuple[float, float]] | None = None,
    warn: Callable[[str], None] | None = None,
    limit_quantile: float | None = None,
) -> Problem:
    """Validate the inputs and prepare every record once (see :func:`optimise`)."""
    if not records:
        raise CuetuneError("no records to optimise on: give at least one flight record")
    if objective not in OBJECTIVES:
        raise CuetuneError(f"unknown objective {objective!r}; choose {', '.join(OBJECTIVES)}")
    if robust not in ROBUST:
        raise CuetuneError(f"unknown robust mode {robust!r}; choose mean or max")
    if not (0.0 <= margin < 1.0):
        raise CuetuneError(f"margin {margin} must be in [0, 1) (a fraction of each limit)")
    _check_quantile(limit_quantile)
    try:
        ax = [AXES[i] for i in axis_indices(resolve_axes(axes, records))]
    except ValueError as exc:
        raise CuetuneError(str(exc)) from None
    if objective == "rmse-translational" and not any(a in AXES[:3] for a in ax):
        raise CuetuneError("objective rmse-translational needs a translational axis in --axes")
    if objective == "rmse-rotational" and not any(a in AXES[3:] for a in ax):
        raise CuetuneError("objective rmse-rotational needs a rotational axis in --axes")
    start = load_mts(start)
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    frees = [free] if isinstance(free, str) else list(free)
    wants_dominant = any(p.strip() == "dominant" for f in frees for p in str(f).split(","))
    names = free_names(free, resolve_axes("dominant", records) if wants_dominant else None)
    lo_all, hi_all = start.tuned_bounds()
    for key, (lo, hi) in (bounds or {}).items():
        if key not in TUNED_NAMES:
            raise CuetuneError(f"bounds: unknown coefficient {key!r}")
        if not lo <= hi:
            raise CuetuneError(f"bounds of {key}: min {lo} > max {hi}")
        i = TUNED_NAMES.index(key)
        lo_all[i], hi_all[i] = lo, hi
    sel = [TUNED_NAMES.index(n) for n in names]
    lo, hi = lo_all[sel], hi_all[sel]
    for n, a, b in zip(names, lo, hi, strict=True):
        if not a <= b:
            raise CuetuneError(f"bounds of {n}: min {a} > max {b}")
        if n.endswith(".wn") and a <= 0:
            raise CuetuneError(f"bounds of {n}: a frequency bound must be > 0 rad/s")
    x0 = start.tuned_vector()[sel]
    outside = [(n, v, a, b) for n, v, a, b in zip(names, x0, lo, hi, strict=True)
               if not a - 1e-12 <= v <= b + 1e-12]
    if outside:
        n, v, a, b = outside[0]
        raise CuetuneError(
            f"start MTS {start.name!r}: {n} = {v:g} is outside its bounds [{a:g}, {b:g}]; "
            "widen the [bounds] table of the MTS file or start from another set"
        )
    recs = _common_rate(list(records), warn)
    preps = [prepare_record(r, plat) for r in recs]
    return Problem(preps=preps, records=recs, platform=plat, start=start, names=names, lo=lo,
                   hi=hi, objective=objective, axes=ax, robust=robust, margin=margin,
                   limit_quantile=limit_quantile)


@dataclass
class OptimiseResult:
    """Best MTS (always within every limit), its start, the history, before/after assessments."""

    best: MotionTuningSet
    start: MotionTuningSet
    problem: Problem
    history: pd.DataFrame
    evaluations: int
    seconds: float
    before: list[Assessment]
    after: list[Assessment]
    method: str
    seed: int
    #: the search was stopped early (``stop`` set); ``best`` is the best within limits so far
    interrupted: bool = False

    def bounds_table(self) -> pd.DataFrame:
        """The free coefficients: ``name, start, best, lower, upper, at_bound``.

        ``at_bound`` is ``"lower"`` or ``"upper"`` where the best value lies within
        :data:`AT_BOUND_TOLERANCE` of the search interval's end (in the search's own scale:
        linear for gains, logarithmic for frequencies), else ``""``: the optimum may lie
        beyond that bound, and the bound, not the record, decided the value.
        """
        return bounds_table(self.problem, self.best)

    def at_bound(self) -> dict[str, str]:
        """``{coefficient: "lower" | "upper"}`` for the free coefficients at a bound."""
        t = self.bounds_table()
        return {r["name"]: r["at_bound"] for _, r in t.iterrows() if r["at_bound"]}

    def table(self) -> pd.DataFrame:
        """Before/after per record: VMPE, mean correlation, per-axis NRMSE, limit use."""
        rows = []
        for b, a in zip(self.before, self.after, strict=True):
            for tag, x in (("start", b), ("best", a)):
                d = x.to_dict()
                row: dict[str, Any] = {"record": x.record.name, "mts": tag,
                                       "vmpe_nrmse_percent": d["vmpe_nrmse_percent"],
                                       "correlation_mean": d["correlation_mean"]}
                for ax in AXES:
                    row[f"nrmse_{ax}_percent"] = d["axes"][ax]["nrmse_percent"]
                row["worst_limit_use_percent"] = 100.0 * float(worst_margin(
                    {k: np.asarray(v)[None] for k, v in x.summary.items()})[0])
                row["max_stroke_use_percent"] = d["actuators"]["max_stroke_use_percent"]
                row["within_limits"] = d["within_limits"]
                rows.append(row)
        return pd.DataFrame(rows)


#: a coefficient within this share (0.5 %) of its search interval (unit cube) of an end is at
#: a bound (the search stops short of a bound by its last step, not at it)
AT_BOUND_TOLERANCE = 5e-3


def bounds_table(prob: Problem, mts: MotionTuningSet) -> pd.DataFrame:
    """The free coefficients of ``prob`` for ``mts``, with their bounds and ``at_bound``."""
    sel = [TUNED_NAMES.index(n) for n in prob.names]
    z = prob.encode(mts.tuned_vector()[sel])[0]
    start = prob.start.tuned_vector()[sel]
    best = mts.tuned_vector()[sel]
    rows = []
    for i, n in enumerate(prob.names):
        span = prob.hi[i] > prob.lo[i]
        where = ("lower" if span and z[i] <= AT_BOUND_TOLERANCE else
                 "upper" if span and z[i] >= 1.0 - AT_BOUND_TOLERANCE else "")
        rows.append({"name": n, "start": float(start[i]), "best": float(best[i]),
                     "lower": float(prob.lo[i]), "upper": float(prob.hi[i]), "at_bound": where})
    return pd.DataFrame(rows)


def _pattern_search(prob: Problem, z: np.ndarray, f: float, budget: int,
                    step: float = 0.05, min_step: float = 2e-4,
                    batch: Callable[[np.ndarray], np.ndarray] | None = None
                    ) -> tuple[np.ndarray, float]:
    """Batched compass search from ``z``: all 2·dim neighbours evaluated in one call.

    Uses at most ``budget`` evaluations (whole steps of 2·dim); ``batch`` scores a population
    (default: the penalised score of :meth:`Problem.evaluate`).
    """
    score = batch or (lambda c: prob.evaluate(c)["score"])
    used = 0
    eye = np.eye(prob.dim)
    while step >= min_step and used + 2 * prob.dim <= budget:
        cand = np.clip(np.vstack([z + step * eye, z - step * eye]), 0.0, 1.0)
        sc = score(cand)
        used += len(cand)
        i = int(np.argmin(sc))
        if sc[i] < f - 1e-12 * max(1.0, abs(f)):
            z, f = cand[i], float(sc[i])
        else:
            step *= 0.5
    return z, f


class _Spent(Exception):
    """Internal: the evaluation budget is used up."""


class _Stopped(Exception):
    """Internal: the caller asked the search to stop (``stop`` was set)."""


class SearchInterrupted(Exception):
    """The search was stopped before it found any MTS within the limits (nothing to keep)."""


def _plan(budget: int, dim: int, polish: bool) -> tuple[int, int, int]:
    """Split ``budget - 1`` (the start takes one) into global, local and polish evaluations."""
    rest = budget - 1
    pol = min(80 * dim, rest // 5) if polish else 0
    glob = (rest - pol) // 2
    return glob, rest - pol - glob, pol


def _de_shape(glob: int, dim: int) -> tuple[int, int] | None:
    """``(popsize, maxiter)`` of a DE run that evaluates at most ``glob`` candidates, or None.

    scipy evaluates ``max(5, popsize·dim)`` members per generation, ``maxiter + 1`` times.
    """
    popsize = 8 if glob >= 8 * dim * 10 else 5
    while popsize > 1 and 2 * max(5, popsize * dim) > glob:
        popsize -= 1
    members = max(5, popsize * dim)
    if 2 * members > glob:
        return None
    return popsize, glob // members - 1


def optimise(
    records: Sequence[FlightRecord],
    start: MotionTuningSet | str = "heliflight-r-baseline",
    platform: Platform | str = "heliflight-r",
    method: str = "de",
    budget: int = 20000,
    seed: int = 0,
    free: str | Sequence[str] = "all",
    objective: str = "vmpe",
    axes: str | Sequence[str] | None = None,
    robust: str = "mean",
    margin: float = DEFAULT_MARGIN,
    bounds: dict[str, tuple[float, float]] | None = None,
    polish: bool = True,
    name: str | None = None,
    progress: Progress | None = None,
    warn: Callable[[str], None] | None = None,
    stop: threading.Event | None = None,
    limit_quantile: float | None = None,
) -> OptimiseResult:
    """Search the MTS that minimises VMPE within the platform's limits on every record.

    Parameters
    ----------
    records : flight records (conditions); at different rates they are resampled to the first's
    start : starting MTS (preset or file); its fixed settings (damping, ``wb``, limiters, tilt
        rate limit) are kept, and its ``[bounds]`` table sets the search bounds
    platform : platform preset or file
    method : ``"de"`` (differential evolution) or ``"cmaes"``
    budget : the most MTS evaluations (each on every record) of the whole search: the start,
        the global phase, the CMA-ES refinement and the pattern-search polish together; the
        search uses nearly all of it
    seed : random seed (same seed, same result)
    free : coefficients to tune, see :func:`free_names` (``"dominant"``: the channels of the
        records' dominant axes)
    objective : ``"vmpe"`` (the VMPE of the axes' kind: Eqn 10 in m/s² or Eqn 11 in deg/s for
        axes of one channel, Eqn 14 in % for both), ``"rmse-translational"`` (Eqn 10, m/s²) or
        ``"rmse-rotational"`` (Eqn 11, deg/s) over ``axes``
    axes : axes entering the objective (default all six), or ``"dominant"`` (the records'
        ``meta["dominant_axes"]``, which must agree)
    robust : combine the records' objectives by their ``"mean"`` or their worst (``"max"``)
    margin : keep every limit use at or below ``1 - margin`` (fraction; default 0.05, i.e.
        at most 95 % of every envelope and stroke limit)
    bounds : override bounds per coefficient, ``{"surge.k": (0.1, 0.8)}``
    polish : finish with a batched pattern search
    limit_quantile : the statistic over the records that the limit constraint holds
        (:func:`limit_statistic`): None (default) for the worst record, else a quantile in
        [0.5, 1] of the records' peak uses. The worst of ``N`` flights is exceeded by a new
        flight with probability ``1/(N+1)`` only for an MTS chosen without those flights
        (:func:`cuetune.validation.exceedance_probability`); a tuned MTS fits them, so judge it
        on validation flights
    progress : ``progress(evaluations_done, budget, best_score, feasible)`` after each batch
        (``evaluations_done <= budget``)
    stop : when this event is set (e.g. on Ctrl-C), the search ends after the batch running;
        the result then holds the best MTS within the limits so far and ``interrupted`` is
        True

    Returns
    -------
    OptimiseResult

    Raises
    ------
    CuetuneError
        Bad input (no records, start outside bounds, min > max, budget < 1...), or no feasible
        MTS was found (the message names the limit that could not be met).
    SearchInterrupted
        ``stop`` was set before any MTS within the limits was found.
    """
    if method not in METHODS:
        raise CuetuneError(f"unknown method {method!r}; choose de or cmaes")
    if not isinstance(budget, int | np.integer) or budget < 1:
        raise CuetuneError(f"budget must be a positive number of evaluations, got {budget!r}")
    budget = int(budget)
    prob = make_problem(records, start, platform, free, objective, axes, robust, margin, bounds,
                        warn, limit_quantile)
    search = _Search(prob, budget, progress, stop)
    glob, _, pol = _plan(budget, prob.dim, polish)
    interrupted = False
    try:
        search.batch(search.z0[None, :])  # the start is always a candidate, and always the first
        # global phase, then CMA-ES from the best distinct candidates with a small step (it
        # follows an active constraint boundary, which a compass search cannot), then a
        # pattern search; evaluations a phase leaves unused go to the next one
        _global_phase(search, method, seed, glob)
        _local_phase(search, seed, budget - pol)
        if polish:
            _polish_phase(search, seed)
    except _Stopped:
        interrupted = True
    except _Spent:
        pass
    return _finish(search, records, method, seed, name, interrupted)


class _Search:
    """The bookkeeping of one search: the budget, the best candidate, the global phase's pool,
    the phase running and the history (one row per evaluated batch)."""

    def __init__(self, prob: Problem, budget: int, progress: Progress | None,
                 stop: threading.Event | None) -> None:
        self.prob, self.budget, self.progress, self.stop = prob, budget, progress, stop
        self.t0 = time.perf_counter()
        self.z0 = prob.encode(
            prob.start.tuned_vector()[[TUNED_NAMES.index(n) for n in prob.names]])[0]
        self.hist: list[dict[str, Any]] = []
        self.best_z, self.best_score = self.z0, math.inf
        self.pool: list[tuple[float, np.ndarray]] = []  # (score, z) of the global phase
        self.phase = {"name": "start", "end": budget}
        self.first_eval = prob.evaluations

    def used(self) -> int:
        """Evaluations of this search so far."""
        return self.prob.evaluations - self.first_eval

    def batch(self, z: np.ndarray) -> np.ndarray:
        """Score a population; never past the phase's end nor the budget (the rest: +inf)."""
        z = np.atleast_2d(z)
        room = min(self.phase["end"], self.budget) - self.used()
        if room <= 0:
            raise _Spent
        score = np.full(len(z), math.inf)
        n = min(len(z), room)
        res = self.prob.evaluate(z[:n], prune=True)
        score[:n] = res["score"]
        i = int(np.argmin(res["score"]))
        if res["score"][i] < self.best_score:
            self.best_z, self.best_score = z[i].copy(), float(res["score"][i])
        if self.phase["name"] == "global":
            self.pool.extend(zip(res["score"].tolist(), z[:n], strict=True))
        self._record(res)
        if self.progress:
            self.progress(self.used(), self.budget, self.best_score,
                          self.best_score < INFEASIBLE)
        if self.stop is not None and self.stop.is_set():
            raise _Stopped
        return score

    def _record(self, res: dict[str, np.ndarray]) -> None:
        """One history row for the batch just evaluated."""
        feas = res["feasible"]
        best = self.best_score
        self.hist.append({
            "evaluations": self.used(),
            "seconds": time.perf_counter() - self.t0,
            "best_score": best,
            "best_objective": best if best < INFEASIBLE else math.nan,
            "batch_best_objective": float(np.min(res["objective"][feas])) if feas.any()
            else math.nan,
            "feasible_fraction": float(np.mean(feas)),
            "phase": self.phase["name"],
        })

    def cma_run(self, z_start: np.ndarray, sigma: float, n_evals: int, popsize: int,
                cseed: int) -> Any:
        """CMA-ES from ``z_start`` on at most ``n_evals`` evaluations (whole generations)."""
        return self.cma_runs([z_start], sigma, n_evals, popsize, [cseed])[0]

    def cma_runs(self, starts: Sequence[np.ndarray], sigma: float, n_each: int, popsize: int,
                 seeds: Sequence[int]) -> list[Any]:
        """One CMA-ES from each start, at most ``n_each`` evaluations each (whole
        generations), stepped in lockstep: the generations of every strategy still running
        are scored in one batch (fewer, larger calls of the compiled loop). Each strategy's
        path is the one it would take alone: it sees only its own candidates' scores."""
        import cma

        self.phase["end"] = min(self.budget, self.used() + n_each * len(starts))
        ess = [cma.CMAEvolutionStrategy(z, sigma, {
            "bounds": [0.0, 1.0], "seed": cs, "popsize": popsize, "verbose": -9,
            "maxfevals": n_each, "tolfun": 0.0, "tolx": 1e-9})
            for z, cs in zip(starts, seeds, strict=True)]
        spent = [0] * len(ess)
        while True:
            live = [i for i, es in enumerate(ess)
                    if not es.stop() and n_each - spent[i] >= popsize]
            if not live or self.phase["end"] - self.used() < popsize * len(live):
                return ess
            xs = {i: ess[i].ask() for i in live}
            scores = self.batch(np.concatenate([np.asarray(xs[i]) for i in live]))
            for j, i in enumerate(live):
                ess[i].tell(xs[i], scores[j * popsize:(j + 1) * popsize].tolist())
                spent[i] += popsize


def _global_phase(search: _Search, method: str, seed: int, glob: int) -> None:
    """Differential evolution or CMA-ES over the whole unit cube on ``glob`` evaluations."""
    dim = search.prob.dim
    search.phase.update(name="global", end=search.used() + glob)
    try:
        if method == "de":
            shape = _de_shape(glob, dim)
            if shape is not None:
                from scipy.optimize import differential_evolution

                differential_evolution(
                    lambda x: search.batch(x.T), bounds=[(0.0, 1.0)] * dim, vectorized=True,
                    updating="deferred", popsize=shape[0], maxiter=shape[1], seed=seed,
                    polish=False, tol=0.0, atol=0.0, x0=search.z0, init="latinhypercube",
                    mutation=(0.5, 1.0), recombination=0.7,
                )
        else:
            popsize = max(8, 4 + 3 * dim // 2)
            es = search.cma_run(search.z0, 0.3, glob, popsize, seed + 1)
            search.pool.append((math.inf, np.asarray(es.result.xfavorite)))
    except _Spent:
        pass


def _local_starts(search: _Search) -> list[np.ndarray]:
    """The best candidate and up to two more of the global pool, each more than 0.05 (unit
    cube, max norm) from the starts before, best first."""
    pool = search.pool
    order = sorted(range(len(pool)), key=lambda i: pool[i][0])
    starts = [search.best_z.copy()]
    for i in order:
        if len(starts) >= 3:
            break
        cand = pool[i][1]
        if min(np.max(np.abs(cand - z)) for z in starts) > 0.05:
            starts.append(cand)
    return starts


def _local_phase(search: _Search, seed: int, local_end: int) -> None:
    """CMA-ES with a small step from each local start, sharing the evaluations up to
    ``local_end`` evenly (the strategies run in lockstep, :meth:`_Search.cma_runs`)."""
    search.phase["name"] = "cmaes"
    starts = _local_starts(search)
    dim = search.prob.dim
    n = (local_end - search.used()) // len(starts)
    if n >= 2 * dim:
        search.cma_runs(starts, 0.05, n, 2 * dim, [seed + 101 + k for k in range(len(starts))])


def _polish_phase(search: _Search, seed: int) -> None:
    """Pattern search from the best, then what is left on small CMA-ES restarts from the
    best, each polished, until a polish gains nothing or the budget is spent."""
    dim, budget = search.prob.dim, search.budget
    k = 0
    while True:
        before = search.used()
        left = budget - search.used()
        reserve = min(80 * dim, left // 3) if k else left
        if k and left - reserve >= 2 * dim:
            search.cma_run(search.best_z.copy(), 0.02, left - reserve, 2 * dim, seed + 201 + k)
        search.phase.update(name="polish", end=budget)
        search.best_z, search.best_score = _pattern_search(
            search.prob, search.best_z, search.best_score, budget - search.used(),
            batch=search.batch)
        k += 1
        if search.used() == before or budget - search.used() < 2 * dim:
            break


def _finish(search: _Search, records: Sequence[FlightRecord], method: str, seed: int,
            name: str | None, interrupted: bool) -> OptimiseResult:
    """The result of a finished (or stopped) search: the best MTS, described, and the
    records assessed with the start and with it."""
    prob, used = search.prob, search.used()
    z_best, f_best = search.best_z, search.best_score
    seconds = time.perf_counter() - search.t0
    if f_best >= INFEASIBLE:
        if interrupted:
            raise SearchInterrupted(
                f"interrupted after {used} evaluations, before any MTS within the limits "
                "was found")
        raise CuetuneError(_infeasible_message(prob, z_best))
    best_mts = prob.mts(z_best[None, :], name or f"{prob.start.name}-optimised")
    best_mts = best_mts.model_copy(update={"description": (
        f"Optimised by cuetune from {prob.start.name!r} on "
        f"{', '.join(r.name for r in records)} ({method}, seed {seed}, {used} "
        f"evaluations{', interrupted' if interrupted else ''}; objective {prob.objective} over "
        f"{', '.join(prob.axes)}, {prob.robust} over the records; every limit within "
        f"{100 * (1 - prob.margin):.0f} % on {_limit_words(prob)})")})
    pairs = list(zip(prob.records, prob.preps, strict=True))
    before = [assess(r, prob.start, prob.platform, axes=prob.axes, signals=False, prepared=p)
              for r, p in pairs]
    after = [assess(r, best_mts, prob.platform, axes=prob.axes, signals=False, prepared=p)
             for r, p in pairs]
    return OptimiseResult(best=best_mts, start=prob.start, problem=prob,
                          history=pd.DataFrame(search.hist),
                          evaluations=used, seconds=seconds, before=before,
                          after=after, method=method, seed=seed, interrupted=interrupted)


def _limit_words(prob: Problem) -> str:
    """Which records the limit constraint holds on, in words."""
    n = len(prob.preps)
    if prob.limit_quantile is None or n == 1:
        return "every record" if n > 1 else "the record"
    return f"the {100 * prob.limit_quantile:g} % quantile of the {n} records"


def _infeasible_message(prob: Problem, z: np.ndarray) -> str:
    """Name the limit the best candidate still exceeds (the one the search could not meet)."""
    params = prob.params(z[None, :])
    worst_use, worst_what = 0.0, ""
    for prep in prob.preps:
        s = summarise_sums(K.evaluate_batch(params, prep), prep, prob.axes)
        env, leg = s["env_use"][0], s["leg_use"][0]
        d, k = np.unravel_index(int(np.argmax(env)), env.shape)
        for use, what in ((float(env[d, k]), f"{DOFS[d]} {KINDS[k]}"),
                          (float(np.max(leg)), f"actuator {int(np.argmax(leg)) + 1} stroke")):
            if use > worst_use:
                worst_use, worst_what = use, what
    return (f"no MTS within the limits was found: the best candidate still uses "
            f"{100 * worst_use:.0f} % of the {worst_what} limit (allowed "
            f"{100 * (1 - prob.margin):.0f} %); loosen the bounds, free more coefficients, "
            "lower --margin or raise --budget")


# ----------------------------------------------------------------------------------------------
def ladder(
    records: Sequence[FlightRecord],
    start: MotionTuningSet | str = "heliflight-r-baseline",
    platform: Platform | str = "heliflight-r",
    rungs: int = 4,
    optimum: MotionTuningSet | None = None,
    samples: int = 201,
    **optimise_kwargs: Any,
) -> tuple[list[MotionTuningSet], pd.DataFrame, OptimiseResult | None]:
    """N feasible MTSs from the start to the optimum with evenly spaced VMPE.

    The rungs lie on the straight path from the start to the optimum in the search space of
    the free coefficients (gains linear, frequencies logarithmic; every other coefficient stays
    at the start's value, so ``free="dominant"`` moves only the channels of the records'
    dominant axes); where that line leaves the limits between two feasible ends, its points
    have their free gains scaled down until they are inside (:func:`_path`; the table's
    ``gain_scale``, 1 on the line itself). The objective's targets are evenly spaced between
    the start's and the optimum's; the path is sampled densely in one batch and each rung is
    the first feasible point after the rung before whose objective is within
    :data:`LADDER_TOLERANCE` of a step (``|objective - target| <= 0.02 |step|``) of its
    target, found by narrowing the first
    sampled bracket of the target (an error if none meets it). The objective is the VMPE of
    the axes' kind (:func:`cuetune.metrics.vmpe_kind`) unless ``objective`` says otherwise.
    For ``rungs = 4`` they are named benign, intermediate, responsive, optimised.

    ``optimise_kwargs`` go to :func:`optimise` (``margin`` defaults to :data:`DEFAULT_MARGIN`
    there too: every rung uses at most 95 % of every limit); with ``stop`` set during the
    search the ladder is built on the best MTS so far (``result.interrupted``).

    Returns
    -------
    (list of MTS, table of the rungs, the optimisation result or None if ``optimum`` was given)
        The table has per rung ``rung, name, path_fraction, gain_scale, objective`` (in
        ``objective_unit``), ``target``, ``objective_key``, ``vmpe_kind``, ``spacing_error``
        (``(objective - target) / step``), ``vmpe_nrmse_percent``, ``correlation_mean`` and
        ``worst_limit_use_percent``.
    """
    if rungs < 2:
        raise CuetuneError(f"a ladder needs at least 2 rungs, got {rungs}")
    prob, optimum, result = _ladder_problem(records, start, platform, optimum, optimise_kwargs)
    sel = [TUNED_NAMES.index(n) for n in prob.names]
    z0 = prob.encode(prob.start.tuned_vector()[sel])[0]
    z1 = prob.encode(optimum.tuned_vector()[sel])[0]
    alpha = np.linspace(0.0, 1.0, samples)
    zpath, res = _path(prob, z0, z1, alpha)
    targets, step = _ladder_targets(prob, res, rungs)
    names = LADDER_NAMES.get(rungs, tuple(f"rung-{i + 1}" for i in range(rungs)))
    # each rung: the first feasible crossing of its target after the rung before, bisected
    # until the objective is within LADDER_TOLERANCE of a step from the target
    picks: list[tuple[float, dict[str, float], np.ndarray]] = [
        (0.0, _row(res, 0), zpath[0])]
    for tgt in targets[1:-1]:
        prev = (picks[-1][0], picks[-1][1]["objective"])
        picks.append(_rung_on_path(prob, z0, z1, alpha, zpath, res, prev, float(tgt),
                                   abs(step) * LADDER_TOLERANCE))
    picks.append((1.0, _row(res, samples - 1), zpath[-1]))
    out = []
    rows = []
    for i, (pick, nm) in enumerate(zip(picks, names, strict=True)):
        mts, row = _rung(prob, optimum, rungs, i, pick, nm, float(targets[i]), step)
        out.append(mts)
        rows.append(row)
    return out, pd.DataFrame(rows), result


def _ladder_problem(records: Sequence[FlightRecord], start: MotionTuningSet | str,
                    platform: Platform | str, optimum: MotionTuningSet | None,
                    optimise_kwargs: dict[str, Any]
                    ) -> tuple[Problem, MotionTuningSet, OptimiseResult | None]:
    """The ladder's problem and optimum: optimised here (``optimum`` None) or as given."""
    if optimum is None:
        result = optimise(records, start, platform, **optimise_kwargs)
        return result.problem, result.best, result
    keep = {k: optimise_kwargs[k] for k in ("free", "objective", "axes", "robust", "margin",
                                             "bounds", "warn", "limit_quantile")
            if k in optimise_kwargs}
    return make_problem(records, start, platform, **keep), optimum, None


def _ladder_targets(prob: Problem, res: dict[str, np.ndarray], rungs: int
                    ) -> tuple[np.ndarray, float]:
    """The rungs' evenly spaced objective targets and the step between two, once both ends
    of the path are checked to be feasible and the optimum better than the start."""
    feas = res["feasible"]
    if not feas[0] or not feas[-1]:
        which = "start" if not feas[0] else "optimum"
        raise CuetuneError(
            f"the {which} of the ladder uses {100 * res['use'][0 if which == 'start' else -1]:.1f}"
            f" % of a platform limit, more than the {100 * (1 - prob.margin):.0f} % allowed "
            "(lower --margin, or start from a gentler MTS)")
    v = res["objective"]
    targets = np.linspace(v[0], v[-1], rungs)
    step = (v[-1] - v[0]) / (rungs - 1)
    if not step < 0:
        raise CuetuneError(
            f"ladder: the optimum ({v[-1]:.4g} {prob.objective_unit}) is no better than the "
            f"start ({v[0]:.4g}); nothing to spread the rungs over"
        )
    return targets, step


def _rung(prob: Problem, optimum: MotionTuningSet, rungs: int, i: int,
          pick: tuple[float, dict[str, float], np.ndarray], nm: str, target: float,
          step: float) -> tuple[MotionTuningSet, dict[str, Any]]:
    """Rung ``i``'s MTS (described) and its row of the ladder's table."""
    a, r, z = pick
    mts = prob.mts(z[None, :], nm)
    scaled = (f", free gains x {r['gain_scale']:.4f} to stay inside the limits"
              if r["gain_scale"] < 1.0 else "")
    mts = mts.model_copy(update={"description": (
        f"Rung {i + 1} of {rungs} from {prob.start.name} to {optimum.name} "
        f"(path fraction {a:.4f}{scaled}; free {', '.join(prob.names)}); {prob.objective_key} "
        f"over {', '.join(prob.axes)} {r['objective']:.4g} {prob.objective_unit} "
        f"({prob.robust} over {len(prob.preps)} records)")})
    row = {"rung": i + 1, "name": nm, "path_fraction": float(a),
           "gain_scale": r["gain_scale"],
           "objective": r["objective"], "target": target,
           "objective_key": prob.objective_key, "objective_unit": prob.objective_unit,
           "vmpe_kind": vmpe_kind(prob.axes),
           # + 0.0: a rung on its target over a falling step is -0.0 otherwise
           "spacing_error": (r["objective"] - target) / step + 0.0
           if step != 0 else 0.0,
           "vmpe_nrmse_percent": r["vmpe"],
           "correlation_mean": r["correlation"],
           "worst_limit_use_percent": 100.0 * r["use"]}
    return mts, row


def _row(res: dict[str, np.ndarray], j: int) -> dict[str, float]:
    return {k: float(res[k][j]) for k in ("objective", "vmpe", "correlation", "use",
                                          "gain_scale")}


def _scale_gains(prob: Problem, z: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Unit-cube points ``z`` (P, dim) with their free gains ``k`` times ``scale`` (P,), kept
    at or above their lower bounds."""
    vals = prob.decode(z)
    gains = np.array([n.endswith(".k") for n in prob.names])
    vals = np.where(gains, np.maximum(vals * scale[:, None], prob.lo), vals)
    return prob.encode(vals)


def _path(prob: Problem, z0: np.ndarray, z1: np.ndarray, alpha: np.ndarray, rounds: int = 4
          ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Points of the ladder's path at fractions ``alpha`` and their evaluation.

    The path is the straight line from ``z0`` to ``z1``; where a point of it goes beyond the
    limits (the limit use is no convex function of the coefficients, and with many records
    the worst of them can peak between two feasible ends), its free gains are scaled down by
    ``s`` until it is inside (``s`` from the use, a few rounds). Points inside keep ``s = 1``,
    so a feasible line is the line itself; ``s`` is continuous where the line crosses the
    limit. Returns the points (P, dim) and :meth:`Problem.evaluate`'s dict with
    ``gain_scale`` added.
    """
    line = z0 + alpha[:, None] * (z1 - z0)
    z = line.copy()
    res = {k: np.array(v, copy=True) for k, v in prob.evaluate(z).items()}
    scale = np.ones(len(alpha))
    limit = 1.0 - prob.margin
    ends = (alpha <= 0.0) | (alpha >= 1.0)  # the start and the optimum are as given
    for _ in range(rounds):
        bad = ~res["feasible"] & np.isfinite(res["use"]) & (res["use"] > limit) & ~ends
        if not bad.any():
            break
        scale[bad] *= 0.998 * limit / res["use"][bad]
        z[bad] = _scale_gains(prob, line[bad], scale[bad])
        rb = prob.evaluate(z[bad])
        for k in res:
            res[k][bad] = rb[k]
    res["gain_scale"] = scale
    return z, res


def _rung_on_path(prob: Problem, z0: np.ndarray, z1: np.ndarray, alpha: np.ndarray,
                  zpath: np.ndarray, res: dict[str, np.ndarray], after: tuple[float, float],
                  target: float, tol: float, per_round: int = 8, rounds: int = 12
                  ) -> tuple[float, dict[str, float], np.ndarray]:
    """Path fraction, metrics and point of the first feasible point of the path (:func:`_path`)
    after ``after = (fraction, objective)`` whose objective is within ``tol`` of ``target``.

    The first pair of consecutive feasible samples that brackets the target is narrowed,
    ``per_round`` points per batch, until a point meets the tolerance (the objective is
    continuous along the path, so a bracket holds a crossing); a bracket broken by an
    infeasible point passes the search on to the next one.
    """
    v, feas = res["objective"], res["feasible"]
    later = alpha > after[0]
    pts = [(after[0], after[1], True, None)] + [
        (float(alpha[j]), float(v[j]), bool(feas[j]), j) for j in np.flatnonzero(later)]
    closest = math.inf
    for (a_l, f_l, ok_l, _), (a_r, f_r, ok_r, j_r) in zip(pts[:-1], pts[1:], strict=True):
        if not (ok_l and ok_r):
            continue
        if abs(f_r - target) <= tol:
            return a_r, _row(res, j_r), zpath[j_r]
        if (f_l - target) * (f_r - target) > 0:
            continue
        for _ in range(rounds):
            a = np.linspace(a_l, a_r, per_round + 2)[1:-1]
            zb, r = _path(prob, z0, z1, a)
            ok, f = r["feasible"], r["objective"]
            err = np.where(ok, np.abs(f - target), np.inf)
            closest = min(closest, float(err.min()))
            hit = np.flatnonzero(err <= tol)
            if hit.size:
                return float(a[hit[0]]), _row(r, int(hit[0])), zb[hit[0]]
            grid = [(a_l, f_l, True)] + list(zip(a, f, ok, strict=True)) + [(a_r, f_r, True)]
            nxt = next(((g0, g1) for g0, g1 in zip(grid[:-1], grid[1:], strict=True)
                        if g0[2] and g1[2] and (g0[1] - target) * (g1[1] - target) <= 0), None)
            if nxt is None:
                break  # an infeasible point splits the bracket: try the next one
            (a_l, f_l, _), (a_r, f_r, _) = nxt
    raise CuetuneError(
        f"ladder: no feasible MTS on the path from the start to the optimum meets the rung "
        f"target {target:.4g} {prob.objective_unit} within {tol:.2g} (closest "
        f"{closest:.2g} off); try fewer rungs or another optimum"
    )
