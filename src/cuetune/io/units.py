"""Stage "convert units": the canonical record columns, their units, and headers that carry one.

A column header may carry its unit in brackets (``p[deg/s]``, ``fx[ft/s^2]``, ``fz[g]``) or in
parentheses at its end (``P (deg/s)``); without one the column is SI. :data:`QUANTITY` says
what each canonical column measures, which decides the units it may be given in
(:data:`UNITS`); :func:`to_si` turns a used column into finite SI floats, or says which row of
the file is not a number.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd

from ..errors import RecordError
from ..frames import G0
from .base import one_line

AXES_XYZ = ("x", "y", "z")
#: canonical SI column names of a record file, in the order they are written
CORE_COLUMNS = ("t", "fx", "fy", "fz", "p", "q", "r", "pdot", "qdot", "rdot")
EULER_COLUMNS = ("phi", "theta", "psi")
#: the Eqn 1 body states that give the specific force when the file has no fx, fy, fz
BODY_STATE_COLUMNS = ("u", "v", "w", "udot", "vdot", "wdot", "phi", "theta")
RATE_DOT_COLUMNS = ("pdot", "qdot", "rdot")
#: the physical quantity of each known column, which decides what units it may be given in
QUANTITY = {
    "t": "time",
    "fx": "accel", "fy": "accel", "fz": "accel",
    "udot": "accel", "vdot": "accel", "wdot": "accel",
    "u": "speed", "v": "speed", "w": "speed",
    "p": "rate", "q": "rate", "r": "rate",
    "pdot": "angaccel", "qdot": "angaccel", "rdot": "angaccel",
    "phi": "angle", "theta": "angle", "psi": "angle",
}
FT = 0.3048
#: factor that takes a value in the named unit to SI, per quantity
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9,
             "min": 60.0},
    "accel": {"m/s^2": 1.0, "m/s2": 1.0, "m/s/s": 1.0, "ft/s^2": FT, "ft/s2": FT,
              "ft/s/s": FT, "g": G0, "mm/s^2": 1e-3, "mm/s2": 1e-3},
    "speed": {"m/s": 1.0, "ft/s": FT, "kt": 1852.0 / 3600.0, "km/h": 1.0 / 3.6},
    "rate": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "angaccel": {"rad/s^2": 1.0, "rad/s2": 1.0, "deg/s^2": math.pi / 180.0,
                 "deg/s2": math.pi / 180.0},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
}
_HEADER = re.compile(r"^\s*([^\[\]]+?)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")
#: a unit in parentheses at the end of a header: ``P (deg/s)``, ``fz(g)``
_PAREN = re.compile(r"^\s*(.*?\S)\s*\(\s*([^()]*?)\s*\)\s*$")
#: an array index, not a unit: ``gyro_rad[0]``, ``accelerometer_m_s2[2]``
_INDEX = re.compile(r"^\s*\S.*\[\s*\d+\s*\]\s*$")


def parse_header(header: str) -> tuple[str, str | None]:
    """Split a header into its name and unit.

    ``"p[deg/s]"`` and ``"P (deg/s)"`` give ``("p", "deg/s")``, ``("P", "deg/s")``; a header
    without one has unit None, and an integer in brackets is an array index, part of the name
    (``"gyro_rad[0]"`` gives ``("gyro_rad[0]", None)``).
    """
    text = str(header)
    if _INDEX.match(text):
        return text.strip(), None
    m = _PAREN.match(text)
    if m and "[" not in text:
        return m.group(1).strip(), (m.group(2).replace(" ", "") or None)
    m = _HEADER.match(text)
    if not m:
        return text.strip(), None
    unit = m.group(2)
    return m.group(1).strip(), (unit.replace(" ", "") if unit else None)


def is_signal(name: str) -> bool:
    """Whether a file column (header with or without unit) is one of the known signals."""
    return parse_header(name)[0] in QUANTITY


def unit_key(unit: str) -> str:
    """``unit`` spelled as in :data:`UNITS`: no spaces, ``^2`` for ``²``, ``deg`` for ``°``."""
    return (unit.replace(" ", "").replace("²", "^2").replace("**", "^").replace("°", "deg")
            .replace("sec", "s"))


def unit_factor(column: str, unit: str | None, where: str, header: str | None = None) -> float:
    """Factor taking column ``column`` given in ``unit`` to SI (1 for None or a free column).

    Parameters
    ----------
    column : str
        Canonical column name (``"p"``, ``"fx"``...); it decides the physical quantity.
    unit : str or None
        The unit as written (``"deg/s"``, ``"ft/s^2"``, ``"g"``); case does not matter.
    where : str
        The file, for the error message.
    header : str, optional
        The column's header as written in the file, for the error message.

    Raises
    ------
    RecordError
        If the unit is not known for the column's quantity.
    """
    if unit is None:
        return 1.0
    quantity = QUANTITY.get(column)
    if quantity is None:
        return 1.0
    table = UNITS[quantity]
    key = unit_key(unit)
    if key in table:
        return table[key]
    folded = {k.lower(): v for k, v in table.items()}
    if key.lower() in folded:
        return folded[key.lower()]
    raise RecordError(
        f"{where}: column {header or column!r}: unknown unit {unit!r}; known units for this "
        f"column: {', '.join(table)}"
    )


def file_row(series: pd.Series, pos: int) -> int:
    """1-based row in the file of position ``pos`` of a (possibly trimmed) column."""
    label = series.index[pos]
    return int(label) + 1 if isinstance(label, int | np.integer) else pos + 1


def to_si(header: str, series: pd.Series, canon: str, unit: str | None, where: str
          ) -> np.ndarray:
    """A used signal column as finite floats in SI; errors name the column and the row.

    Parameters
    ----------
    header : str
        The column's header in the file (for messages).
    series : Series
        Its values as read (text is refused, empty cells are NaN and refused).
    canon : str
        Canonical name, which decides the quantity (:data:`QUANTITY`).
    unit : str or None
        The unit the column is in (None: SI).
    where : str
        The file, for messages.

    Returns
    -------
    (N,) float array in SI units (s, m/s², rad/s, rad/s², rad, m/s).
    """
    values = pd.to_numeric(series, errors="coerce").to_numpy(dtype=float)
    notnum = np.flatnonzero(np.isnan(values) & series.notna().to_numpy())
    if notnum.size:
        row = int(notnum[0])
        raise RecordError(
            f"{where}: column {header!r}, row {file_row(series, row)}: "
            f"{one_line(repr(series.iloc[row]))} is not a number"
        )
    nonfinite = np.flatnonzero(~np.isfinite(values))
    if nonfinite.size:
        row = int(nonfinite[0])
        raise RecordError(
            f"{where}: column {header!r}, row {file_row(series, row)}: value is {values[row]} "
            f"({nonfinite.size} non-finite value(s) in this column); fill or cut them"
        )
    return values * unit_factor(canon, unit, where, header)
