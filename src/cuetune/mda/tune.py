"""Tune any family's parameters on records by CMA-ES, with the CWA optimiser's constraint.

The objective is the mean (or worst) VMPE over the records (Eqn 14, or Eqns 10/11 for one
channel's axes), each judged by the shared chain (:mod:`cuetune.mda.score`); the constraint is
the CWA optimiser's (:mod:`cuetune.optimise`): the largest use of any limit, envelope or
actuator stroke, on every record at most ``1 - margin``. A candidate outside it ranks below
every candidate inside it (score ``INFEASIBLE + excess``); a candidate whose design fails (no
stabilising Riccati solution, a diverging trajectory) ranks last. Parameters are searched in the
unit cube of their bounds, on a log scale where :attr:`ParamSpec.log` says so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import kernel as K
from ..assess import check_vmpe_possible, prepare_record
from ..errors import CuetuneError
from ..metrics import AXES, axis_indices, resolve_axes, summarise_sums, worst_margin
from ..optimise import DEFAULT_MARGIN, INFEASIBLE
from ..platform import Platform, load_platform
from ..records import FlightRecord
from .base import MotionDrive
from .registry import load_drive
from .score import drive_trajectory, trajectory_sums


@dataclass
class DriveProblem:
    """A family's parameters on prepared records (see the module docstring)."""

    start: MotionDrive
    preps: list[K.Prepared]
    axes: list[str]
    margin: float = DEFAULT_MARGIN
    robust: str = "mean"
    lo: np.ndarray = field(init=False)
    hi: np.ndarray = field(init=False)
    log: np.ndarray = field(init=False)
    evaluations: int = 0

    def __post_init__(self) -> None:
        self.lo, self.hi = self.start.bounds()
        self.log = self.start.log_scale()

    def decode(self, z: np.ndarray) -> np.ndarray:
        """Parameter vector of a unit-cube point (clipped to the cube)."""
        z = np.clip(np.asarray(z, dtype=float), 0.0, 1.0)
        with np.errstate(divide="ignore"):
            llo, lhi = np.log(np.where(self.log, self.lo, 1.0)), np.log(
                np.where(self.log, self.hi, 1.0))
        lin = self.lo + z * (self.hi - self.lo)
        return np.where(self.log, np.exp(llo + z * (lhi - llo)), lin)

    def encode(self, v: np.ndarray) -> np.ndarray:
        """Unit-cube point of a parameter vector (clipped to the bounds)."""
        v = np.clip(np.asarray(v, dtype=float), self.lo, self.hi)
        span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        lin = (v - self.lo) / span
        with np.errstate(divide="ignore", invalid="ignore"):
            lg = np.log(v / self.lo) / np.log(self.hi / self.lo)
        return np.clip(np.where(self.log, np.nan_to_num(lg), lin), 0.0, 1.0)

    def drive(self, z: np.ndarray, name: str | None = None) -> MotionDrive:
        return self.start.with_values(self.decode(z), name=name)

    def evaluate(self, z: np.ndarray) -> dict[str, float]:
        """Objective, worst limit use, feasibility and score of one unit-cube point."""
        self.evaluations += 1
        try:
            d = self.drive(z)
            objs, uses, rhos = [], [], []
            for prep in self.preps:
                sums, _ = trajectory_sums(drive_trajectory(d, prep), prep)
                s = summarise_sums(sums[None], prep, self.axes)
                objs.append(float(s["vmpe"][0]))
                uses.append(float(worst_margin(s)[0]))
                rhos.append(float(s["correlation_mean"][0]))
        except CuetuneError:
            return {"score": 2 * INFEASIBLE, "objective": np.nan, "use": np.inf,
                    "feasible": False, "correlation": np.nan}
        obj = float(np.mean(objs) if self.robust == "mean" else np.max(objs))
        use = float(np.max(uses))
        limit = 1.0 - self.margin
        feasible = use <= limit and np.isfinite(obj)
        score = (min(obj, 0.5 * INFEASIBLE) if feasible
                 else INFEASIBLE + float(np.nan_to_num(use - limit, nan=1e3, posinf=1e3)))
        return {"score": score, "objective": obj, "use": use, "feasible": feasible,
                "correlation": float(np.mean(rhos))}


@dataclass(frozen=True)
class DriveResult:
    """The best drive found, its scores and the search's history (one row per evaluation)."""

    drive: MotionDrive
    objective: float
    worst_use: float
    feasible: bool
    start_objective: float
    start_use: float
    evaluations: int
    history: list[dict[str, float]]


def make_drive_problem(records: Sequence[FlightRecord], start: MotionDrive | str | Path,
                       platform: Platform | str | Path = "heliflight-r",
                       axes: str | Sequence[str] | None = None, margin: float = DEFAULT_MARGIN,
                       robust: str = "mean") -> DriveProblem:
    """Prepare the records once for a family's search (see :class:`DriveProblem`)."""
    if not records:
        raise CuetuneError("give at least one record to tune on")
    if not 0.0 <= margin < 1.0:
        raise CuetuneError(f"margin {margin} must be in [0, 1) (a fraction of each limit)")
    if robust not in ("mean", "max"):
        raise CuetuneError(f"robust {robust!r}: give 'mean' or 'max'")
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    check_vmpe_possible(records, plat, axes)
    try:
        chosen = [AXES[i] for i in axis_indices(resolve_axes(axes, list(records)))]
    except ValueError as exc:
        raise CuetuneError(str(exc)) from None
    preps = [prepare_record(r, plat) for r in records]
    return DriveProblem(start=load_drive(start), preps=preps, axes=chosen, margin=margin,
                        robust=robust)


def optimise_drive(records: Sequence[FlightRecord], start: MotionDrive | str | Path,
                   platform: Platform | str | Path = "heliflight-r",
                   axes: str | Sequence[str] | None = None, margin: float = DEFAULT_MARGIN,
                   budget: int = 300, seed: int = 0, sigma: float = 0.2, robust: str = "mean",
                   name: str | None = None, polish: float = 0.4,
                   progress: Callable[[int, float], None] | None = None) -> DriveResult:
    """Tune ``start``'s parameters on ``records`` by CMA-ES (see the module docstring).

    Parameters
    ----------
    records : the training records
    start : the drive (or its file or preset) whose parameters and bounds are searched; its
        family decides what is tuned
    margin : every limit use at most ``1 - margin`` on every record
    budget : evaluations (each runs every record)
    seed : CMA-ES seed (the same seed gives the same result)
    sigma : initial step in the unit cube
    polish : share of the budget left to a compass search from CMA-ES's best (one coordinate
        at a time, ±step, the step halved when no move helps): the channels of a family are
        nearly separable and their best weights often sit at a bound, which the compass
        reaches in a few evaluations where CMA-ES in 15-21 dimensions does not
    progress : called with (evaluations, best feasible objective) after each generation

    Returns
    -------
    DriveResult
        The start itself when nothing better inside the limits was found.
    """
    import cma

    prob = make_drive_problem(records, start, platform, axes, margin, robust)
    if budget < 1:
        raise CuetuneError(f"budget {budget}: give at least 1 evaluation")
    z0 = prob.encode(prob.start.vector())
    first = prob.evaluate(z0)
    history = [{**first, "evaluation": 0}]
    best_z, best = z0, first
    dim = len(z0)
    popsize = 4 + int(3 * np.log(dim))
    es = cma.CMAEvolutionStrategy(z0.tolist(), sigma, {
        "bounds": [0.0, 1.0], "seed": seed + 1, "popsize": popsize, "verbose": -9,
        "maxfevals": max(budget - 1, popsize)})
    cma_budget = max(1, int(round(budget * (1.0 - polish))))
    while prob.evaluations < cma_budget and not es.stop():
        zs = es.ask()
        res = [prob.evaluate(np.asarray(z)) for z in zs]
        es.tell(zs, [r["score"] for r in res])
        for z, r in zip(zs, res, strict=True):
            history.append({**r, "evaluation": prob.evaluations})
            if r["score"] < best["score"]:
                best_z, best = np.asarray(z), r
        if progress is not None:
            progress(prob.evaluations, best["objective"] if best["feasible"] else np.nan)
    best_z, best = _compass(prob, best_z, best, budget, history, progress)
    drive = prob.drive(best_z, name=name or f"{prob.start.name}-optimised")
    if best is first:
        drive = prob.start.with_values(prob.start.vector(), name=name or prob.start.name)
    return DriveResult(drive=drive, objective=best["objective"], worst_use=best["use"],
                       feasible=bool(best["feasible"]), start_objective=first["objective"],
                       start_use=first["use"], evaluations=prob.evaluations, history=history)


def _compass(prob: DriveProblem, z: np.ndarray, best: dict[str, float], budget: int,
             history: list[dict[str, float]],
             progress: Callable[[int, float], None] | None) -> tuple[np.ndarray, dict]:
    """Compass search in the unit cube from ``z`` until the budget or a step below 1/256."""
    z = np.clip(np.asarray(z, dtype=float), 0.0, 1.0)
    step = 0.25
    while prob.evaluations < budget and step >= 1.0 / 256:
        moved = False
        for i in range(z.size):
            for sgn in (1.0, -1.0):
                if prob.evaluations >= budget:
                    break
                zt = z.copy()
                zt[i] = np.clip(zt[i] + sgn * step, 0.0, 1.0)
                if zt[i] == z[i]:
                    continue
                r = prob.evaluate(zt)
                history.append({**r, "evaluation": prob.evaluations})
                if r["score"] < best["score"]:
                    z, best, moved = zt, r, True
                    break
        if progress is not None:
            progress(prob.evaluations, best["objective"] if best["feasible"] else np.nan)
        if not moved:
            step *= 0.5
    return z, best


__all__ = ["DriveProblem", "DriveResult", "make_drive_problem", "optimise_drive"]
