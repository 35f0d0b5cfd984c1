"""Stages "check time" and "resample": a strictly increasing time without gaps, made uniform.

A record is uniformly sampled (docs/architecture.md, conventions). A file whose steps agree
within :data:`UNIFORM_RTOL` gets its grid rebuilt without float jitter; an irregular one, or
one asked for at another rate, is resampled by linear interpolation (:func:`resample`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import RecordError
from .base import num
from .units import QUANTITY

#: time steps within this fraction of the mean step count as uniform: float formatting of a long
#: record leaves far less jitter, and rebuilding the grid moves no sample by more than this
UNIFORM_RTOL = 1e-3
#: a time step longer than this many median steps is a gap (an error), not irregular sampling
GAP_FACTOR = 10.0


def check_time(t: np.ndarray, header: str, where: str, rows: np.ndarray | None = None) -> None:
    """At least 2 samples, strictly increasing, no gap longer than ``GAP_FACTOR`` median steps.

    Parameters
    ----------
    t : (N,) array, s
        The sample times.
    header : str
        The time column's header, for messages.
    where : str
        The file, for messages.
    rows : (N,) int array, optional
        The file's row index (0-based) of each sample, when the record was trimmed.
    """
    if rows is None:
        rows = np.arange(t.size)
    if t.size < 2:
        raise RecordError(f"{where}: a record needs at least 2 samples, it has {t.size}")
    d = np.diff(t)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])  # rows i+1 and i+2 (1-based) are out of order
        what = "duplicated time" if d[i] == 0 else "time decreases"
        a, b = int(rows[i]) + 1, int(rows[i + 1]) + 1
        raise RecordError(
            f"{where}: column {header!r}, row {b}: {what} ({num(t[i])} s at row {a}, "
            f"{num(t[i + 1])} s at row {b}); sort the file by time and drop duplicates"
        )
    med = float(np.median(d))
    if np.max(d) > GAP_FACTOR * med:
        i = int(np.argmax(d))
        raise RecordError(
            f"{where}: column {header!r}, row {int(rows[i + 1]) + 1}: a gap of {d[i]:.4g} s in "
            f"time after {num(t[i])} s (the median step is {med:.4g} s); split the record or "
            "fill the gap"
        )


def resample(t: np.ndarray, si: dict[str, np.ndarray], extra: dict[str, np.ndarray],
             rate_hz: float, where: str) -> tuple[np.ndarray, dict[str, np.ndarray],
                                                  dict[str, np.ndarray]]:
    """Signals onto ``t[0] + k / rate_hz`` by linear interpolation.

    Angles are unwrapped first (and wrapped back if the file kept them in ±π), so that a heading
    through ±180° does not swing back across the compass. Numeric extra columns are interpolated
    too; other extras (labels) hold their last value.

    Parameters
    ----------
    t : (N,) array, s
        Increasing sample times.
    si : dict
        Canonical name → (N,) SI signal (``"t"``, if there, is replaced by the new grid).
    extra : dict
        Header → (N,) values of the other columns.
    rate_hz : float, Hz
        The new rate.
    where : str
        The file or record, for messages.

    Returns
    -------
    (t_new, si_new, extra_new) : the grid [s] and the signals on it.
    """
    n_new = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-6)) + 1
    if n_new < 2:
        raise RecordError(f"{where}: fewer than 2 samples at {num(rate_hz)} Hz")
    t_new = t[0] + np.arange(n_new) / rate_hz
    out: dict[str, np.ndarray] = {"t": t_new}
    for key, x in si.items():
        if key == "t":
            continue
        if QUANTITY.get(key) == "angle":
            y = np.interp(t_new, t, np.unwrap(x))
            out[key] = np.angle(np.exp(1j * y)) if np.all(np.abs(x) <= math.pi) else y
        else:
            out[key] = np.interp(t_new, t, x)
    hold = np.clip(np.searchsorted(t, t_new + 1e-9 / rate_hz, side="right") - 1, 0, t.size - 1)
    ex: dict[str, np.ndarray] = {}
    for key, x in extra.items():
        x = np.asarray(x)
        ex[key] = np.interp(t_new, t, x.astype(float)) if x.dtype.kind in "fiu" else x[hold]
    return t_new, out, ex


def is_uniform(t: np.ndarray) -> tuple[bool, float]:
    """Whether every step of ``t`` is within :data:`UNIFORM_RTOL` of the mean step, and the
    file's rate [Hz]: 1 / mean step when uniform, else 1 / median step."""
    step = float((t[-1] - t[0]) / (t.size - 1))
    uniform = bool(np.max(np.abs(np.diff(t) - step)) <= UNIFORM_RTOL * step)
    return uniform, (1.0 / step if uniform else 1.0 / float(np.median(np.diff(t))))


def regrid(t: np.ndarray, si: dict[str, np.ndarray], extra: dict[str, np.ndarray],
           rate_hz: float | None, where: str, say: Callable[[str], None], meta: dict[str, Any]
           ) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The signals on a uniform grid: rebuilt without float jitter, or resampled.

    A uniform file stays at its rate unless ``rate_hz`` asks for another; an irregular one
    is resampled at ``rate_hz`` or its median rate. Resampling is noted and recorded in
    ``meta["resampled"]``.

    Returns
    -------
    (t, si, extra) : the uniform grid [s] and the signals on it (``si["t"]`` is the file's
        time when the grid was only rebuilt).
    """
    uniform, file_rate = is_uniform(t)
    target = rate_hz if rate_hz is not None else (None if uniform else file_rate)
    if target is not None and (not uniform or abs(file_rate - target) > 1e-6 * target):
        t, si, extra = resample(t, si, extra, float(target), where)
        if uniform:
            reason = f"{file_rate:.6g} Hz in the file"
        else:
            reason = f"irregular time steps, median {file_rate:.6g} Hz"
        alias = "; no anti-alias filter" if target < file_rate else ""
        say(f"resampled onto a uniform {target:.6g} Hz grid ({reason}; linear interpolation"
            f"{alias})")
        meta["resampled"] = {"rate_hz": float(target), "file_rate_hz": file_rate,
                             "uniform_in_file": uniform, "method": "linear interpolation"}
        return t, si, extra
    n = t.size
    step = float((t[-1] - t[0]) / (n - 1))
    return t[0] + np.arange(n) * step, si, extra
