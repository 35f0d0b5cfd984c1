"""``assess(record, mts, platform)``: the VMPE of one MTS on one record, with every signal.

This is the Python entry point of the pipeline (DESIGN.md §1): the record's motion is moved to
the simulator's rotation centre and to the pilot's head (Eqns 2, 3), run through the compiled
CWA and platform loop (:mod:`cuetune.kernel`), perceived in both worlds (Eqns 6, 7) and compared
(Eqns 8-14).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import kernel as K
from .errors import CuetuneError
from .fileio import save_frame, write_text_atomically
from .frames import G0
from .metrics import (
    AXES,
    DOFS,
    EXCLUDE_FACTOR,
    KINDS,
    VMPE_KINDS,
    axis_indices,
    excluded_axes,
    finite_or_none,
    nrmse_reliability_notes,
    resolve_axes,
    summarise_sums,
    vmpe_kind,
)
from .perception import CANAL, OTOLITH, Thresholds
from .platform import Platform, load_platform
from .provenance import versions
from .records import FlightRecord, _jsonable
from .tuning import MotionTuningSet, load_mts

#: units of the rotational RMSE in reports (the seed gives Eqn 9 in deg/s)
RMSE_UNITS = {a: ("m/s^2" if i < 3 else "deg/s") for i, a in enumerate(AXES)}
_KIND_UNITS = {
    True: ("m", "m/s", "m/s^2"),
    False: ("deg", "deg/s", "deg/s^2"),
}


def prepare_record(record: FlightRecord, platform: Platform,
                   thresholds: Thresholds | None = None) -> K.Prepared:
    """Everything about ``record`` on ``platform`` that no MTS changes (see :class:`Prepared`).

    The pilot's head is ``record.pilot_offset_m`` from the c.g. (the aircraft's geometry) and
    ``platform.r_z_m`` from the rotation centre.
    """
    check_record_length(record)
    thr = (thresholds or Thresholds()).as_array()
    return K.prepare(record.f_cg, record.omega, record.omega_dot, record.dt, platform, thr,
                     OTOLITH, CANAL, G0, r_p=record.pilot_offset_m)


#: shortest record the VMPE is computed on [s]: twice the 0.5 s window of the start-up test
#: (:func:`start_notes`) and of the checks' moving average (:data:`cuetune.io.checks.KIN_SMOOTH_S`)
MIN_RECORD_S = 1.0


def min_record_samples(dt: float) -> int:
    """Fewest samples of a record at step ``dt`` [s] that the VMPE is computed on.

    At least :data:`MIN_RECORD_S` of time and the Savitzky-Golay window that differentiates
    the rates (:func:`cuetune.records.differentiation_window`, at least 5 samples). Shorter
    records give numbers that mean nothing (three samples gave a VMPE of 1501 %): the
    perception filters and the washout never leave their start.
    """
    from .records import differentiation_window

    return max(differentiation_window(dt), int(math.ceil(MIN_RECORD_S / dt - 1e-9)) + 1)


def check_record_length(record: FlightRecord) -> None:
    """Refuse a record too short for the smoothing window and the perception filters.

    Raises
    ------
    CuetuneError
        With the record's length and the minimum (:func:`min_record_samples`).
    """
    from .records import differentiation_window

    need = min_record_samples(record.dt)
    if record.n < need:
        raise CuetuneError(
            f"{record.name}: {record.n} samples ({record.duration:.3g} s) are too short for a "
            f"VMPE: it needs at least {need} samples at {record.rate_hz:.6g} Hz (at least "
            f"{MIN_RECORD_S:g} s, and the {differentiation_window(record.dt)}-sample smoothing "
            "window of the rates' derivative); give a longer record")


def start_notes(prep: K.Prepared, window_s: float = 0.5, force_m_s2: float = 0.3,
                rate_deg_s: float = 2.0) -> list[str]:
    """Warn when the record does not start in steady flight.

    Every filter starts in the steady state of the first sample, as if it had lasted forever;
    when that sample stands out from the first ``window_s`` seconds (specific force at the
    rotation centre by more than ``force_m_s2``, body rates by more than ``rate_deg_s``), the
    run begins with a start-up transient that the aircraft did not fly.
    """
    n = max(2, min(prep.n, int(round(window_s / prep.dt)) + 1))
    head = prep.inputs[:n]
    df = float(np.max(np.abs(head[0, 0:3] - head[:, 0:3].mean(axis=0))))
    dw = math.degrees(float(np.max(np.abs(head[0, 3:6] - head[:, 3:6].mean(axis=0)))))
    if df <= force_m_s2 and dw <= rate_deg_s:
        return []
    return [f"the record does not start in steady flight (first sample differs from the mean of "
            f"the first {window_s:g} s by {df:.2f} m/s² at the rotation centre, {dw:.2f} deg/s "
            "in rate); the filters start in the steady state of that sample, so expect a "
            "start-up transient: trim the record to begin in steady flight"]


def signals_frame(t: np.ndarray, sig: np.ndarray, prep: K.Prepared) -> pd.DataFrame:
    """The kernel's output array as a DataFrame with unit-suffixed column names."""
    cols: dict[str, np.ndarray] = {"t": t}
    for i, a in enumerate(AXES[:3]):
        cols[f"ac_f_{a}_m_s2"] = prep.f_pilot[:, i]
        cols[f"sim_f_{a}_m_s2"] = sig[:, K.O_FSP + i]
    for i, a in enumerate(AXES[3:]):
        cols[f"ac_omega_{a}_rad_s"] = prep.omega[:, i]
        cols[f"sim_omega_{a}_rad_s"] = sig[:, K.O_WS + i]
    for i, a in enumerate(AXES):
        unit = "m_s2" if i < 3 else "rad_s"
        cols[f"ac_perceived_{a}_{unit}"] = prep.perceived[:, i]
        cols[f"sim_perceived_{a}_{unit}"] = sig[:, K.O_PF + i]
    for i, a in enumerate(DOFS[:3]):
        cols[f"pos_{a}_m"] = sig[:, K.O_POS + i]
        cols[f"vel_{a}_m_s"] = sig[:, K.O_VEL + i]
        cols[f"acc_{a}_m_s2"] = sig[:, K.O_ACC + i]
    for i, a in enumerate(DOFS[3:]):
        cols[f"ang_{a}_rad"] = sig[:, K.O_BETA + i]
        cols[f"rate_{a}_rad_s"] = sig[:, K.O_BETA_D + i]
        cols[f"angacc_{a}_rad_s2"] = sig[:, K.O_BETA_DD + i]
    cols["tilt_pitch_rad"] = sig[:, K.O_TILT]
    cols["tilt_roll_rad"] = sig[:, K.O_TILT + 1]
    legs = sig[:, K.O_LEG:K.O_LEG + 6]
    use = stroke_use(legs, prep)
    for i in range(6):
        cols[f"leg{i + 1}_m"] = legs[:, i]
        cols[f"leg{i + 1}_stroke_use"] = use[:, i]
    # excursion limit indicator: per sample, per DOF and per actuator
    env = prep.envelope
    any_env = np.zeros(len(t), dtype=bool)
    for d, dof in enumerate(DOFS):
        base = (K.O_POS + d) if d < 3 else (K.O_BETA + d - 3)
        beyond = np.zeros(len(t), dtype=bool)
        for kind in range(3):
            v = sig[:, base + 3 * kind]
            beyond |= (v < env[d, kind, 0]) | (v > env[d, kind, 1])
        cols[f"beyond_{dof}"] = beyond
        any_env |= beyond
    leg_beyond = (legs < prep.leg_min) | (legs > prep.leg_max)
    for i in range(6):
        cols[f"leg{i + 1}_beyond"] = leg_beyond[:, i]
    cols["beyond_envelope"] = any_env
    cols["beyond_stroke"] = leg_beyond.any(axis=1)
    return pd.DataFrame(cols)


def stroke_use(legs: np.ndarray, prep: K.Prepared) -> np.ndarray:
    """Signed actuator use: +1 at full extension, −1 at full retraction, 0 at neutral."""
    ext = (legs - prep.leg_neutral) / (prep.leg_max - prep.leg_neutral)
    ret = (legs - prep.leg_neutral) / (prep.leg_neutral - prep.leg_min)
    return np.where(legs >= prep.leg_neutral, ext, ret)


@dataclass
class Assessment:
    """The result of :func:`assess`: metrics and, optionally, every signal.

    Attributes
    ----------
    summary : dict
        Arrays from :func:`cuetune.metrics.summarise_sums` for this one MTS (SI units).
    signals : DataFrame or None
        Time histories (see :func:`signals_frame` for the column names and units).
    """

    record: FlightRecord
    mts: MotionTuningSet
    platform: Platform
    axes: tuple[str, ...]
    summary: dict[str, Any]
    signals: pd.DataFrame | None = None
    thresholds: Thresholds = field(default_factory=Thresholds)
    notes: list[str] = field(default_factory=list)
    #: axis -> reason, for the axes of :attr:`axes` that the NRMSE VMPE (Eqn 14) leaves out
    #: (:func:`cuetune.metrics.excluded_axes`)
    axes_excluded: dict[str, str] = field(default_factory=dict)

    @property
    def vmpe_nrmse_percent(self) -> float:
        """Total VMPE, Eqn 14 [%]."""
        return float(self.summary["vmpe_nrmse_percent"])

    @property
    def vmpe_kind(self) -> str:
        """``"rmse_translational"`` (Eqn 10), ``"rmse_rotational"`` (Eqn 11) or ``"nrmse"``
        (Eqn 14): the VMPE of the axes in the VMPE (see :func:`cuetune.metrics.vmpe_kind`)."""
        return vmpe_kind(self.axes)

    @property
    def vmpe(self) -> float:
        """The VMPE of its kind (:attr:`vmpe_kind`), in m/s², deg/s or % (:attr:`vmpe_unit`)."""
        return float(self.summary["vmpe"])

    @property
    def vmpe_unit(self) -> str:
        """Unit of :attr:`vmpe`: ``"m/s^2"``, ``"deg/s"`` or ``"%"``."""
        return VMPE_KINDS[self.vmpe_kind][1]

    @property
    def correlation_mean(self) -> float:
        """Mean Pearson correlation over the chosen axes [-]."""
        return float(self.summary["correlation_mean"])

    @property
    def within_limits(self) -> bool:
        """Whether the platform stayed inside its envelope and actuator stroke throughout."""
        return bool(self.summary["env_time_beyond_s"] == 0 and
                    self.summary["leg_time_beyond_s"] == 0)

    def to_dict(self) -> dict[str, Any]:
        """The metrics as a JSON-ready dict (RMSE in m/s² and deg/s, uses in percent)."""
        s = self.summary
        thr = self.thresholds.as_array()
        axes: dict[str, Any] = {}
        for i, a in enumerate(AXES):
            rot = i >= 3
            axes[a] = {
                "rmse": finite_or_none(math.degrees(s["rmse"][i]) if rot else s["rmse"][i]),
                "rmse_unit": RMSE_UNITS[a],
                "nrmse_percent": finite_or_none(s["nrmse"][i] * 100.0),
                "correlation": finite_or_none(s["correlation"][i]),
                "time_above_threshold_s": float(s["time_above_threshold_s"][i]),
                "threshold": float(math.degrees(thr[i]) if rot else thr[i]),
                "in_vmpe": a in self.axes and not (self.vmpe_kind == "nrmse"
                                                   and a in self.axes_excluded),
                "excluded_from_nrmse_vmpe": a in self.axes_excluded,
            }
        envelope: dict[str, Any] = {}
        for d, dof in enumerate(DOFS):
            lin = d < 3
            conv = 1.0 if lin else math.degrees(1.0)
            entry: dict[str, Any] = {}
            for kind_i, kind in enumerate(KINDS):
                entry[f"{kind}_use_percent"] = finite_or_none(s["env_use"][d, kind_i] * 100.0)
                unit = _KIND_UNITS[lin][kind_i].replace("/", "_").replace("^", "")
                entry[f"{kind}_min_{unit}"] = finite_or_none(s["env_min"][d, kind_i] * conv)
                entry[f"{kind}_max_{unit}"] = finite_or_none(s["env_max"][d, kind_i] * conv)
            envelope[dof] = entry
        envelope["time_beyond_s"] = float(s["env_time_beyond_s"])
        envelope["within_limits"] = bool(s["env_time_beyond_s"] == 0)
        actuators = {
            "max_stroke_use_percent": finite_or_none(np.max(s["leg_use"]) * 100.0),
            "stroke_use_percent": [finite_or_none(u * 100.0) for u in s["leg_use"]],
            "min_length_m": [float(v) for v in s["leg_min"]],
            "max_length_m": [float(v) for v in s["leg_max"]],
            "time_beyond_s": float(s["leg_time_beyond_s"]),
            "within_limits": bool(s["leg_time_beyond_s"] == 0),
        }
        return {
            "record": {"name": self.record.name, "samples": self.record.n,
                       "rate_hz": self.record.rate_hz, "duration_s": self.record.duration,
                       "meta": _jsonable(self.record.meta)},
            "mts": self.mts.name,
            "platform": self.platform.name,
            "pilot_offset_m": [float(x) for x in self.record.pilot_offset_m],
            "pilot_offset_source": self.record.pilot_offset.source,
            "axes_in_vmpe": list(self.axes),
            "axes_excluded": [{"axis": a, "reason": r} for a, r in self.axes_excluded.items()],
            "vmpe_kind": self.vmpe_kind,
            "vmpe": finite_or_none(s["vmpe"]),
            "vmpe_unit": self.vmpe_unit,
            "vmpe_equation": VMPE_KINDS[self.vmpe_kind][2],
            "vmpe_nrmse_percent": finite_or_none(s["vmpe_nrmse_percent"]),
            "vmpe_rmse_translational_m_s2": finite_or_none(s["vmpe_rmse_translational"]),
            "vmpe_rmse_rotational_deg_s": finite_or_none(s["vmpe_rmse_rotational"]),
            "correlation_mean": finite_or_none(s["correlation_mean"]),
            "axes": axes,
            "envelope": envelope,
            "actuators": actuators,
            "within_limits": self.within_limits,
            "notes": list(self.notes),
            "versions": versions(),
        }

    def save_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON (via a temporary file moved into place)."""
        return write_text_atomically(path, json.dumps(self.to_dict(), indent=2))

    def save_signals(self, path: str | Path) -> Path:
        """Write the signals as Parquet or CSV (by extension), via a temporary file."""
        if self.signals is None:
            raise CuetuneError("this assessment was made without signals")
        return save_frame(self.signals, path)


def assess(
    record: FlightRecord,
    mts: MotionTuningSet | str | Path = "heliflight-r-baseline",
    platform: Platform | str | Path = "heliflight-r",
    axes: str | Sequence[str] | None = None,
    thresholds: Thresholds | None = None,
    signals: bool = True,
    prepared: K.Prepared | None = None,
) -> Assessment:
    """Assess one Motion Tuning Set on one flight record (the VMPE method, DESIGN.md §1).

    Parameters
    ----------
    record : FlightRecord
    mts : MotionTuningSet, TOML path or preset name
    platform : Platform, TOML path or preset name
    axes : axes averaged in the VMPE and mean correlation (default: all six, Eqn 14), or
        ``"dominant"``: the record's ``meta["dominant_axes"]``. Axes of one channel make the
        VMPE the mean RMSE of those axes (Eqn 10 or 11), of both channels the mean NRMSE
        (Eqn 14); :attr:`Assessment.vmpe_kind` says which.
    thresholds : perception thresholds (default SIMONA values)
    signals : also return every time history (a DataFrame)
    prepared : a :class:`cuetune.kernel.Prepared` of this record and platform, to reuse

    Returns
    -------
    Assessment
    """
    mts = load_mts(mts)
    platform = platform if isinstance(platform, Platform) else load_platform(platform)
    try:
        axis_idx = axis_indices(resolve_axes(axes, [record]))
    except ValueError as exc:
        raise CuetuneError(str(exc)) from None
    thresholds = thresholds or Thresholds()
    prep = prepared or prepare_record(record, platform, thresholds)
    params = mts.to_params()
    frame = None
    if signals:  # metrics and signals from one pass of the loop
        sums, sig = K.run(params, prep)
        frame = signals_frame(record.t, sig, prep)
    else:
        sums = K.evaluate_batch(params, prep)[0]
    chosen = [AXES[i] for i in axis_idx]
    summary = {k: v[0] for k, v in summarise_sums(sums[None, :], prep, chosen).items()}
    excluded = excluded_axes(prep.perceived, prep.thresholds, chosen)
    check_vmpe_finite(record.name, summary, chosen, excluded)
    return Assessment(record=record, mts=mts, platform=platform,
                      axes=tuple(chosen), summary=summary, signals=frame,
                      thresholds=thresholds,
                      notes=start_notes(prep) + nrmse_reliability_notes(
                          prep.perceived, prep.thresholds, chosen),
                      axes_excluded=excluded)


def check_vmpe_finite(name: str, summary: dict[str, Any], axes: Sequence[str],
                      excluded: dict[str, str]) -> None:
    """Refuse a VMPE that is not a finite number (a meaningless result is an error).

    Raises
    ------
    CuetuneError
        Every axis of the NRMSE mean is excluded (:func:`cuetune.metrics.excluded_axes`), or
        the VMPE is nan or inf (signals that overflow: a corrupt sample, a wrong unit).
    """
    v = float(summary["vmpe"])
    if math.isfinite(v):
        return
    if vmpe_kind(axes) == "nrmse" and excluded and set(axes) <= set(excluded):
        _no_vmpe(name, excluded)
    raise CuetuneError(
        f"{name}: the VMPE is {v} (not a finite number): the signals overflow; check the "
        "record for corrupt samples or a wrong unit (a sample of 1e30, rates in deg/s read as "
        "rad/s) and do not use --no-check to skip that check")


def _no_vmpe(name: str, excluded: dict[str, str]) -> None:
    first = next(iter(excluded.values()))
    rule = first.split(" is ", 1)[0]  # "the aircraft's perceived range without ..."
    raise CuetuneError(
        f"{name}: no VMPE: every axis of it ({', '.join(excluded)}) is left out of the NRMSE "
        f"mean ({rule} is below {EXCLUDE_FACTOR:g}× the perception threshold on each); the "
        "record has (almost) no perceived motion on those axes: choose axes that move "
        "(--axes) or judge them by their RMSE (--axes of one channel)")


def check_vmpe_possible(records: Sequence[FlightRecord], platform: Platform | str | Path,
                        axes: str | Sequence[str] | None = None) -> None:
    """Refuse, before a search, records on which the NRMSE VMPE cannot be computed.

    Each record must be long enough (:func:`check_record_length`) and keep at least one axis
    of the VMPE (:func:`cuetune.metrics.excluded_axes`); otherwise the search would run to its
    end and then fail.

    Raises
    ------
    CuetuneError
    """
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    try:
        chosen = [AXES[i] for i in axis_indices(resolve_axes(axes, list(records)))]
    except ValueError as exc:
        raise CuetuneError(str(exc)) from None
    for rec in records:
        check_record_length(rec)
        if vmpe_kind(chosen) != "nrmse":
            continue
        thr = Thresholds().as_array()
        prep = prepare_record(rec, plat)
        excluded = excluded_axes(prep.perceived, thr, chosen)
        if excluded and set(chosen) <= set(excluded):
            _no_vmpe(rec.name, excluded)
