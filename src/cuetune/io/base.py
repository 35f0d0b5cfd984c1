"""What every reader returns: the log's columns, how they map onto a record, their units.

A reader (``read_<format>``) turns a log into a :class:`LogData`: a table whose columns keep
the log's own names, a default column mapping onto the canonical record columns of
:mod:`cuetune.records` (``t, fx, fy, fz, p, q, r, pdot, qdot, rdot, phi, theta, psi`` or the
Eqn 1 body states), and the unit of each mapped column. :func:`cuetune.records.load_record`
does the rest (units to SI, trimming, resampling, derived signals, plausibility checks), the
same for every format.

It also holds the small helpers every stage of the loading pipeline writes its messages and
metadata with (:func:`one_line`, :func:`listing`, :func:`num`, :func:`jsonable`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

#: at most this many names are listed in a message (the rest are counted)
MAX_LISTED = 12


@dataclass
class LogData:
    """A log read into a table, with its default mapping onto a flight record.

    Attributes
    ----------
    data : DataFrame
        One row per sample, columns named as in the log (e.g. ``IMU.GyrX``, ``P (deg/s)``).
    columns : dict
        Canonical name → column of ``data``; a leading ``-`` negates the column (JSBSim's
        ``accelerations/Nz`` is +1 in level flight, ``fz`` is −g: ``{"fz": "-.../Nz"}``).
    units : dict
        Column of ``data`` → its unit (``"deg/s"``, ``"ft/s^2"``, ``"g"``, ``"us"``...).
    meta : dict
        What the log says about itself (format, the IMU or topic used, ...).
    notes : list of str
        What the reader chose or changed (which IMU, rows dropped...).
    hint : str, optional
        Added to the loader's missing-column error (what this format lacks and how to say it).
    """

    data: pd.DataFrame
    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    hint: str | None = None


def one_line(text: object) -> str:
    """``text`` on one line (third-party messages may span several)."""
    return " ".join(str(text).split())


def listing(names: Iterable[object]) -> str:
    """Comma-separated names, at most :data:`MAX_LISTED` of them, on one line."""
    names = [one_line(n) for n in names]
    shown = ", ".join(names[:MAX_LISTED])
    return shown + (f" and {len(names) - MAX_LISTED} more" if len(names) > MAX_LISTED else "")


def num(x: float) -> str:
    """A float for a message (``0.08``, not ``np.float64(0.08)``)."""
    return f"{float(x):.10g}"


def jsonable(obj: Any) -> Any:
    """``obj`` made of JSON types: mappings, sequences, numpy scalars; anything else as text."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, int | float | str | bool) or obj is None:
        return obj
    return str(obj)
