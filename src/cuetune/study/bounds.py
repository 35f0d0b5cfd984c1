"""``U`` and ``L`` in a study: each condition's achievable optimum and lower bound, for the
report's VMPE bars.

The study calls the bound (:func:`cuetune.ocp.bound`), never the other way round: the bound
knows nothing of studies (docs/architecture.md, layers)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..ocp import bound
from .result import StudyResult


def add_bounds(result: StudyResult, warn: Callable[[str], None] | None = None,
               **kwargs: Any) -> tuple[dict[str, float], dict[str, float]]:
    """Compute :func:`cuetune.bound` of every condition into ``result.bounds`` (``U``) and
    ``result.lower_bounds`` (``L``), VMPE [%].

    ``U`` starts from the study's best MTS on that condition (lowest VMPE), so that it is at
    most that MTS's VMPE when that MTS is inside the limits at the margin. Only a study whose
    records serve every MTS (Phase II) has one record per condition; a trial's runs are left
    without (``warn`` says so). ``kwargs`` go to :func:`cuetune.bound` (margin, rounds...). A
    ``U`` that is not inside every limit at the margin, or an uncertified ``L``, is left out
    (``warn`` says so).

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
    for cond, rec in zip(result.conditions, result.records, strict=True):
        best = result.mts[int(np.nanargmin(vmpe[cond].to_numpy()))]
        res = bound(rec, result.platform, axes=result.axes, thresholds=result.thresholds,
                    mts=best, start=best, **kwargs)
        if res.within_limits:
            result.bounds[cond] = res.optimum_vmpe_nrmse_percent
        elif warn:
            warn(f"{cond}: no achievable optimum inside every limit at the margin was found; "
                 "it is left out")
        if np.isfinite(res.lower_bound_value):
            result.lower_bounds[cond] = res.lower_bound_value
        elif warn:
            warn(f"{cond}: the lower bound is not certified and is left out")
    return result.bounds, result.lower_bounds
