"""The study's tables: the flat metrics row of a pair (``metrics.csv``), the ratings' columns and
correlations, and the content of ``metrics.json``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from .. import __version__
from ..assess import RMSE_UNITS, Assessment
from ..metrics import AXES, DOFS, KINDS, NEAR_LIMIT_PERCENT, finite_or_none, vmpe_kind
from ..provenance import versions
from ..records import _jsonable
from ..trial import RATING_BANDS, RATING_SCALES, Run, control_ranges, station_keeping
from .result import StudyResult


def rating_correlations(vmpe: np.ndarray, rating: np.ndarray) -> dict[str, float | None]:
    """Pearson and Spearman correlation of VMPE against rating (``None`` when undefined).

    Returns ``{"n", "pearson_r", "pearson_p", "spearman_rho", "spearman_p"}``; correlations need
    at least three pairs and some spread in both.
    """
    from scipy import stats

    ok = np.isfinite(vmpe) & np.isfinite(rating)
    v, r = np.asarray(vmpe)[ok], np.asarray(rating)[ok]
    out: dict[str, float | None] = {"n": int(ok.sum()), "pearson_r": None, "pearson_p": None,
                                    "spearman_rho": None, "spearman_p": None}
    if v.size >= 3 and np.ptp(v) > 0 and np.ptp(r) > 0:
        pr = stats.pearsonr(v, r)
        sr = stats.spearmanr(v, r)
        out.update(pearson_r=float(pr.statistic), pearson_p=float(pr.pvalue),
                   spearman_rho=float(sr.statistic), spearman_p=float(sr.pvalue))
    return out



def limit_status(peak_use_percent: float | None, within_limits: bool = True) -> str:
    """``"beyond"`` (a limit exceeded), ``"near"`` (peak use above
    :data:`~cuetune.metrics.NEAR_LIMIT_PERCENT`, 90 %) or ``"inside"``."""
    if not within_limits or (peak_use_percent is not None and peak_use_percent > 100.0):
        return "beyond"
    if peak_use_percent is not None and peak_use_percent > NEAR_LIMIT_PERCENT:
        return "near"
    return "inside"


def metrics_row(condition: str, mts: str, a: Assessment) -> dict[str, Any]:
    """The flat metrics of one pair (the columns of ``metrics.csv`` and ``metrics.json``).

    Units are in the column names: RMSE in m/s² (surge, sway, heave) or deg/s (roll, pitch,
    yaw), NRMSE and uses in percent (100 = at the limit), times in s. ``axes_excluded`` names
    the axes left out of the NRMSE VMPE (:func:`cuetune.metrics.excluded_axes`; "" if none).
    ``max_limit_use_percent``
    is the largest use of any envelope limit or of the actuator stroke, ``limit_status`` its
    flag (:func:`limit_status`).
    """
    d = a.to_dict()
    row: dict[str, Any] = {
        "condition": condition, "mts": mts,
        "vmpe_nrmse_percent": d["vmpe_nrmse_percent"],
        "vmpe": d["vmpe"],  # of the study's kind (StudyResult.vmpe_kind), in its unit
        "correlation_mean": d["correlation_mean"],
        "vmpe_rmse_translational_m_s2": d["vmpe_rmse_translational_m_s2"],
        "vmpe_rmse_rotational_deg_s": d["vmpe_rmse_rotational_deg_s"],
        # the axes the NRMSE mean leaves out (cuetune.metrics.excluded_axes), comma-separated
        "axes_excluded": ", ".join(e["axis"] for e in d["axes_excluded"]),
    }
    for ax in AXES:
        v = d["axes"][ax]
        unit = RMSE_UNITS[ax].replace("/", "_").replace("^", "")
        row[f"rmse_{ax}_{unit}"] = v["rmse"]
        row[f"nrmse_{ax}_percent"] = v["nrmse_percent"]
        row[f"correlation_{ax}"] = v["correlation"]
        row[f"time_above_threshold_{ax}_s"] = v["time_above_threshold_s"]
    for dof in DOFS:
        for kind in KINDS:
            row[f"envelope_{dof}_{kind}_use_percent"] = d["envelope"][dof][f"{kind}_use_percent"]
    row["max_stroke_use_percent"] = d["actuators"]["max_stroke_use_percent"]
    for i, u in enumerate(d["actuators"]["stroke_use_percent"], 1):
        row[f"leg{i}_stroke_use_percent"] = u
    row["envelope_time_beyond_s"] = d["envelope"]["time_beyond_s"]
    row["stroke_time_beyond_s"] = d["actuators"]["time_beyond_s"]
    row["within_limits"] = d["within_limits"]
    uses = [row[f"envelope_{dof}_{kind}_use_percent"] for dof in DOFS for kind in KINDS]
    uses.append(row["max_stroke_use_percent"])
    finite = [float(u) for u in uses if u is not None and math.isfinite(float(u))]
    peak = max(finite) if finite else None
    row["max_limit_use_percent"] = peak
    row["limit_status"] = limit_status(peak, d["within_limits"])
    return row


def _with_ratings(metrics: pd.DataFrame, rat: pd.DataFrame | None) -> pd.DataFrame:
    """Add a ``rating_<SCALE>`` column per scale that has ratings (NaN for unrated pairs)."""
    if rat is not None and len(rat):
        for scale in RATING_SCALES:
            sub = rat[rat["scale"] == scale]
            if len(sub):
                look = {(r.condition, r.mts): r.rating for r in sub.itertuples()}
                metrics[f"rating_{scale}"] = [look.get((c, m), np.nan) for c, m in
                                              zip(metrics["condition"], metrics["mts"],
                                                  strict=True)]
    return metrics


def run_summary(run: Run) -> dict[str, Any]:
    """What ``metrics.json`` says about one run: provenance, rating, MTE 2 numbers.

    ``station_keeping`` (:func:`cuetune.trial.station_keeping`, m and s) and
    ``control_range_percent`` (:func:`cuetune.trial.control_ranges`, % of travel) are ``None``
    when the record lacks the columns.
    """
    where = f"record {run.record.name!r} ({run.condition})"
    return {
        "condition": run.condition,
        "mts": run.mts,
        "kind": run.kind,
        "record": run.record.name,
        "source": str(run.source) if run.source is not None else None,
        "sha256": run.sha256,
        "rating": run.rating,
        "scale": run.scale,
        "station_keeping": station_keeping(run.record, where),
        "control_range_percent": control_ranges(run.record, where),
    }


def ratings_summary(result: StudyResult) -> dict[str, Any]:
    """Per rating scale: the correlations of VMPE with the rating and the bands used."""
    out: dict[str, Any] = {}
    m = result.metrics
    for scale in RATING_SCALES:
        col = f"rating_{scale}"
        if col not in m:
            continue
        c = rating_correlations(m["vmpe_nrmse_percent"].to_numpy(float), m[col].to_numpy(float))
        out[scale] = {"correlations": c,
                      "bands": [{"lowest": lo, "highest": hi, "meaning": t}
                                for lo, hi, t in RATING_BANDS[scale]]}
    return out


def metrics_json(result: StudyResult) -> dict[str, Any]:
    """The content of ``metrics.json``: study facts, one flat row per condition × MTS, the runs
    (trajectory and control numbers of MTE 2), the ratings' correlations with VMPE and each
    condition's dominant axes."""
    rows = []
    for rec in result.metrics.to_dict(orient="records"):
        rows.append({k: (finite_or_none(v) if isinstance(v, float) else _jsonable(v))
                     for k, v in rec.items()})
    dom = {}
    for c in result.conditions:
        axes, shares, src = result.dominant_axes(c)
        dom[c] = {"axes": axes, "source": src, "share": shares}
    return {
        "study": result.name,
        "cuetune_version": __version__,
        "versions": versions(),
        "created": result.created,
        "platform": result.platform.name,
        "axes_in_vmpe": list(result.axes),
        "vmpe_kind": vmpe_kind(result.axes),
        "conditions": list(result.conditions),
        "mts": list(result.mts_labels),
        # the motion drive family of each MTS label: "cwa" (classical washout), "optimal",
        # "adaptive", "mpc" (cuetune.mda); every row is judged by the same chain
        "mts_family": dict(zip(result.mts_labels, result.families, strict=True)),
        "kind": "flight trial" if result.is_trial else "records × MTSs",
        "near_limit_percent": NEAR_LIMIT_PERCENT,
        "units": {"rmse_translational": "m/s²", "rmse_rotational": "deg/s",
                  "nrmse": "percent", "use": "percent of the limit", "time": "s",
                  "correlation": "-", "station_keeping": "m (durations in s)",
                  "control_range": "percent of the control's travel"},
        "rows": rows,
        "runs": [_jsonable(run_summary(r)) for r in result.runs],
        "ratings": _jsonable(ratings_summary(result)),
        "dominant_axes": _jsonable(dom),
        # assess's notes on each pair: an axis whose NRMSE normaliser is unreliable feeds the
        # headline VMPE all the same, so the reader must see them (issue 20)
        "notes": result.notes(),
        "phase_vmpe": [{k: (finite_or_none(v) if isinstance(v, float) else _jsonable(v))
                        for k, v in r.items()} for r in result.phase_vmpe()],
    }
