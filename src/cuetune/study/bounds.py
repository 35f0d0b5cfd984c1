"""``U`` and ``L`` in a study: each condition's achievable optimum and lower bound, for the
report's VMPE bars, and each pair's share of the achievable gain.

The study calls the bound (:func:`cuetune.ocp.bound`), never the other way round: the bound
knows nothing of studies (docs/architecture.md, layers)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..assess import assess, prepare_record
from ..ocp import BoundResult, bound, share_of_achievable_gain
from ..platform import Platform
from ..records import FlightRecord
from ..tuning import MotionTuningSet, load_mts
from .inputs import Motion
from .result import StudyResult

#: the MTS the share of the achievable gain is measured from (the bound's default start)
GAIN_REFERENCE = "heliflight-r-baseline"


def add_bounds(result: StudyResult, warn: Callable[[str], None] | None = None,
               reference: MotionTuningSet | str = GAIN_REFERENCE,
               **kwargs: Any) -> tuple[dict[str, float], dict[str, float]]:
    """Compute :func:`cuetune.bound` of every condition into ``result.bounds`` (``U``) and
    ``result.lower_bounds`` (``L``), VMPE [%], and every pair's share of the achievable gain.

    ``U`` starts from the study's best MTS or drive on that condition (lowest VMPE), so that it
    is at most that one's VMPE when it is inside the limits at the margin: a best MTS is the
    bound's start (as it always was); a best drive of another family gives its trajectory
    (``start_trajectory``), with the best classical MTS of the study (else ``reference``) as
    the other start. Only a study whose records serve every MTS (Phase II) has one record per
    condition; a trial's runs are left without (``warn`` says so). ``kwargs`` go to
    :func:`cuetune.bound` (margin, rounds...). A ``U`` that is not inside every limit at the
    margin, or an uncertified ``L``, is left out (``warn`` says so).

    Each row of ``result.metrics`` then gets ``achievable_optimum_vmpe_percent`` (``U``),
    ``lower_bound_vmpe_percent`` (``L``), ``gain_reference_vmpe_percent`` (the VMPE of
    ``reference``, default ``heliflight-r-baseline``, on that record by
    :func:`cuetune.assess.assess`) and ``share_of_achievable_gain``, ``(reference - VMPE) /
    (reference - U)`` (:func:`cuetune.ocp.share_of_achievable_gain`: 1 at ``U``, 0 no better
    than the reference; NaN without a ``U`` or with nothing to gain).

    Returns
    -------
    (dict, dict)
        ``result.bounds`` and ``result.lower_bounds``: condition label to VMPE [%].
    """
    if result.is_trial:
        if warn:
            warn("a trial's runs were flown with different MTSs: no bound is computed")
        return result.bounds, result.lower_bounds
    vmpe = result.pivot("vmpe_nrmse_percent")  # rows MTS labels, columns conditions
    ref = load_mts(reference)
    for cond, rec in zip(result.conditions, result.records, strict=True):
        res = _condition_bound(result, rec, vmpe[cond].to_numpy(float), ref, kwargs)
        if res.within_limits:
            result.bounds[cond] = res.optimum_vmpe_nrmse_percent
        elif warn:
            warn(f"{cond}: no achievable optimum inside every limit at the margin was found; "
                 "it is left out")
        if np.isfinite(res.lower_bound_value):
            result.lower_bounds[cond] = res.lower_bound_value
        elif warn:
            warn(f"{cond}: the lower bound is not certified and is left out")
    _add_shares(result, ref)
    return result.bounds, result.lower_bounds


def _condition_bound(result: StudyResult, rec: FlightRecord, vmpe: np.ndarray,
                     reference: MotionTuningSet, kwargs: dict[str, Any]) -> BoundResult:
    """:func:`cuetune.bound` of one condition, started from its best MTS or drive."""
    best: Motion = result.mts[int(np.nanargmin(vmpe))]
    common = dict(axes=result.axes, thresholds=result.thresholds, **kwargs)
    if isinstance(best, MotionTuningSet):
        return bound(rec, result.platform, mts=best, start=best, **common)
    cwa = [i for i, m in enumerate(result.mts) if isinstance(m, MotionTuningSet)
           and np.isfinite(vmpe[i])]
    start = result.mts[min(cwa, key=lambda i: vmpe[i])] if cwa else reference
    return bound(rec, result.platform, start=start,
                 start_trajectory=_drive_trajectory(best, rec, result.platform, result),
                 **common)


def _drive_trajectory(drive: Any, rec: FlightRecord, platform: Platform,
                      result: StudyResult) -> Any:
    """A non-CWA drive's platform trajectory on a record (the bound's ``start_trajectory``)."""
    from ..mda.score import drive_trajectory

    return drive_trajectory(drive, prepare_record(rec, platform, result.thresholds))


def _add_shares(result: StudyResult, reference: MotionTuningSet) -> None:
    """The ``U``, ``L``, reference and share columns of ``result.metrics`` (see
    :func:`add_bounds`)."""
    ref_v = {c: assess(rec, reference, result.platform, axes=result.axes,
                       thresholds=result.thresholds, signals=False).vmpe_nrmse_percent
             for c, rec in zip(result.conditions, result.records, strict=True)}
    m = result.metrics
    nan = float("nan")
    m["achievable_optimum_vmpe_percent"] = [result.bounds.get(c, nan) for c in m["condition"]]
    m["lower_bound_vmpe_percent"] = [result.lower_bounds.get(c, nan) for c in m["condition"]]
    m["gain_reference_vmpe_percent"] = [ref_v[c] for c in m["condition"]]
    m["share_of_achievable_gain"] = [
        share_of_achievable_gain(ref_v[c], v, result.bounds[c]) if c in result.bounds else nan
        for c, v in zip(m["condition"], m["vmpe_nrmse_percent"], strict=True)]
