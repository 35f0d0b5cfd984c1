"""Stage "convert units": the signals used, as finite SI floats; the other columns as they are.

Each used column is converted by :func:`cuetune.io.units.to_si` (units of
:mod:`cuetune.io.units`; text, NaN and inf refused with the file's row) and negated when the
mapping says so; every other column travels as an extra under its header, values untouched.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from .columns import ColumnMap
from .units import to_si


def convert(df: pd.DataFrame, cmap: ColumnMap, used: Sequence[str], where: str,
            meta: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The used signals in SI (canonical name → (N,) floats) and the extras (header → values).

    Parameters
    ----------
    df : DataFrame
        The file's rows (trimmed).
    cmap : ColumnMap
        The columns named, with their units (:func:`cuetune.io.columns.column_units`).
    used : sequence of str
        The canonical signals used (:func:`cuetune.io.columns.used_signals`).
    where : str
        The file, for messages.
    meta : dict
        Gets ``units_in_file`` (canonical name → unit converted from) and
        ``negated_columns`` (headers negated), when there are any.
    """
    data = cmap.data
    si = {c: to_si(data[c], df[data[c]], c, cmap.units[c], where) for c in used}
    for c in cmap.negated & set(si):
        si[c] = -si[c]
    extra = {data[c]: df[data[c]].to_numpy() for c in data if c not in used}
    extra.update({h: df[h].to_numpy() for h in cmap.loose})
    converted = {c: cmap.units[c] for c in used if cmap.units[c] is not None}
    if converted:
        meta["units_in_file"] = converted
    if cmap.negated & set(used):
        meta["negated_columns"] = sorted(data[c] for c in cmap.negated & set(used))
    return si, extra
