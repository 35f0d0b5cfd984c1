"""Running a study: every MTS on every record (:func:`run_study`), or every flown run with its
MTS (:func:`run_trial`)."""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..assess import Assessment, assess, prepare_record
from ..errors import CuetuneError
from ..metrics import AXES, axis_indices, resolve_axes
from ..perception import Thresholds
from ..platform import Platform, load_platform
from ..records import FlightRecord, load_record
from ..trial import Run
from ..tuning import MotionTuningSet
from .inputs import Motion, _check_labels, check_ratings, load_motion, record_sha256
from .result import Progress, StudyResult
from .tables import _with_ratings, metrics_row


def _as_record(item: FlightRecord | str | Path, i: int) -> tuple[FlightRecord, Path | None]:
    if isinstance(item, FlightRecord):
        return item, None
    p = Path(item)
    if not p.is_file():
        raise CuetuneError(f"record {i}: file {str(item)!r} not found")
    return load_record(p), p


def assess_motion(record: FlightRecord, m: Motion, platform: Platform,
                  axes: tuple[str, ...], thresholds: Thresholds,
                  prepared: Any | None = None) -> Assessment:
    """One pair assessed with its signals: an MTS by :func:`cuetune.assess.assess` (as a study
    always did, bit for bit), a drive of another family by :func:`cuetune.mda.assess_drive`
    (its trajectory judged by the shared chain: the same :class:`Assessment`)."""
    if isinstance(m, MotionTuningSet):
        return assess(record, m, platform, axes=axes, thresholds=thresholds, signals=True,
                      prepared=prepared)
    from ..mda import assess_drive

    try:
        return assess_drive(record, m, platform, axes=axes, thresholds=thresholds,
                            signals=True, prepared=prepared)
    except CuetuneError as exc:
        raise CuetuneError(f"{m.FAMILY} drive {m.name!r} on record {record.name!r}: "
                           f"{exc}") from None


def _mts_sources(mts_list: Sequence[Motion | str | Path],
                 mts_sources: Sequence[str] | None) -> list[str]:
    """The MTSs' sources for the report: as given, else the preset name, path or MTS name."""
    if mts_sources is not None:
        return list(mts_sources)
    return [m if isinstance(m, str) else (str(m) if isinstance(m, Path) else m.name)
            for m in mts_list]


def _platform(platform: Platform | str | Path,
              platform_source: str | None) -> tuple[Platform, str]:
    """The platform, loaded when a preset name or a file, and its source for the report."""
    plat_src = platform_source or (platform.name if isinstance(platform, Platform)
                                   else str(platform))
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    return plat, plat_src


def _axes(axes: Sequence[str] | None, who: str,
          records: Sequence[FlightRecord] | None = None) -> tuple[str, ...]:
    """The VMPE's axes in :data:`~cuetune.metrics.AXES` order; ``["dominant"]`` resolved on
    ``records`` (:func:`cuetune.metrics.resolve_axes`) when they are given."""
    try:
        names = resolve_axes(axes, records) if records is not None else (
            list(axes) if axes is not None else None)
        idx = axis_indices(names)
    except ValueError as exc:
        raise CuetuneError(f"{who}: {exc}") from None
    return tuple(AXES[i] for i in idx)


def _now() -> str:
    """When the result was made (UTC, ISO 8601, to the second)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def run_study(
    records: Sequence[FlightRecord | str | Path],
    mts_list: Sequence[Motion | str | Path],
    platform: Platform | str | Path = "heliflight-r",
    axes: Sequence[str] | None = None,
    record_labels: Sequence[str] | None = None,
    mts_labels: Sequence[str] | None = None,
    ratings: pd.DataFrame | str | Path | None = None,
    progress: Progress | None = None,
    name: str = "study",
    thresholds: Thresholds | None = None,
    record_sources: Sequence[Path | None] | None = None,
    mts_sources: Sequence[str] | None = None,
    platform_source: str | None = None,
    description: str = "",
    study_path: Path | None = None,
) -> StudyResult:
    """Assess every MTS on every record.

    Parameters
    ----------
    records : sequence of FlightRecord or record file paths
        The conditions.
    mts_list : sequence of MotionTuningSet, MotionDrive, TOML paths or preset names
        Classical washout MTSs or motion drives of any family (:func:`load_motion`): an MTS is
        assessed by :func:`cuetune.assess.assess`, another family by
        :func:`cuetune.mda.assess_drive`, on the same prepared record.
    platform : Platform, TOML path or preset name
    axes : axes in the VMPE and mean correlation (default all six, Eqn 14)
    record_labels, mts_labels : labels (default: record names, MTS names); must be unique
    ratings : DataFrame or CSV path with ``condition, mts, rating, scale``, optional
    progress : callable ``(done, total, message)``, optional
        Called after each pair.
    name : study title
    thresholds : perception thresholds (default SIMONA values)
    record_sources, mts_sources, platform_source, description, study_path :
        Provenance for the report (filled in by :func:`~cuetune.study.load_study`).

    Returns
    -------
    StudyResult

    Raises
    ------
    CuetuneError
        No records or no MTSs, duplicate labels, unknown axes, ratings naming an unknown
        condition or MTS, a record or MTS that does not load.
    """
    if not records:
        raise CuetuneError("study: no records; give at least one record (condition)")
    if not mts_list:
        raise CuetuneError("study: no MTSs; give at least one Motion Tuning Set")
    loaded = [_as_record(r, i) for i, r in enumerate(records, 1)]
    recs = [r for r, _ in loaded]
    sources = list(record_sources) if record_sources is not None else [p for _, p in loaded]
    mtss = [load_motion(m) for m in mts_list]
    msources = _mts_sources(mts_list, mts_sources)
    conds = list(record_labels) if record_labels is not None else [r.name for r in recs]
    mlabels = list(mts_labels) if mts_labels is not None else [m.name for m in mtss]
    if len(conds) != len(recs):
        raise CuetuneError(f"study: {len(conds)} record labels for {len(recs)} records")
    if len(mlabels) != len(mtss):
        raise CuetuneError(f"study: {len(mlabels)} MTS labels for {len(mtss)} MTSs")
    _check_labels(conds, "record")
    _check_labels(mlabels, "MTS")
    plat, plat_src = _platform(platform, platform_source)
    axes_t = _axes(axes, "study", recs)
    rat = check_ratings(ratings, conds, mlabels)
    thr = thresholds or Thresholds()
    assessments, rows = _assess_pairs(recs, conds, mtss, mlabels, plat, axes_t, thr, progress)
    shas = [record_sha256(r, p) for r, p in zip(recs, sources, strict=True)]
    return StudyResult(
        name=name, conditions=conds, mts_labels=mlabels, records=recs, mts=mtss, platform=plat,
        axes=axes_t, assessments=assessments, metrics=_with_ratings(pd.DataFrame(rows), rat),
        ratings=rat, record_sources=sources, record_sha256=shas,
        mts_sources=msources, platform_source=plat_src, thresholds=thr,
        description=description, study_path=study_path, created=_now(),
        runs=[Run(c, None, r, p, h) for c, r, p, h in zip(conds, recs, sources, shas,
                                                          strict=True)],
    )


def _assess_pairs(recs: Sequence[FlightRecord], conds: Sequence[str],
                  mtss: Sequence[Motion], mlabels: Sequence[str], plat: Platform,
                  axes_t: tuple[str, ...], thr: Thresholds, progress: Progress | None,
                  ) -> tuple[dict[tuple[str, str], Assessment], list[dict[str, Any]]]:
    """Assess every MTS on every record, condition by condition: the assessments by
    (condition, MTS label) and the metrics rows (:func:`~cuetune.study.metrics_row`)."""
    total, done = len(recs) * len(mtss), 0
    assessments: dict[tuple[str, str], Assessment] = {}
    rows = []
    for rec, cond in zip(recs, conds, strict=True):
        prep = prepare_record(rec, plat, thr)  # once per record, shared by its MTSs
        for m, lab in zip(mtss, mlabels, strict=True):
            # an MTS's metrics and signals come from one pass of the compiled loop
            a = assess_motion(rec, m, plat, axes_t, thr, prepared=prep)
            assessments[(cond, lab)] = a
            rows.append(metrics_row(cond, lab, a))
            done += 1
            if progress is not None:
                progress(done, total, f"{cond} × {lab}: VMPE {a.vmpe_nrmse_percent:.2f} %")
    return assessments, rows


def run_trial(
    runs: Sequence[Run],
    mts_list: Sequence[Motion | str | Path],
    platform: Platform | str | Path = "heliflight-r",
    axes: Sequence[str] | None = None,
    mts_labels: Sequence[str] | None = None,
    progress: Progress | None = None,
    name: str = "flight trial",
    thresholds: Thresholds | None = None,
    mts_sources: Sequence[str] | None = None,
    platform_source: str | None = None,
    description: str = "",
    study_path: Path | None = None,
) -> StudyResult:
    """Assess every flown run with the MTS it was flown with (Phase III, Figs 18-21).

    Parameters
    ----------
    runs : sequence of Run
        Each with ``condition``, ``mts`` (one of ``mts_labels``), the record and optionally a
        rating and its scale. Every MTS must be flown exactly once in every condition.
    mts_list : the MTSs or drives (MotionTuningSet, MotionDrive, TOML paths or preset names)
    platform, axes, progress, name, thresholds, mts_sources, platform_source, description,
    study_path : as for :func:`run_study`
    mts_labels : labels of ``mts_list`` (default the MTS names); the runs name these

    Returns
    -------
    StudyResult
        ``conditions`` in the order they first appear in ``runs``; ``runs`` as given (in
        condition × MTS order); ratings from the runs.

    Raises
    ------
    CuetuneError
        No runs, a run naming an unknown MTS, a pair flown twice or not at all, a bad rating.
    """
    if not runs:
        raise CuetuneError("trial: no runs; give at least one [[run]]")
    if not mts_list:
        raise CuetuneError("trial: no MTSs; give the MTSs the runs were flown with")
    mtss = [load_motion(m) for m in mts_list]
    mlabels = list(mts_labels) if mts_labels is not None else [m.name for m in mtss]
    if len(mlabels) != len(mtss):
        raise CuetuneError(f"trial: {len(mlabels)} MTS labels for {len(mtss)} MTSs")
    _check_labels(mlabels, "MTS")
    msources = _mts_sources(mts_list, mts_sources)
    conds = list(dict.fromkeys(r.condition for r in runs))
    _check_labels(conds, "condition")
    by = _runs_by_pair(runs, conds, mlabels)
    plat, plat_src = _platform(platform, platform_source)
    axes_t = _axes(axes, "trial")
    thr = thresholds or Thresholds()
    rat = _trial_ratings(by, conds, mlabels)
    ordered = [by[(c, m)] for c in conds for m in mlabels]
    assessments, rows = _assess_runs(ordered, mtss, mlabels, plat, axes_t, thr, progress)
    return StudyResult(
        name=name, conditions=conds, mts_labels=mlabels, records=[r.record for r in ordered],
        mts=mtss, platform=plat, axes=axes_t, assessments=assessments,
        metrics=_with_ratings(pd.DataFrame(rows), rat), ratings=rat,
        record_sources=[r.source for r in ordered],
        record_sha256=[r.sha256 for r in ordered], mts_sources=msources,
        platform_source=plat_src, thresholds=thr, description=description,
        study_path=study_path, created=_now(), runs=ordered,
    )


def _runs_by_pair(runs: Sequence[Run], conds: Sequence[str],
                  mlabels: Sequence[str]) -> dict[tuple[str, str], Run]:
    """The runs by (condition, MTS label): each MTS of ``mlabels`` flown exactly once in each
    condition (a run naming an unknown MTS, a pair flown twice or not at all is refused)."""
    by: dict[tuple[str, str], Run] = {}
    for i, r in enumerate(runs, 1):
        if r.mts not in mlabels:
            raise CuetuneError(f"run {i}: unknown MTS {r.mts!r}; the study's MTSs are "
                               f"{', '.join(mlabels)}")
        if (r.condition, r.mts) in by:
            raise CuetuneError(f"run {i}: a second run of {r.condition!r} with {r.mts!r}; give "
                               "one run per condition and MTS")
        by[(r.condition, r.mts)] = r
    missing = [(c, m) for c in conds for m in mlabels if (c, m) not in by]
    if missing:
        c, m = missing[0]
        raise CuetuneError(f"trial: no run of {c!r} with {m!r} ({len(missing)} pair(s) missing);"
                           " every MTS must be flown in every condition")
    return by


def _trial_ratings(by: dict[tuple[str, str], Run], conds: Sequence[str],
                   mlabels: Sequence[str]) -> pd.DataFrame | None:
    """The rated runs' ratings (``condition, mts, rating, scale``, checked), or ``None``."""
    rated = [{"condition": r.condition, "mts": r.mts, "rating": r.rating, "scale": r.scale,
              "_where": f"run {r.condition!r} × {r.mts!r}"}
             for r in by.values() if r.rating is not None]
    return check_ratings(pd.DataFrame(rated), conds, mlabels) if rated else None


def _assess_runs(ordered: Sequence[Run], mtss: Sequence[Motion],
                 mlabels: Sequence[str], plat: Platform, axes_t: tuple[str, ...],
                 thr: Thresholds, progress: Progress | None,
                 ) -> tuple[dict[tuple[str, str], Assessment], list[dict[str, Any]]]:
    """Assess each run with the MTS it was flown with (filling in a missing ``sha256``): the
    assessments by (condition, MTS label) and the metrics rows."""
    assessments: dict[tuple[str, str], Assessment] = {}
    rows = []
    for done, r in enumerate(ordered, 1):
        mts = mtss[mlabels.index(r.mts)]
        a = assess_motion(r.record, mts, plat, axes_t, thr)
        assessments[(r.condition, r.mts)] = a
        rows.append(metrics_row(r.condition, r.mts, a))
        if not r.sha256:
            r.sha256 = record_sha256(r.record, r.source)
        if progress is not None:
            progress(done, len(ordered), f"{r.condition} × {r.mts}: VMPE "
                                         f"{a.vmpe_nrmse_percent:.2f} %")
    return assessments, rows
