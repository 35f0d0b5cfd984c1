"""Stage "trim": keep the rows with ``start_s <= t <= end_s`` in the file's own time.

Trimming comes before anything else looks at the rows (checks, resampling), so that a bad
stretch outside the window does not fail a load that does not use it; the rows kept are
remembered, so later messages still name the row of the file.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

from ..errors import RecordError
from .base import num
from .columns import ColumnMap
from .units import to_si

#: a sample within this [s] of a bound is inside it (float formatting of the file's time)
TRIM_TOL_S = 1e-9


def trim_mask(t: np.ndarray, start_s: float | None, end_s: float | None) -> np.ndarray:
    """Boolean mask of the samples with ``start_s <= t <= end_s`` [s] (to :data:`TRIM_TOL_S`).

    A bound of None does not limit.
    """
    keep = np.ones(t.size, dtype=bool)
    if start_s is not None:
        keep &= t >= start_s - TRIM_TOL_S
    if end_s is not None:
        keep &= t <= end_s + TRIM_TOL_S
    return keep


def trim(df: pd.DataFrame, cmap: ColumnMap, start_s: float | None, end_s: float | None,
         where: str, say: Callable[[str], None], meta: dict[str, Any]
         ) -> tuple[pd.DataFrame, np.ndarray]:
    """The file's rows inside the window, and their 0-based row numbers in the file.

    Parameters
    ----------
    df : DataFrame
        The file's table.
    cmap : ColumnMap
        Its columns named, with units (the time column is converted to s to compare).
    start_s, end_s : float or None
        The window [s, file time]; both None keeps every row (and notes nothing).
    where : str
        The file, for messages.
    say : callable
        Takes a note of the samples kept.
    meta : dict
        Gets ``trimmed`` (the window, samples kept and in the file).

    Raises
    ------
    RecordError
        Fewer than 2 samples in the window (the message gives the file's time span).
    """
    rows = np.arange(len(df))
    if start_s is None and end_s is None:
        return df, rows
    t_all = to_si(cmap.data["t"], df[cmap.data["t"]], "t", cmap.units["t"], where)
    keep = trim_mask(t_all, start_s, end_s)
    lo = num(start_s) if start_s is not None else "-"
    hi = num(end_s) if end_s is not None else "-"
    if keep.sum() < 2:
        raise RecordError(
            f"{where}: --start {lo} s / --end {hi} s leave {int(keep.sum())} sample(s); the "
            f"file's time runs from {num(t_all.min())} to {num(t_all.max())} s"
        )
    rows = np.flatnonzero(keep)
    say(f"trimmed to {lo} <= t <= {hi} s (file time): {rows.size} of {t_all.size} samples kept")
    meta["trimmed"] = {"start_s": start_s, "end_s": end_s, "samples_kept": int(rows.size),
                       "samples_in_file": int(t_all.size)}
    return df.iloc[rows], rows
