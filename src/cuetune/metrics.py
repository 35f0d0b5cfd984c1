"""Vestibular Motion Perception Error metrics and limit summaries.

The published measures, on signals (Eqns 8-14 of the seed):

* :func:`rmse` per axis (Eqns 8, 9), :func:`nrmse` normalised by the range of the aircraft's
  perceived signal (Eqns 12, 13);
* :func:`vmpe_rmse`, the mean RMSE over the dominant axes of one channel (Eqns 10, 11);
* :func:`vmpe_nrmse`, the mean NRMSE over the chosen axes in percent (Eqn 14);
* :func:`pearson` correlation per axis (the seed's Figure 13 averages it over the axes).

:func:`summarise_sums` computes the same quantities, vectorised over candidates, from the sums
that the compiled batch loop accumulates (:mod:`cuetune.kernel`), together with envelope and
actuator use.

Axis order everywhere: surge, sway, heave (specific force, m/s²), roll, pitch, yaw (angular rate,
rad/s inside; RMSE reported in deg/s as the seed does).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import kernel as K
from .errors import CuetuneError

AXES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
DOFS = AXES
TRANSLATIONAL_AXES = AXES[:3]
ROTATIONAL_AXES = AXES[3:]
KINDS = ("displacement", "velocity", "acceleration")
#: the ``axes`` value that takes the axes from each record's ``meta["dominant_axes"]``
DOMINANT = "dominant"
#: what the VMPE of a set of axes is (seed, Eqns 10, 11 and 14): the summary key, the unit and
#: the equation, by kind
VMPE_KINDS: dict[str, tuple[str, str, str]] = {
    "rmse_translational": ("vmpe_rmse_translational", "m/s^2", "Eqn 10"),
    "rmse_rotational": ("vmpe_rmse_rotational", "deg/s", "Eqn 11"),
    "nrmse": ("vmpe_nrmse_percent", "%", "Eqn 14"),
}
#: peak use of a limit [%] above which tables and reports say "near the limit" (100 = at it)
NEAR_LIMIT_PERCENT = 90.0
#: an axis leaves the NRMSE mean (Eqn 14) when its aircraft perceived range, without the
#: :data:`EXCLUDE_QUANTILE` most extreme samples at each end, is below this × its perception
#: threshold (see :func:`excluded_axes`)
EXCLUDE_FACTOR = 2.0
#: share of the samples left out at each end when judging an axis' range [-] (0.5 %)
EXCLUDE_QUANTILE = 0.005


def axis_indices(axes: Sequence[str] | None) -> np.ndarray:
    """Indices of ``axes`` (default: all six) in :data:`AXES`; raises ``ValueError`` if unknown."""
    if axes is None:
        return np.arange(6)
    bad = [a for a in axes if a not in AXES]
    if bad or not axes:
        raise ValueError(f"unknown axes {bad}; choose from {', '.join(AXES)}")
    return np.array([AXES.index(a) for a in dict.fromkeys(axes)])


def vmpe_kind(axes: Sequence[str] | None) -> str:
    """Which VMPE a set of axes gets (seed, text around Eqns 10, 11 and 14).

    Axes all from one channel (only translational: surge, sway, heave; or only rotational:
    roll, pitch, yaw) give the mean RMSE of those axes in the channel's unit,
    ``"rmse_translational"`` (Eqn 10, m/s²) or ``"rmse_rotational"`` (Eqn 11, deg/s); axes
    from both channels (and the default, all six) give the mean NRMSE, ``"nrmse"`` (Eqn 14, %).
    """
    idx = axis_indices(axes)
    if all(i < 3 for i in idx):
        return "rmse_translational"
    if all(i >= 3 for i in idx):
        return "rmse_rotational"
    return "nrmse"


def is_dominant(axes: str | Sequence[str] | None) -> bool:
    """Whether ``axes`` asks for the records' dominant axes (``"dominant"`` or ``["dominant"]``)."""
    if isinstance(axes, str):
        return axes.strip() == DOMINANT
    return axes is not None and len(axes) == 1 and str(axes[0]).strip() == DOMINANT


def dominant_axes(record: Any) -> list[str]:
    """The axes a record names in ``meta["dominant_axes"]`` (a scenario writes them).

    Raises
    ------
    CuetuneError
        The record has no ``dominant_axes``, or they are not a non-empty list of known axes.
    """
    name = getattr(record, "name", "record")
    dom = (getattr(record, "meta", None) or {}).get("dominant_axes")
    if dom is None:
        raise CuetuneError(
            f"{name}: --axes dominant needs the record's dominant_axes in its metadata "
            "(a scenario writes them); this record has none: give the axes, e.g. "
            "--axes roll,pitch"
        )
    if isinstance(dom, str) or not isinstance(dom, Sequence) or not dom:
        raise CuetuneError(f"{name}: dominant_axes must be a list such as [\"roll\", \"pitch\"], "
                           f"got {dom!r}")
    try:
        return [AXES[i] for i in axis_indices([str(a) for a in dom])]
    except ValueError as exc:
        raise CuetuneError(f"{name}: dominant_axes: {exc}") from None


def resolve_axes(axes: str | Sequence[str] | None, records: Sequence[Any]) -> list[str] | None:
    """The axes to use: ``axes`` itself, or, for ``"dominant"``, the records' dominant axes.

    Every record must then name the same dominant axes (one VMPE over all of them); the
    records' order of the axes does not matter (the result is in :data:`AXES` order).

    Raises
    ------
    CuetuneError
        ``"dominant"`` for a record without ``dominant_axes``, or records that disagree.
    """
    if not is_dominant(axes):
        if isinstance(axes, str):
            return [a.strip() for a in axes.split(",") if a.strip()]
        return None if axes is None else list(axes)
    if not records:
        raise CuetuneError("--axes dominant: no records to take the dominant axes from")
    sets = [(r, dominant_axes(r)) for r in records]
    first_rec, first = sets[0]
    for rec, ax in sets[1:]:
        if set(ax) != set(first):
            raise CuetuneError(
                f"--axes dominant: the records disagree ({getattr(first_rec, 'name', '?')}: "
                f"{', '.join(first)}; {getattr(rec, 'name', '?')}: {', '.join(ax)}); give the "
                "axes explicitly or use records of one task"
            )
    return [a for a in AXES if a in first]


def rmse(aircraft: np.ndarray, simulator: np.ndarray) -> np.ndarray:
    """Root mean square of the perceived error per axis (Eqns 8, 9).

    Parameters
    ----------
    aircraft, simulator : (N, ...) arrays
        Perceived signals, time along the first axis.
    """
    e = np.asarray(aircraft, dtype=float) - np.asarray(simulator, dtype=float)
    return np.sqrt(np.mean(e * e, axis=0))


def nrmse(aircraft: np.ndarray, simulator: np.ndarray) -> np.ndarray:
    """RMSE normalised by the range ``max - min`` of the aircraft's perceived signal (Eqns 12, 13).

    A constant aircraft signal (range 0) gives ``nan``: there is nothing to normalise by.
    """
    a = np.asarray(aircraft, dtype=float)
    rng = np.ptp(a, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rng > 0, rmse(a, simulator) / np.where(rng > 0, rng, 1.0), np.nan)


def vmpe_rmse(rmse_per_axis: np.ndarray) -> float:
    """Mean RMSE over the dominant axes of one channel (Eqns 10, 11)."""
    return float(np.mean(rmse_per_axis))


def vmpe_nrmse(nrmse_per_axis: np.ndarray) -> float:
    """Total VMPE of an MTS in percent: mean NRMSE over the chosen axes ×100 (Eqn 14)."""
    return float(np.mean(nrmse_per_axis) * 100.0)


def pearson(aircraft: np.ndarray, simulator: np.ndarray) -> np.ndarray:
    """Pearson correlation per axis between aircraft and simulator perceived signals.

    ``nan`` where either signal is constant.
    """
    a = np.asarray(aircraft, dtype=float)
    s = np.asarray(simulator, dtype=float)
    a = a - a.mean(axis=0)
    s = s - s.mean(axis=0)
    den = np.sqrt((a * a).sum(axis=0) * (s * s).sum(axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, (a * s).sum(axis=0) / np.where(den > 0, den, 1.0), np.nan)


def _nanmean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    cnt = np.sum(np.isfinite(x), axis=axis)
    tot = np.nansum(x, axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan)


def core_range(perceived: np.ndarray, quantile: float = EXCLUDE_QUANTILE) -> np.ndarray:
    """Range of each column between its ``quantile`` and ``1 - quantile`` percentiles.

    The full range ``max - min`` of a column that is quiet but for a few samples (a spike, a
    ground hit) is set by those samples; this one is not.
    """
    a = np.asarray(perceived, dtype=float)
    lo, hi = np.percentile(a, [100 * quantile, 100 * (1 - quantile)], axis=0)
    return hi - lo


def exclusion_mask(perceived: np.ndarray, thresholds: np.ndarray,
                   factor: float = EXCLUDE_FACTOR,
                   quantile: float = EXCLUDE_QUANTILE) -> np.ndarray:
    """(6,) bool: the axes that :func:`excluded_axes` leaves out of the NRMSE mean."""
    return core_range(perceived, quantile) < factor * np.asarray(thresholds, dtype=float)


def excluded_axes(perceived: np.ndarray, thresholds: np.ndarray,
                  axes: Sequence[str] | None = None, factor: float = EXCLUDE_FACTOR,
                  quantile: float = EXCLUDE_QUANTILE) -> dict[str, str]:
    """The axes left out of the NRMSE mean (Eqn 14), each with the reason.

    The rule: an axis is excluded when the range of the aircraft's perceived signal, leaving
    out the ``quantile`` (0.5 %) most extreme samples at each end, is below ``factor`` (2) ×
    the axis' perception threshold. The pilot then feels (almost) nothing on that axis but a
    few samples, and the NRMSE (Eqns 12-13), the RMSE divided by that range, measures the
    simulator's error against a near-zero number: a record at rest with one near-constant
    axis would otherwise give a headline of 1e17 %. On every axis that is kept, the range is
    at least ``factor`` × the threshold, so its NRMSE is at most RMSE / (2 × threshold): the
    mean cannot be made absurd by the normaliser. The axis' RMSE, NRMSE and correlation are
    still reported, and the RMSE VMPEs of one channel (Eqns 10, 11) keep it (they do not
    normalise). When every axis of the mean is excluded, the NRMSE VMPE is ``nan`` and
    :func:`cuetune.assess.assess` refuses it.

    Parameters
    ----------
    perceived : (N, 6) array
        The aircraft's perceived signals (m/s², rad/s).
    thresholds : (6,) array
        Perception thresholds in the same units.
    axes : axes to judge (default all six)

    Returns
    -------
    dict axis -> reason (one line), in :data:`AXES` order; empty when none is excluded.
    """
    thr = np.asarray(thresholds, dtype=float)
    core = core_range(perceived, quantile)
    full = np.ptp(np.asarray(perceived, dtype=float), axis=0)
    out: dict[str, str] = {}
    for i in axis_indices(axes):
        if not core[i] < factor * thr[i]:
            continue
        conv, unit = (math.degrees(1.0), "deg/s") if i >= 3 else (1.0, "m/s²")
        few = "" if full[i] < factor * thr[i] else (
            f" (the full range, {full[i] * conv:.3g} {unit}, is set by a few samples)")
        out[AXES[i]] = (
            f"the aircraft's perceived range without the {100 * quantile:g} % extreme samples "
            f"at each end is {core[i] * conv:.3g} {unit}, below {factor:g}× the perception "
            f"threshold ({thr[i] * conv:.3g} {unit}){few}: its NRMSE would divide by a "
            "near-zero range, so it is left out of the NRMSE VMPE (Eqn 14)")
    return out


def _record_stats(prep: K.Prepared) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`summarise_sums` needs of the record alone, computed once per record (the
    optimiser summarises thousands of batches on the same record): the sums of the aircraft's
    perceived signals and of their squares, both shifted by the first sample (the kernel's sums
    are shifted so, against cancellation), their range and the axes :func:`exclusion_mask`
    leaves out."""
    stats = prep.memo.get("summarise_sums")
    if stats is None:
        a = prep.perceived
        a_shift = a - a[0]
        stats = (a_shift.sum(axis=0), (a_shift * a_shift).sum(axis=0), np.ptp(a, axis=0),
                 exclusion_mask(a, prep.thresholds))
        prep.memo["summarise_sums"] = stats
    return stats


def summarise_sums(m: np.ndarray, prep: K.Prepared, axes: Sequence[str] | None = None) -> dict:
    """Metrics of P candidates from the batch loop's sums.

    Parameters
    ----------
    m : (P, N_METRIC) array
        Sums from :func:`cuetune.kernel.evaluate_batch`.
    prep : :class:`cuetune.kernel.Prepared`
    axes : axes that enter the VMPE and the mean correlation (default all six).

    Returns
    -------
    dict of arrays, leading dimension P:
        ``rmse`` (P, 6) in SI (m/s², rad/s), ``nrmse`` (P, 6) [-], ``correlation`` (P, 6),
        ``vmpe_nrmse_percent`` (P,), ``vmpe_rmse_translational`` (P,) [m/s²],
        ``vmpe_rmse_rotational`` (P,) [deg/s], ``vmpe`` (P,): the one of these three that
        :func:`vmpe_kind` picks for ``axes`` (in its unit), ``correlation_mean`` (P,),
        ``env_use`` (P, 6 DOF, 3 kinds) [-, 1 = at the limit], ``env_min``/``env_max``
        (P, 6, 3), ``leg_use`` (P, 6) [-, 1 = a stroke end, from neutral towards the end it
        moved to], ``leg_min``/``leg_max`` (P, 6) [m],
        ``env_time_beyond_s``, ``leg_time_beyond_s`` (P,), ``time_above_threshold_s`` (P, 6),
        ``excluded`` (P, 6) bool: the axes :func:`excluded_axes` leaves out of
        ``vmpe_nrmse_percent`` (the same for every candidate: it depends on the record only).
    """
    m = np.atleast_2d(m)
    n = prep.n
    sum_a, sum_aa, rng, excluded = _record_stats(prep)
    sse = m[:, K.M_SSE:K.M_SSE + 6]
    r = np.sqrt(sse / n)
    with np.errstate(divide="ignore", invalid="ignore"):
        nr = np.where(rng > 0, r / np.where(rng > 0, rng, 1.0), np.nan)
        ss = m[:, K.M_SUM_S:K.M_SUM_S + 6]
        sss = m[:, K.M_SUM_SS:K.M_SUM_SS + 6]
        sas = m[:, K.M_SUM_AS:K.M_SUM_AS + 6]
        cov = sas - sum_a * ss / n
        var_a = sum_aa - sum_a * sum_a / n
        var_s = sss - ss * ss / n
        den = np.sqrt(np.maximum(var_a, 0.0) * np.maximum(var_s, 0.0))
        # a variance at round-off level of the sums is a constant signal
        tiny = 1e-12 * (sss + 1e-300)
        ok = (den > 0) & (var_s > tiny) & (var_a > 1e-12 * (sum_aa + 1e-300))
        rho = np.where(ok, cov / np.where(ok, den, 1.0), np.nan)
    idx = axis_indices(axes)
    nr_mean = np.where(excluded, np.nan, nr)  # the NRMSE mean (Eqn 14) leaves them out
    tr = [i for i in idx if i < 3]
    rot = [i for i in idx if i >= 3]
    env = prep.envelope  # (6, 3, 2)
    emin = K.env_sums_by_dof(m[:, K.M_ENV_MIN:K.M_ENV_MIN + 18])
    emax = K.env_sums_by_dof(m[:, K.M_ENV_MAX:K.M_ENV_MAX + 18])
    with np.errstate(divide="ignore", invalid="ignore"):
        use_hi = np.where(env[..., 1] > 0, np.maximum(emax, 0.0) / env[..., 1], np.inf)
        use_lo = np.where(env[..., 0] < 0, np.minimum(emin, 0.0) / env[..., 0], np.inf)
    env_use = np.maximum(use_hi, use_lo)
    lmin = m[:, K.M_LEG_MIN:K.M_LEG_MIN + 6]
    lmax = m[:, K.M_LEG_MAX:K.M_LEG_MAX + 6]
    neutral = prep.leg_neutral
    leg_use = np.maximum((lmax - neutral) / (prep.leg_max - neutral),
                         (neutral - lmin) / (neutral - prep.leg_min))
    out = {
        "rmse": r,
        "nrmse": nr,
        "correlation": rho,
        "vmpe_nrmse_percent": _nanmean(nr_mean[:, idx]) * 100.0,
        "vmpe_rmse_translational": np.mean(r[:, tr], axis=1) if tr else np.full(len(m), np.nan),
        "vmpe_rmse_rotational": (np.degrees(np.mean(r[:, rot], axis=1)) if rot
                                 else np.full(len(m), np.nan)),
        "correlation_mean": _nanmean(rho[:, idx]),
        "env_use": env_use,
        "env_min": emin,
        "env_max": emax,
        "leg_use": leg_use,
        "leg_min": lmin,
        "leg_max": lmax,
        "env_time_beyond_s": m[:, K.M_N_ENV] * prep.dt,
        "leg_time_beyond_s": m[:, K.M_N_LEG] * prep.dt,
        "time_above_threshold_s": m[:, K.M_N_THR:K.M_N_THR + 6] * prep.dt,
        "excluded": np.broadcast_to(excluded, (len(m), 6)),
    }
    out["vmpe"] = out[VMPE_KINDS[vmpe_kind([AXES[i] for i in idx])][0]]
    return out


def worst_margin(summary: dict) -> np.ndarray:
    """Largest use of any limit (envelope or stroke) per candidate: ``< 1`` means inside all."""
    return np.maximum(summary["env_use"].reshape(len(summary["leg_use"]), -1).max(axis=1),
                      summary["leg_use"].max(axis=1))


def limits_near(env_use: np.ndarray, leg_use: np.ndarray,
                above_percent: float = NEAR_LIMIT_PERCENT) -> list[tuple[str, float]]:
    """The limits one run uses above ``above_percent``, highest first.

    Parameters
    ----------
    env_use : (6 DOF, 3 kinds) peak use of each envelope limit [-, 1 = at the limit]
    leg_use : (6,) peak stroke use of each actuator [-]
    above_percent : threshold [%], default :data:`NEAR_LIMIT_PERCENT`

    Returns
    -------
    list of (name, use in %), e.g. ``[("actuator 3 stroke", 95.0), ("heave displacement",
    91.2)]``
    """
    env = np.asarray(env_use, dtype=float)
    out = [(f"{DOFS[d]} {KINDS[k]}", 100.0 * float(env[d, k]))
           for d in range(env.shape[0]) for k in range(env.shape[1])]
    out += [(f"actuator {i + 1} stroke", 100.0 * float(u))
            for i, u in enumerate(np.asarray(leg_use, dtype=float))]
    return sorted(((n, u) for n, u in out if u > above_percent), key=lambda x: -x[1])


def finite_or_none(x: float) -> float | None:
    """JSON-friendly float: ``None`` for nan/inf."""
    x = float(x)
    return x if math.isfinite(x) else None


def nrmse_reliability_notes(perceived: np.ndarray, thresholds: np.ndarray,
                            axes: Sequence[str] | None = None, spike_ratio: float = 2.0,
                            quantile: float = 0.005, floor_factor: float = 2.0) -> list[str]:
    """Warnings for the axes whose NRMSE is unreliable (its normaliser, Eqns 12-13).

    NRMSE divides the RMSE by the range ``max − min`` of the aircraft's perceived signal. That
    range means little when

    * it is **set by a few samples** (a spike, a ground hit): the range exceeds
      ``spike_ratio`` × the range of the central ``1 − 2 quantile`` of the samples (by default
      the 0.5th to 99.5th percentile), so a handful of samples halve the axis' NRMSE;
    * it is **near zero**: below ``floor_factor`` × the axis' perception threshold, so the
      pilot barely feels the motion the error is measured against, and any error looks large.

    Parameters
    ----------
    perceived : (N, 6) array
        The aircraft's perceived signals (surge, sway, heave in m/s², roll, pitch, yaw in
        rad/s).
    thresholds : (6,) array
        Perception thresholds in the same units (:class:`cuetune.perception.Thresholds`).
    axes : axes to judge (default all six; those in the VMPE)

    Returns
    -------
    list of str, one per unreliable axis (empty if none). The axes that
    :func:`excluded_axes` leaves out of the mean get no note here: they are listed, with the
    reason, as excluded.
    """
    a = np.asarray(perceived, dtype=float)
    thr = np.asarray(thresholds, dtype=float)
    excluded = exclusion_mask(a, thr)
    notes: list[str] = []
    for i in axis_indices(axes):
        if excluded[i]:
            continue
        x = a[:, i]
        rng = float(np.ptp(x))
        lo, hi = np.percentile(x, [100 * quantile, 100 * (1 - quantile)])
        core = float(hi - lo)
        rot = i >= 3
        conv, unit = (math.degrees(1.0), "deg/s") if rot else (1.0, "m/s²")
        name = AXES[i]
        if rng < floor_factor * thr[i]:
            notes.append(
                f"{name}: the aircraft's perceived range is {rng * conv:.3g} {unit}, under "
                f"{floor_factor:g}× the perception threshold ({thr[i] * conv:.3g} {unit}): its "
                "NRMSE (Eqns 12-13) divides by a near-zero range and is unreliable; judge this "
                "axis by its RMSE"
            )
        elif rng > spike_ratio * core:
            margin = 0.25 * core
            few = int(np.sum((x < lo - margin) | (x > hi + margin)))
            notes.append(
                f"{name}: the aircraft's perceived range ({rng * conv:.3g} {unit}) is set by "
                f"{few} sample(s) (a spike or a ground hit?): {100 * (1 - 2 * quantile):g} % "
                f"of the record lies within {core * conv:.3g} {unit}, so its NRMSE "
                "(Eqns 12-13) is normalised by a few samples and is unreliable"
            )
    return notes
