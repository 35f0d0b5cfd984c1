"""The outcome of a study: every record × MTS pair assessed (:class:`StudyResult`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..assess import Assessment
from ..errors import CuetuneError
from ..metrics import AXES, vmpe_kind
from ..perception import Thresholds
from ..platform import Platform
from ..records import FlightRecord
from ..trial import Run
from .inputs import Motion, motion_family

Progress = Callable[[int, int, str], None]


@dataclass
class StudyResult:
    """Every record × MTS pair assessed.

    Attributes
    ----------
    name : str
    conditions : list of str
        Record labels, in order.
    mts_labels : list of str
    records : list of FlightRecord
        One per condition; in a trial one per run (condition × MTS order), as ``runs``.
    mts : list of MotionTuningSet or MotionDrive
        A classical washout MTS, or a motion drive of another family (``family``).
    platform : Platform
    axes : tuple of str
        Axes in the VMPE and mean correlation.
    assessments : dict of (condition, mts label) to Assessment
        Metrics and signals from :func:`~cuetune.assess.assess`.
    metrics : DataFrame
        One row per condition × MTS (see :func:`metrics_frame` for the columns and units).
    ratings : DataFrame or None
        ``condition, mts, rating, scale``.
    record_sha256 : list of str
        SHA-256 of each record file, or of the record's arrays when it was built in memory.
    runs : list of Run
        One per record: a Phase II study's records serve every MTS (``Run.mts`` is ``None``);
        a trial's runs were each flown with one MTS.
    bounds : dict of condition to float
        The achievable optimum ``U``, VMPE [%], of each condition (:func:`cuetune.bound`),
        when computed (:func:`cuetune.study.add_bounds`); the VMPE figure shows it as an
        "achievable optimum" bar.
    lower_bounds : dict of condition to float
        The certified lower bound ``L``, VMPE [%], of each condition, likewise (a "lower
        bound" bar).
    """

    name: str
    conditions: list[str]
    mts_labels: list[str]
    records: list[FlightRecord]
    mts: list[Motion]
    platform: Platform
    axes: tuple[str, ...]
    assessments: dict[tuple[str, str], Assessment]
    metrics: pd.DataFrame
    ratings: pd.DataFrame | None = None
    record_sources: list[Path | None] = field(default_factory=list)
    record_sha256: list[str] = field(default_factory=list)
    mts_sources: list[str] = field(default_factory=list)
    platform_source: str = ""
    thresholds: Thresholds = field(default_factory=Thresholds)
    description: str = ""
    study_path: Path | None = None
    created: str = ""
    runs: list[Run] = field(default_factory=list)
    bounds: dict[str, float] = field(default_factory=dict)
    lower_bounds: dict[str, float] = field(default_factory=dict)

    @property
    def families(self) -> list[str]:
        """The family of each MTS (``mts_labels`` order): ``"cwa"`` for a classical washout
        MTS, else the drive's (``"optimal"``, ``"adaptive"``, ``"mpc"``)."""
        return [motion_family(m) for m in self.mts]

    @property
    def is_trial(self) -> bool:
        """Whether the runs were flown each with its own MTS (Phase III)."""
        return any(r.mts is not None for r in self.runs)

    def runs_of(self, condition: str) -> list[Run]:
        """The runs of one condition (one shared run, or one per MTS in a trial)."""
        return [r for r in self.runs if r.condition == condition]

    def assessment(self, condition: str, mts: str) -> Assessment:
        """The assessment of one pair, by labels."""
        try:
            return self.assessments[(condition, mts)]
        except KeyError:
            raise CuetuneError(
                f"no run {condition!r} × {mts!r}; conditions: {', '.join(self.conditions)}; "
                f"MTSs: {', '.join(self.mts_labels)}") from None

    def vmpe_table(self) -> pd.DataFrame:
        """VMPE [%] with MTSs as rows and conditions as columns."""
        return self.pivot("vmpe_nrmse_percent")

    @property
    def vmpe_kind(self) -> str:
        """The VMPE of the study's axes: ``rmse_translational`` (Eqn 10), ``rmse_rotational``
        (Eqn 11) or ``nrmse`` (Eqn 14); :func:`cuetune.metrics.vmpe_kind`."""
        return vmpe_kind(self.axes)

    def correlation_table(self) -> pd.DataFrame:
        """Mean correlation [-] with MTSs as rows and conditions as columns."""
        return self.pivot("correlation_mean")

    def pivot(self, col: str) -> pd.DataFrame:
        """One metric column with MTSs as rows and conditions as columns."""
        t = self.metrics.pivot(index="mts", columns="condition", values=col)
        return t.loc[self.mts_labels, self.conditions]

    def perceived_intensity(self, condition: str) -> np.ndarray:
        """Per axis (:data:`~cuetune.metrics.AXES` order), the standard deviation of the
        aircraft's perceived specific force or angular rate in units of that axis's perception
        threshold [-], averaged over the condition's runs."""
        thr = self.thresholds.as_array()
        per_run = []
        for lab in self.mts_labels:
            s = self.assessments[(condition, lab)].signals
            per_run.append([float(np.std(s[f"ac_perceived_{a}_{'m_s2' if i < 3 else 'rad_s'}"]
                                         .to_numpy())) / thr[i] for i, a in enumerate(AXES)])
            if not self.is_trial:  # every MTS saw the same aircraft motion
                break
        return np.mean(np.array(per_run), axis=0)

    def motion_intensity(self) -> dict[str, float]:
        """How much the aircraft's motion is felt, per condition [-].

        The standard deviation of the aircraft's perceived specific force and angular rate per
        axis, in units of that axis's perception threshold, averaged over the VMPE axes (and
        over the condition's runs in a trial).
        """
        idx = [AXES.index(a) for a in self.axes]
        return {c: float(np.mean(self.perceived_intensity(c)[idx])) for c in self.conditions}

    def dominant_axes(self, condition: str) -> tuple[list[str], dict[str, float], str]:
        """The two dominant axes of a condition, their shares and where they come from.

        The record's ``dominant_axes`` metadata when it has one (a list of axis names, e.g.
        ``["surge", "pitch"]``); otherwise the two axes with the largest share of the
        aircraft's perceived motion, each axis counted in units of its perception threshold
        (:meth:`perceived_intensity`; share = axis / sum over the six axes).

        Returns
        -------
        axes : list of str
        shares : dict of str to float
            Share of each of the six axes [-], summing to 1.
        source : str
            ``"record metadata"`` or ``"perceived-signal share"``.

        Raises
        ------
        CuetuneError
            ``dominant_axes`` metadata that names an unknown axis or is not a list.
        """
        inten = self.perceived_intensity(condition)
        total = float(inten.sum())
        shares = {a: (float(v) / total if total > 0 else 0.0) for a, v in zip(AXES, inten,
                                                                             strict=True)}
        for run in self.runs_of(condition):
            meta = run.record.meta.get("dominant_axes")
            if meta is None:
                continue
            if (not isinstance(meta, list | tuple) or not meta
                    or any(a not in AXES for a in meta)):
                raise CuetuneError(f"record {run.record.name!r}: dominant_axes metadata {meta!r}"
                                   f" must list axes among {', '.join(AXES)}")
            return list(dict.fromkeys(meta)), shares, "record metadata"
        order = sorted(AXES, key=lambda a: -shares[a])
        return order[:2], shares, "perceived-signal share"

    def hardest_condition(self) -> str:
        """The condition with the most intense aircraft motion (see :meth:`motion_intensity`)."""
        inten = self.motion_intensity()
        return max(self.conditions, key=lambda c: inten[c])

    def notes(self) -> dict[str, dict[str, list[str]]]:
        """What :func:`~cuetune.assess.assess` noted on each pair (e.g. an axis whose NRMSE
        is unreliable): ``{condition: {mts: [note, ...]}}``, every pair listed."""
        return {c: {m: list(self.assessments[(c, m)].notes) for m in self.mts_labels
                    if (c, m) in self.assessments} for c in self.conditions}

    def phase_vmpe(self) -> list[dict[str, Any]]:
        """The VMPE of each task phase per condition × MTS (:func:`cuetune.phases.phase_vmpe`):
        rows ``condition, mts, phase, samples, duration_s, vmpe, vmpe_nrmse_percent, ...,
        notes``; only conditions whose records have a ``phase`` column."""
        from ..phases import phase_vmpe

        rows = []
        for c in self.conditions:
            for m in self.mts_labels:
                a = self.assessments.get((c, m))
                if a is not None:
                    rows += [{"condition": c, "mts": m, **r} for r in phase_vmpe(a)]
        return rows

    def best_mts(self, condition: str | None = None) -> str | None:
        """The MTS with the lowest VMPE on ``condition`` (``None``: averaged over conditions)."""
        v = self.vmpe_table()
        s = v.mean(axis=1, skipna=True) if condition is None else v[condition]
        return str(s.idxmin()) if s.notna().any() else None
