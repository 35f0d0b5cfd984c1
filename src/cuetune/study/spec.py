"""A study's specification (:class:`StudySpec`): the study file's parser (:func:`load_study`)
and the study that ``cuetune study`` names on its command line (:func:`study_spec`)."""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import CuetuneError
from ..metrics import axis_indices, is_dominant
from ..platform import Platform, load_platform
from ..record_options import RecordOptions
from ..records import FlightRecord
from ..trial import Run, check_rating
from .inputs import Motion, _check_labels, _read_ratings, check_ratings, load_motion
from .result import Progress, StudyResult
from .run import run_study, run_trial

_STUDY_KEYS = {"name", "description", "platform", "axes", "ratings", "record", "mts", "run",
               "scale"}
_RUN_KEYS = {"record", "mts", "condition", "rating", "scale"}
_MTS_KEYS = {"source", "label", "ratings"}


@dataclass
class StudySpec:
    """A study as read from a file: everything loaded and checked, nothing computed yet.

    Attributes
    ----------
    name : str
    records : list of FlightRecord
        The conditions, in file order.
    record_labels : list of str
    record_sources : list of Path or None
        The record files (``None`` for records built in memory).
    mts : list of MotionTuningSet or MotionDrive
        Classical washout MTSs, or motion drives of another family (:func:`load_motion`).
    mts_labels : list of str
    mts_sources : list of str
        Preset names or MTS files, as resolved.
    platform : Platform
    platform_source : str
    axes : list of str or None
        Axes in the VMPE and mean correlation (``None`` = all six).
    ratings : DataFrame or None
        Columns ``condition, mts, rating, scale`` (labels already checked).
    path : Path or None
        The study file.
    runs : list of Run or None
        A flight trial's runs (then ``records`` is empty).
    """

    name: str
    records: list[FlightRecord]
    record_labels: list[str]
    record_sources: list[Path | None]
    mts: list[Motion]
    mts_labels: list[str]
    mts_sources: list[str]
    platform: Platform
    platform_source: str
    axes: list[str] | None = None
    ratings: pd.DataFrame | None = None
    path: Path | None = None
    description: str = ""
    runs: list[Run] | None = None

    def run(self, progress: Progress | None = None) -> StudyResult:
        """Assess every record × MTS pair (see :func:`run_study`), or every flown run with its
        MTS (see :func:`run_trial`)."""
        if self.runs:
            return run_trial(self.runs, self.mts, self.platform, axes=self.axes,
                             mts_labels=self.mts_labels, progress=progress, name=self.name,
                             mts_sources=self.mts_sources, platform_source=self.platform_source,
                             description=self.description, study_path=self.path)
        return run_study(self.records, self.mts, self.platform, axes=self.axes,
                         record_labels=self.record_labels, mts_labels=self.mts_labels,
                         ratings=self.ratings, progress=progress, name=self.name,
                         record_sources=self.record_sources, mts_sources=self.mts_sources,
                         platform_source=self.platform_source, description=self.description,
                         study_path=self.path)


def _resolve(base: Path, source: str) -> Path:
    p = Path(source).expanduser()
    return p if p.is_absolute() else base / p


def load_study(path: str | Path, default_platform: str = "heliflight-r",
               record_options: RecordOptions | None = None,
               warn: Callable[[str], None] | None = None) -> StudySpec:
    """Read a study file (TOML, see :mod:`cuetune.study`); load every record and MTS.

    Parameters
    ----------
    path : the study file
    default_platform : platform preset or file used when the study file names none
    record_options : how to read the records (the command line's); each ``[[record]]``
        table's own keys (``start_s``, ``pilot_offset_m``...) win over them
    warn : called with each loader note

    Raises
    ------
    CuetuneError
        Missing or bad file, unknown key, no records or no MTSs, a record or MTS that does not
        load (the message names the study file, the entry and the source), duplicate labels, a
        ratings file naming an unknown condition or MTS.
    """
    path = Path(path)
    data = _read_study_toml(path)
    recs_raw, mts_raw, runs_raw = _study_tables(path, data)
    records, rlabels, rsources = _load_record_tables(path, recs_raw, record_options, warn)
    mtss, mlabels, msources, rating_frames = _load_mts_tables(path, mts_raw)
    if "ratings" in data:
        rating_frames.insert(0, _read_ratings(_resolve(path.parent, str(data["ratings"])),
                                              str(path)))
    _check_labels(rlabels, "record")
    _check_labels(mlabels, "MTS")
    runs = (_load_runs(path, runs_raw, data.get("scale"), mlabels, record_options, warn)
            if runs_raw else None)
    if runs and rating_frames:
        raise CuetuneError(f"{path}: a flight trial's ratings go into its [[run]] tables "
                           "(rating = ..., scale = ...), not into ratings files")
    platform, plat_resolved = _load_study_platform(path, data, default_platform)
    axes = data.get("axes")
    if axes is not None:
        if not isinstance(axes, list):
            raise CuetuneError(f"{path}: axes must be a list such as [\"roll\", \"pitch\"]")
        _check_axes(axes, str(path))
    ratings = None
    if rating_frames:
        ratings = check_ratings(pd.concat(rating_frames, ignore_index=True), rlabels, mlabels)
    return StudySpec(name=str(data.get("name", path.stem)), records=records,
                     record_labels=rlabels, record_sources=rsources, mts=mtss, mts_labels=mlabels,
                     mts_sources=msources, platform=platform, platform_source=plat_resolved,
                     axes=axes, ratings=ratings, path=path,
                     description=str(data.get("description", "")), runs=runs)


def _read_study_toml(path: Path) -> dict[str, Any]:
    """The study file's TOML content, its top-level keys checked against ``_STUDY_KEYS``."""
    if path.is_dir():
        raise CuetuneError(f"{path}: is a folder; give the study file (TOML) inside it")
    if not path.is_file():
        raise CuetuneError(f"{path}: study file not found")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise CuetuneError(f"{path}: cannot read study file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CuetuneError(f"{path}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - _STUDY_KEYS)
    if unknown:
        raise CuetuneError(f"{path}: unknown key {unknown[0]!r}; known: "
                           f"{', '.join(sorted(_STUDY_KEYS))}")
    return data


def _study_tables(path: Path, data: dict[str, Any]) -> tuple[Any, Any, Any]:
    """The ``[[record]]``, ``[[mts]]`` and ``[[run]]`` tables: records or runs (not both), and
    at least one MTS."""
    recs_raw = data.get("record", [])
    mts_raw = data.get("mts", [])
    runs_raw = data.get("run", [])
    if runs_raw and recs_raw:
        raise CuetuneError(f"{path}: a study has [[record]] tables (records that serve every "
                           "MTS) or [[run]] tables (a flight trial), not both")
    if not isinstance(runs_raw, list):
        raise CuetuneError(f"{path}: `run` must be [[run]] tables")
    if not runs_raw and (not isinstance(recs_raw, list) or not recs_raw):
        raise CuetuneError(f"{path}: the study has no records; add [[record]] tables with a path"
                           " (or [[run]] tables for a flight trial)")
    if not isinstance(mts_raw, list) or not mts_raw:
        raise CuetuneError(f"{path}: the study has no MTSs; add [[mts]] tables with a source")
    return recs_raw, mts_raw, runs_raw


def _load_record_tables(path: Path, recs_raw: list, record_options: RecordOptions | None,
                        warn: Callable[[str], None] | None,
                        ) -> tuple[list[FlightRecord], list[str], list[Path | None]]:
    """Load each ``[[record]]`` table's record: the records, their labels and their files."""
    records, rlabels, rsources = [], [], []
    for i, entry in enumerate(recs_raw, 1):
        where = f"{path}: [[record]] {i}"
        if not isinstance(entry, dict):
            raise CuetuneError(f"{where}: expected a table")
        opts = (record_options or RecordOptions()).updated(entry, where)
        if not isinstance(entry.get("path"), str) or not entry["path"].strip():
            raise CuetuneError(f"{where}: give the record's path")
        rp = _resolve(path.parent, entry["path"])
        if not rp.is_file():
            raise CuetuneError(f"{where}: record file {entry['path']!r} not found "
                               f"(looked for {rp})")
        try:
            rec = opts.load(rp, warn=warn)
        except CuetuneError as exc:
            raise CuetuneError(f"{where}: {exc}") from None
        records.append(rec)
        rlabels.append(str(entry.get("label", rec.name)))
        rsources.append(rp)
    return records, rlabels, rsources


def _load_mts_tables(path: Path, mts_raw: list) -> tuple[list[Motion], list[str],
                                                          list[str], list[pd.DataFrame]]:
    """Load each ``[[mts]]`` table's MTS: the MTSs, their labels, their resolved sources and
    the ratings files of the MTSs that name one (read, not yet checked against the labels)."""
    mtss, mlabels, msources = [], [], []
    rating_frames = []
    for i, entry in enumerate(mts_raw, 1):
        where = f"{path}: [[mts]] {i}"
        if not isinstance(entry, dict):
            raise CuetuneError(f"{where}: expected a table")
        bad = sorted(set(entry) - _MTS_KEYS)
        if bad:
            raise CuetuneError(f"{where}: unknown key {bad[0]!r}; known: source, label, ratings")
        src = entry.get("source")
        if not isinstance(src, str) or not src.strip():
            raise CuetuneError(f"{where}: give the MTS's source (a preset name or a TOML file)")
        cand = _resolve(path.parent, src)
        resolved = str(cand) if (cand.exists() or src.lower().endswith(".toml")) else src
        try:
            m = load_motion(resolved)
        except CuetuneError as exc:
            raise CuetuneError(f"{where}: {exc}") from None
        label = str(entry.get("label", m.name))
        mtss.append(m)
        mlabels.append(label)
        msources.append(resolved)
        if "ratings" in entry:
            rating_frames.append(_read_ratings(_resolve(path.parent, str(entry["ratings"])),
                                               where, mts_label=label))
    return mtss, mlabels, msources, rating_frames


def _load_study_platform(path: Path, data: dict[str, Any],
                         default_platform: str) -> tuple[Platform, str]:
    """The study's platform (its ``platform`` key, a preset or a file relative to the study
    file, else ``default_platform``) and its source as resolved."""
    plat_src = str(data.get("platform", default_platform))
    pcand = _resolve(path.parent, plat_src)
    plat_resolved = str(pcand) if pcand.is_file() else plat_src
    try:
        platform = load_platform(plat_resolved)
    except CuetuneError as exc:
        raise CuetuneError(f"{path}: platform: {exc}") from None
    return platform, plat_resolved


def _check_axes(axes: list[str], where: str) -> None:
    """Refuse unknown axis names (``["dominant"]``, the records' dominant axes, is allowed)."""
    try:
        if not is_dominant(axes):  # ["dominant"]: the records' dominant axes
            axis_indices(axes)
    except ValueError as exc:
        raise CuetuneError(f"{where}: {exc}") from None


def _load_runs(path: Path, runs_raw: list, default_scale: Any, mts_labels: list[str],
               record_options: RecordOptions | None = None,
               warn: Callable[[str], None] | None = None) -> list[Run]:
    """The ``[[run]]`` tables of a trial study file, each record loaded and each rating checked.

    Besides ``record, mts, condition, rating, scale`` a run takes the record options of a
    ``[[record]]`` table (``start_s``, ``pilot_offset_m``...), which win over
    ``record_options``."""
    if default_scale is not None:
        check_rating(1.0, default_scale, f"{path}: scale")
    runs = []
    for i, entry in enumerate(runs_raw, 1):
        where = f"{path}: [[run]] {i}"
        if not isinstance(entry, dict):
            raise CuetuneError(f"{where}: expected a table")
        rec_keys = {f.name for f in dataclass_fields(RecordOptions)}
        bad = sorted(set(entry) - _RUN_KEYS - rec_keys)
        if bad:
            raise CuetuneError(f"{where}: unknown key {bad[0]!r}; known: "
                               f"{', '.join(sorted(_RUN_KEYS))} and the record options "
                               f"{', '.join(sorted(rec_keys))}")
        opts = (record_options or RecordOptions()).updated(
            {k: v for k, v in entry.items() if k not in _RUN_KEYS}, where)
        for key in ("record", "mts", "condition"):
            if not isinstance(entry.get(key), str) or not entry[key].strip():
                raise CuetuneError(f"{where}: give the run's {key} (a string)")
        if entry["mts"] not in mts_labels:
            raise CuetuneError(f"{where}: unknown MTS {entry['mts']!r}; the study's MTSs are "
                               f"{', '.join(mts_labels)}")
        rp = _resolve(path.parent, entry["record"])
        if not rp.is_file():
            raise CuetuneError(f"{where}: record file {entry['record']!r} not found "
                               f"(looked for {rp})")
        try:
            rec = opts.load(rp, warn=warn)
        except CuetuneError as exc:
            raise CuetuneError(f"{where}: {exc}") from None
        rating = scale = None
        if "rating" in entry:
            sc = entry.get("scale", default_scale)
            if sc is None:
                raise CuetuneError(f"{where}: a rating needs its scale: scale = \"HMFR\" or "
                                   "\"OMFR\" (in the run or at the top of the file)")
            rating, scale = check_rating(entry["rating"], sc, where)
        elif "scale" in entry:
            raise CuetuneError(f"{where}: a scale without a rating")
        runs.append(Run(entry["condition"].strip(), entry["mts"], rec, rp, rating=rating,
                        scale=scale))
    return runs


def _split_label(item: str) -> tuple[str | None, str]:
    """``"LABEL=SOURCE"`` → (label, source); a plain source (or a file with '=') → (None, it)."""
    if "=" in item and not Path(item).exists():
        label, src = item.split("=", 1)
        if label.strip() and src.strip():
            return label.strip(), src.strip()
    return None, item


def study_spec(study_toml: Path | None, records: list[str], mts: list[str], platform: str,
               ratings: Path | None = None, axes: list[str] | None = None,
               record_options: RecordOptions | None = None,
               warn: Callable[[str], None] | None = None) -> StudySpec:
    """The study that ``cuetune study [STUDY.toml] [--record ...] [--mts ...]`` describes.

    Parameters
    ----------
    study_toml : Path or None
        A study file; then ``records`` and ``mts`` must be empty.
    records : list of str
        Record files, each optionally ``LABEL=path`` (without a study file).
    mts : list of str
        MTS presets or TOML files, each optionally ``LABEL=source``.
    platform : str
        Platform preset or file (the study file's own ``platform`` wins when it has one).
    ratings : Path or None
        A ratings CSV (added to the study file's ratings).
    axes : list of str or None
        Axes in the VMPE (overrides the study file's).
    record_options : RecordOptions, optional
        How to read every record (a study file's per-record or per-run keys win).
    warn : callable, optional
        Called with each loader note.

    Returns
    -------
    StudySpec
        Everything loaded and checked; nothing computed.

    Raises
    ------
    CuetuneError
        Any bad input.
    """
    if study_toml is None:
        return _spec_from_lists(records, mts, platform, ratings, axes, record_options, warn)
    if records or mts:
        raise CuetuneError("study: give a study file or --record/--mts lists, not both")
    spec = load_study(study_toml, default_platform=platform,
                      record_options=record_options, warn=warn)
    if axes is not None:
        _check_axes(axes, "study")
        spec.axes = list(axes)
    if ratings is not None and spec.runs:
        raise CuetuneError("study: --ratings is for a study of records; a flight trial's "
                           "ratings are in its [[run]] tables")
    if ratings is not None:
        extra = _read_ratings(Path(ratings), "--ratings")
        both = extra if spec.ratings is None else pd.concat(
            [spec.ratings.assign(_where="study file"), extra], ignore_index=True)
        spec.ratings = check_ratings(both, spec.record_labels, spec.mts_labels)
    return spec


def _spec_from_lists(records: list[str], mts: list[str], platform: str, ratings: Path | None,
                     axes: list[str] | None, record_options: RecordOptions | None,
                     warn: Callable[[str], None] | None) -> StudySpec:
    """The study of ``cuetune study --record ... --mts ...`` (no study file): see
    :func:`study_spec`."""
    if not records:
        raise CuetuneError("study: no records; give a study file or at least one --record")
    if not mts:
        raise CuetuneError("study: no MTSs; give a study file or at least one --mts")
    recs, rlabels, rsources = [], [], []
    for i, item in enumerate(records, 1):
        label, src = _split_label(item)
        p = Path(src)
        if not p.is_file():
            raise CuetuneError(f"--record {i}: record file {src!r} not found")
        rec = (record_options or RecordOptions()).load(p, warn=warn)
        recs.append(rec)
        rlabels.append(label or rec.name)
        rsources.append(p)
    mtss, mlabels, msources = [], [], []
    for i, item in enumerate(mts, 1):
        label, src = _split_label(item)
        try:
            m = load_motion(src)
        except CuetuneError as exc:
            raise CuetuneError(f"--mts {i}: {exc}") from None
        mtss.append(m)
        mlabels.append(label or m.name)
        msources.append(src)
    _check_labels(rlabels, "record")
    _check_labels(mlabels, "MTS")
    rat = None
    if ratings is not None:
        rat = check_ratings(_read_ratings(Path(ratings), "--ratings"), rlabels, mlabels)
    return StudySpec(name="study", records=recs, record_labels=rlabels,
                     record_sources=rsources, mts=mtss, mts_labels=mlabels,
                     mts_sources=msources, platform=load_platform(platform),
                     platform_source=platform, axes=axes, ratings=rat)
