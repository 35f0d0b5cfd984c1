"""The ladder of a motion drive family: rungs from a start drive to a tuned one, evenly spaced
in VMPE, each inside every limit (what ``cuetune ladder --mts FAMILY-FILE`` writes).

The rungs lie on the straight path from the start to the tuned drive in the family's unit cube
(:class:`cuetune.mda.tune.DriveProblem`: each parameter's search bounds, log scale where
:attr:`cuetune.mda.base.ParamSpec.log`), as :func:`cuetune.mda.tune.optimise_drive` searches
it, the CWA ladder's path (:func:`cuetune.optimise.ladder`) for any family. The path is sampled
at ``samples`` points; each inner rung is the first point after the rung before whose objective
is within :data:`cuetune.optimise.LADDER_TOLERANCE` of a step of its target, found by bisecting
the first bracket of feasible samples around the target. Unlike the CWA ladder, a point of the
path outside the limits is not rescaled (a family has no common "gain" to scale): a bracket
broken by such a point passes the search on to the next one, and a rung that no feasible
point meets is an error that says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import CuetuneError
from ..metrics import VMPE_KINDS, summarise_sums, vmpe_kind
from ..optimise import DEFAULT_MARGIN, LADDER_NAMES, LADDER_TOLERANCE
from ..platform import Platform
from ..records import FlightRecord
from .base import MotionDrive
from .registry import load_drive
from .score import drive_trajectory, trajectory_sums
from .tune import DriveProblem, DriveResult, make_drive_problem, optimise_drive

#: bisection steps of one rung inside its bracket (to 2⁻¹² of the bracket)
BISECTIONS = 12


def _point(prob: DriveProblem, z0: np.ndarray, z1: np.ndarray, a: float) -> dict[str, Any]:
    """The path's point at fraction ``a``: its unit-cube point and :meth:`DriveProblem.evaluate`."""
    z = z0 + a * (z1 - z0)
    return {"a": float(a), "z": z, **prob.evaluate(z)}


def _rung_between(prob: DriveProblem, z0: np.ndarray, z1: np.ndarray,
                  path: list[dict[str, Any]], after: dict[str, Any], target: float,
                  tol: float, rung: int) -> dict[str, Any]:
    """The first feasible point after ``after`` within ``tol`` of ``target`` (bisection of the
    first bracket of feasible points around it; see the module docstring)."""
    pts = [after] + [p for p in path if p["a"] > after["a"]]
    for left, right in zip(pts[:-1], pts[1:], strict=True):
        if not (left["feasible"] and right["feasible"]):
            continue
        if abs(right["objective"] - target) <= tol:
            return right
        if (left["objective"] - target) * (right["objective"] - target) > 0:
            continue
        lo, hi = left, right
        for _ in range(BISECTIONS):
            mid = _point(prob, z0, z1, 0.5 * (lo["a"] + hi["a"]))
            if not mid["feasible"]:
                break  # an infeasible point splits the bracket: try the next one
            if abs(mid["objective"] - target) <= tol:
                return mid
            if (lo["objective"] - target) * (mid["objective"] - target) <= 0:
                hi = mid
            else:
                lo = mid
    raise CuetuneError(
        f"ladder: no point inside the limits on the path from {prob.start.name} to the tuned "
        f"drive meets rung {rung}'s target {target:.4g} (within {tol:.2g}); the path leaves "
        "the limits there: ask for fewer --rungs, or a larger --margin for the tuning")


def _summary(prob: DriveProblem, drive: MotionDrive) -> dict[str, float]:
    """VMPE_NRMSE (Eqn 14) [%] of a rung, the mean (or worst) over the records as the
    objective."""
    vals = []
    for prep in prob.preps:
        sums, _ = trajectory_sums(drive_trajectory(drive, prep), prep)
        vals.append(float(summarise_sums(sums[None], prep, prob.axes)["vmpe_nrmse_percent"][0]))
    return {"vmpe_nrmse_percent": float(np.mean(vals) if prob.robust == "mean"
                                        else np.max(vals))}


def _targets(prob: DriveProblem, first: dict[str, Any], last: dict[str, Any], rungs: int
             ) -> tuple[np.ndarray, float]:
    """Evenly spaced objective targets, once both ends are checked inside the limits and the
    tuned drive better than the start."""
    for which, p in (("start", first), ("tuned drive", last)):
        if not p["feasible"]:
            raise CuetuneError(
                f"the {which} of the ladder uses {100 * p['use']:.1f} % of a platform limit, "
                f"more than the {100 * (1 - prob.margin):.0f} % allowed (lower --margin, or "
                "start from a gentler drive)")
    step = (last["objective"] - first["objective"]) / (rungs - 1)
    if not step < 0:
        raise CuetuneError(f"ladder: the tuned drive ({last['objective']:.4g}) is no better "
                           f"than the start ({first['objective']:.4g}); nothing to spread the "
                           "rungs over")
    return np.linspace(first["objective"], last["objective"], rungs), step


def drive_ladder(records: Sequence[FlightRecord], start: MotionDrive | str | Path,
                 platform: Platform | str | Path = "heliflight-r", rungs: int = 4,
                 optimum: MotionDrive | str | Path | None = None, samples: int = 21,
                 axes: str | Sequence[str] | None = None, margin: float = DEFAULT_MARGIN,
                 robust: str = "mean", budget: int = 300, seed: int = 0,
                 progress: Callable[[int, float], None] | None = None
                 ) -> tuple[list[MotionDrive], pd.DataFrame, DriveResult | None]:
    """``rungs`` drives of ``start``'s family from ``start`` to the tuned one, evenly spaced in
    the objective (the VMPE of the axes' kind), each inside every limit at ``1 - margin``.

    Parameters
    ----------
    records : the training records
    start : the drive (file, preset) the ladder starts from; its bounds span the unit cube
    optimum : the tuned drive of the same family; None: tuned here by
        :func:`cuetune.mda.tune.optimise_drive` (``budget``, ``seed``, ``progress``)
    samples : points of the path evaluated before the rungs are bisected (each runs every
        record)

    Returns
    -------
    (list of drives, table of the rungs, the tuning result or None if ``optimum`` was given)
        The table has per rung ``rung, name, path_fraction, objective, target,
        objective_key, objective_unit, vmpe_kind, spacing_error, vmpe_nrmse_percent,
        correlation_mean, worst_limit_use_percent`` (as the CWA ladder's, without
        ``gain_scale``).
    """
    if rungs < 2:
        raise CuetuneError(f"a ladder needs at least 2 rungs, got {rungs}")
    if samples < 2:
        raise CuetuneError(f"samples {samples}: give at least 2 points of the path")
    start = load_drive(start)
    result = None
    if optimum is None:
        result = optimise_drive(records, start, platform, axes=axes, margin=margin,
                                budget=budget, seed=seed, robust=robust, progress=progress)
        optimum = result.drive
    optimum = load_drive(optimum)
    if optimum.FAMILY != start.FAMILY:
        raise CuetuneError(f"ladder: the tuned drive {optimum.name!r} is of family "
                           f"{optimum.FAMILY!r}, the start {start.name!r} of {start.FAMILY!r}: "
                           "give one family")
    prob = make_drive_problem(records, start, platform, axes, margin, robust)
    z0, z1 = prob.encode(start.vector()), prob.encode(optimum.vector())
    path = [_point(prob, z0, z1, a) for a in np.linspace(0.0, 1.0, samples)]
    targets, step = _targets(prob, path[0], path[-1], rungs)
    picks = [path[0]]
    for i, tgt in enumerate(targets[1:-1], start=2):
        picks.append(_rung_between(prob, z0, z1, path, picks[-1], float(tgt),
                                   abs(step) * LADDER_TOLERANCE, i))
    picks.append(path[-1])
    names = LADDER_NAMES.get(rungs, tuple(f"rung-{i + 1}" for i in range(rungs)))
    key, unit = VMPE_KINDS[vmpe_kind(prob.axes)][:2]
    drives, rows = [], []
    for i, (p, nm) in enumerate(zip(picks, names, strict=True)):
        d = prob.drive(p["z"], name=nm)
        d.description = (f"Rung {i + 1} of {rungs} from {start.name} to {optimum.name} (path "
                         f"fraction {p['a']:.4f} in the unit cube of the {start.FAMILY} "
                         f"family's bounds); {key} over {', '.join(prob.axes)} "
                         f"{p['objective']:.4g} {unit} ({robust} over {len(prob.preps)} "
                         "records)")
        drives.append(d)
        rows.append({"rung": i + 1, "name": nm, "path_fraction": p["a"],
                     "objective": p["objective"], "target": float(targets[i]),
                     "objective_key": key, "objective_unit": unit,
                     "vmpe_kind": vmpe_kind(prob.axes),
                     "spacing_error": (p["objective"] - targets[i]) / step + 0.0,
                     **_summary(prob, d), "correlation_mean": p["correlation"],
                     "worst_limit_use_percent": 100.0 * p["use"]})
    if not all(math.isfinite(r["objective"]) for r in rows):
        raise CuetuneError("ladder: a rung's objective is not finite (see the drive's notes)")
    return drives, pd.DataFrame(rows), result


__all__ = ["drive_ladder"]
