"""Score a platform trajectory exactly as the kernel scores the CWA: the shared back end.

:func:`trajectory_sums` runs a :class:`cuetune.ocp.chain.Trajectory` through the forward chain
(:func:`cuetune.ocp.chain.trajectory_stimulus`, :func:`cuetune.ocp.chain.perceive`: Eqns 4-7)
and the hexapod's inverse kinematics, and fills the kernel's metric-sum vector (``M_*`` slots of
:mod:`cuetune.kernel`), so that :func:`cuetune.metrics.summarise_sums` turns it into the same
summary as the CWA's: RMSE, NRMSE, VMPE (Eqns 8-14), correlation, envelope and stroke use, time
beyond the limits and above the perception thresholds. :func:`trajectory_signals` builds the
kernel's output array (``O_*`` slots), so that :func:`cuetune.assess.signals_frame` writes the
same signal files. All vectorised numpy over the samples (no Python per sample).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import kernel as K
from ..assess import (
    Assessment,
    check_vmpe_finite,
    prepare_record,
    signals_frame,
    start_notes,
)
from ..errors import CuetuneError
from ..frames import rotation_body_to_inertial
from ..metrics import (
    AXES,
    axis_indices,
    excluded_axes,
    nrmse_reliability_notes,
    resolve_axes,
    summarise_sums,
)
from ..ocp.chain import Trajectory, body_rate_derivative, perceive, trajectory_stimulus
from ..perception import Thresholds
from ..platform import Platform, load_platform
from ..records import FlightRecord
from .base import MotionDrive, check_trajectory
from .registry import load_drive


def leg_lengths(traj: Trajectory, prep: K.Prepared) -> np.ndarray:
    """Actuator lengths ``|t + L_IB(β) p_i - b_i|`` [m] at every sample, ``(N, 6)`` (the
    kernel's IK on the prepared joints)."""
    rot = rotation_body_to_inertial(traj.pose[:, 3:])
    top_i = np.einsum("nij,kj->nki", rot, prep.top)
    return np.linalg.norm(traj.pose[:, None, :3] + top_i - prep.base[None], axis=-1)


def _out_order(traj: Trajectory) -> np.ndarray:
    """The 18 envelope signals in the order of the kernel's ``out[0:18]``, ``(N, 18)``."""
    return np.hstack([traj.pose[:, :3], traj.rate[:, :3], traj.accel[:, :3],
                      traj.pose[:, 3:], traj.rate[:, 3:], traj.accel[:, 3:]])


def trajectory_sums(traj: Trajectory, prep: K.Prepared) -> tuple[np.ndarray, dict[str, Any]]:
    """The kernel's metric sums ``(N_METRIC,)`` of a trajectory, and the chain's signals.

    Returns
    -------
    sums : (N_METRIC,) array
        As :func:`cuetune.kernel.evaluate_batch` fills them for one MTS.
    parts : dict
        ``stimulus`` (N, 6) (head specific force [m/s²], body rates [rad/s]), ``perceived``
        (N, 6), ``legs`` (N, 6) [m], ``omega_dot`` (N, 3) [rad/s²].
    """
    stim = trajectory_stimulus(traj, prep)
    perc = perceive(stim, prep)
    legs = leg_lengths(traj, prep)
    ac = prep.perceived
    m = np.zeros(K.N_METRIC)
    s0 = perc[0]
    e = ac - perc
    s = perc - s0
    a = ac - ac[0]
    m[K.M_SSE:K.M_SSE + 6] = (e * e).sum(axis=0)
    m[K.M_SUM_S:K.M_SUM_S + 6] = s.sum(axis=0)
    m[K.M_SUM_SS:K.M_SUM_SS + 6] = (s * s).sum(axis=0)
    m[K.M_SUM_AS:K.M_SUM_AS + 6] = (a * s).sum(axis=0)
    m[K.M_N_THR:K.M_N_THR + 6] = (np.abs(e) > prep.thresholds).sum(axis=0)
    m[K.M_S0:K.M_S0 + 6] = s0
    out = _out_order(traj)
    m[K.M_ENV_MIN:K.M_ENV_MIN + 18] = out.min(axis=0)
    m[K.M_ENV_MAX:K.M_ENV_MAX + 18] = out.max(axis=0)
    m[K.M_LEG_MIN:K.M_LEG_MIN + 6] = legs.min(axis=0)
    m[K.M_LEG_MAX:K.M_LEG_MAX + 6] = legs.max(axis=0)
    m[K.M_N_ENV] = np.count_nonzero(((out < prep.env_lo) | (out > prep.env_hi)).any(axis=1))
    m[K.M_N_LEG] = np.count_nonzero(((legs < prep.leg_min) | (legs > prep.leg_max)).any(axis=1))
    wd = body_rate_derivative(traj.pose[:, 3:], traj.rate[:, 3:], traj.accel[:, 3:])
    return m, {"stimulus": stim, "perceived": perc, "legs": legs, "omega_dot": wd}


def trajectory_signals(traj: Trajectory, parts: dict[str, Any],
                       tilt: np.ndarray | None = None) -> np.ndarray:
    """The kernel's output array ``(N, N_OUT)`` of a trajectory (``O_*`` slots).

    ``tilt`` (N, 4): tilt pitch, roll [rad] and their rates, where the family has a separate
    tilt coordination; NaN otherwise (the attitude is one signal).
    """
    n = traj.pose.shape[0]
    sig = np.full((n, K.N_OUT), np.nan)
    sig[:, K.O_POS:K.O_POS + 3] = traj.pose[:, :3]
    sig[:, K.O_VEL:K.O_VEL + 3] = traj.rate[:, :3]
    sig[:, K.O_ACC:K.O_ACC + 3] = traj.accel[:, :3]
    sig[:, K.O_BETA:K.O_BETA + 3] = traj.pose[:, 3:]
    sig[:, K.O_BETA_D:K.O_BETA_D + 3] = traj.rate[:, 3:]
    sig[:, K.O_BETA_DD:K.O_BETA_DD + 3] = traj.accel[:, 3:]
    sig[:, K.O_FSP:K.O_FSP + 3] = parts["stimulus"][:, :3]
    sig[:, K.O_WS:K.O_WS + 3] = parts["stimulus"][:, 3:]
    sig[:, K.O_WS_D:K.O_WS_D + 3] = parts["omega_dot"]
    sig[:, K.O_PF:K.O_PF + 6] = parts["perceived"]
    sig[:, K.O_LEG:K.O_LEG + 6] = parts["legs"]
    if tilt is not None:
        sig[:, K.O_TILT:K.O_TILT + 4] = tilt
    return sig


def drive_trajectory(drive: MotionDrive, prep: K.Prepared) -> Trajectory:
    """``drive.trajectory(prep)``, checked for shape and finiteness."""
    return check_trajectory(drive.trajectory(prep), prep.n, f"{drive.FAMILY} drive "
                            f"{drive.name!r}")


def evaluate(drive: MotionDrive, prep: K.Prepared, axes: Sequence[str] | None = None
             ) -> dict[str, Any]:
    """The summary of :func:`cuetune.metrics.summarise_sums` (one candidate, leading
    dimension dropped) of ``drive`` on a prepared record, by the shared chain."""
    sums, _ = trajectory_sums(drive_trajectory(drive, prep), prep)
    return {k: v[0] for k, v in summarise_sums(sums[None, :], prep, axes).items()}


def assess_drive(record: FlightRecord, drive: MotionDrive | str | Path,
                 platform: Platform | str | Path = "heliflight-r",
                 axes: str | Sequence[str] | None = None, thresholds: Thresholds | None = None,
                 signals: bool = True, prepared: K.Prepared | None = None) -> Assessment:
    """:func:`cuetune.assess.assess` for any family: the same :class:`Assessment`.

    A CWA drive goes through the kernel itself (bit-identical to ``assess``); any other family
    through its trajectory and the shared chain. ``Assessment.mts`` holds the drive (its
    ``name`` is what the reports print).
    """
    from ..assess import assess

    drive = load_drive(drive)
    if drive.FAMILY == "cwa":
        return assess(record, drive.mts, platform, axes, thresholds,  # type: ignore[attr-defined]
                      signals, prepared)
    platform = platform if isinstance(platform, Platform) else load_platform(platform)
    try:
        chosen = [AXES[i] for i in axis_indices(resolve_axes(axes, [record]))]
    except ValueError as exc:
        raise CuetuneError(str(exc)) from None
    thresholds = thresholds or Thresholds()
    prep = prepared or prepare_record(record, platform, thresholds)
    traj = drive_trajectory(drive, prep)
    sums, parts = trajectory_sums(traj, prep)
    summary = {k: v[0] for k, v in summarise_sums(sums[None, :], prep, chosen).items()}
    excluded = excluded_axes(prep.perceived, prep.thresholds, chosen)
    check_vmpe_finite(record.name, summary, chosen, excluded)
    frame = signals_frame(record.t, trajectory_signals(traj, parts), prep) if signals else None
    return Assessment(record=record, mts=drive, platform=platform,  # type: ignore[arg-type]
                      axes=tuple(chosen), summary=summary, signals=frame,
                      thresholds=thresholds,
                      notes=start_notes(prep) + nrmse_reliability_notes(
                          prep.perceived, prep.thresholds, chosen),
                      axes_excluded=excluded)


def _drive_rows(job: tuple[MotionDrive, FlightRecord, Platform | str]) -> dict[str, Any]:
    """One (drive, record) row of :func:`drive_flight_table` (a worker's job)."""
    from ..validation import flight_row

    drive, rec, platform = job
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    prep = prepare_record(rec, plat)
    sums, _ = trajectory_sums(drive_trajectory(drive, prep), prep)
    return flight_row(drive.name, rec.name, summarise_sums(sums[None, :], prep))


def drive_flight_table(drives: Sequence[MotionDrive | str | Path],
                       records: Sequence[FlightRecord],
                       platform: Platform | str = "heliflight-r", workers: int = 1
                       ) -> pd.DataFrame:
    """:func:`cuetune.validation.flight_table` for any family: one row per (drive, record),
    the same columns, each record judged by the shared chain (Eqns 4-14, the envelope and the
    stroke), all six axes.

    Parameters
    ----------
    drives : drives, files or presets (:func:`cuetune.mda.registry.load_drive`)
    records : the flights
    platform : the platform (name or :class:`cuetune.platform.Platform`)
    workers : int
        Processes to run the (drive, record) pairs on (1: in this process).
    """
    if not records:
        raise CuetuneError("no records to validate on")
    loaded = [load_drive(d) for d in drives]
    if not loaded:
        raise CuetuneError("no drive to validate")
    jobs = [(d, r, platform) for d in loaded for r in records]
    if workers <= 1 or len(jobs) == 1:
        rows = [_drive_rows(j) for j in jobs]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, len(jobs))) as ex:
            rows = list(ex.map(_drive_rows, jobs))
    return pd.DataFrame(rows)


__all__ = ["assess_drive", "drive_flight_table", "drive_trajectory", "evaluate", "leg_lengths",
           "trajectory_signals", "trajectory_sums"]
