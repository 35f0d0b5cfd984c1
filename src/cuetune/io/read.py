"""Stage "read": check the request, find the file's reader and read it, start the metadata.

:func:`read_source` finds the format (asked, or told by :func:`cuetune.io.detect_format`),
reads a plain table itself (:mod:`cuetune.io.tables`) or hands a log to its reader, and
returns a :class:`Source`: the table with the log's own column names, what the file says
about itself, and what the reading chose. :func:`start_meta` keeps what an earlier load
stored (a saved record's provenance) and drops what described that load only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import RecordError
from .base import LogData, num, one_line

OMEGA_DOT_CHOICES = ("auto", "file", "derive")
#: metadata keys that describe one load, not the data: dropped when a saved record is reloaded
PER_LOAD_KEYS = ("source_file", "units_in_file", "format", "log_source", "trimmed",
                 "omega_dot_source", "omega_dot_comparison", "negated_columns",
                 "pilot_offset_source", "pilot_offset_detail")


@dataclass
class Source:
    """A file as read, before any column is interpreted.

    Attributes
    ----------
    data : DataFrame
        One row per sample, columns named as in the file.
    meta : dict
        What the file stores about itself (a saved record's metadata, a log's).
    units : dict
        Column → unit named inside the file apart from the headers (a MATLAB ``units``
        struct).
    notes : list of str
        What the reading told or chose (format, IMU, rows dropped...).
    log : LogData or None
        The log reader's answer (default mapping, units, hint); None for a plain table.
    fmt : str
        The format read (one of :data:`cuetune.io.FORMATS`).
    """

    data: pd.DataFrame
    meta: dict[str, Any]
    units: dict[str, str]
    notes: list[str]
    log: LogData | None
    fmt: str


@dataclass
class Notes:
    """The loader's notes on one load, each also passed to ``warn`` prefixed by the file."""

    path: Path
    warn: Callable[[str], None] | None = None
    notes: list[str] = field(default_factory=list)

    def say(self, msg: str) -> None:
        """Note ``msg`` (and warn with it)."""
        self.notes.append(msg)
        if self.warn is not None:
            self.warn(f"{self.path}: {msg}")


def check_request(path: Path, rate_hz: float | None, omega_dot: str, start_s: float | None,
                  end_s: float | None) -> None:
    """Refuse a bad option or a path that is not a file, before anything is read.

    Parameters
    ----------
    path : Path
        The file asked for.
    rate_hz : float or None
        Resampling rate [Hz]; must be positive and finite.
    omega_dot : str
        One of :data:`OMEGA_DOT_CHOICES`.
    start_s, end_s : float or None
        Trimming bounds [s]; finite, ``end_s`` after ``start_s``.
    """
    where = str(path)
    if rate_hz is not None and not (np.isfinite(rate_hz) and rate_hz > 0):
        raise RecordError(f"{where}: resampling rate {rate_hz!r} Hz: must be a positive number")
    if omega_dot not in OMEGA_DOT_CHOICES:
        raise RecordError(f"{where}: omega_dot {omega_dot!r}: choose one of "
                          f"{', '.join(OMEGA_DOT_CHOICES)}")
    check_range(start_s, end_s, where)
    if not path.exists():
        raise RecordError(f"{where}: file not found")
    if not path.is_file():
        raise RecordError(f"{where}: not a file")


def check_range(start_s: float | None, end_s: float | None, where: str) -> None:
    """``start_s``, ``end_s`` [s] are finite times (or None) and ``end_s`` is after ``start_s``."""
    for opt, v in (("--start", start_s), ("--end", end_s)):
        if v is not None and not (isinstance(v, int | float) and math.isfinite(v)):
            raise RecordError(f"{where}: {opt} {v!r}: must be a finite time in seconds")
    if start_s is not None and end_s is not None and end_s <= start_s:
        raise RecordError(f"{where}: --end {num(end_s)} s is not after --start "
                          f"{num(start_s)} s")


def read_source(path: Path, fmt: str | None, source: str | None) -> Source:
    """The file's table, metadata, units and notes, through the reader of its format.

    Parameters
    ----------
    path : Path
        An existing file.
    fmt : str or None
        The format (one of :data:`cuetune.io.FORMATS`); None: detected.
    source : str or None
        Which IMU or topic of a log; refused for a plain table.
    """
    from . import FORMATS, TABLE_FORMATS, detect_format, reader
    from .tables import read_table

    if fmt is None:
        fmt, how = detect_format(path)
        told = f"format {fmt}, told by {how}"
    else:
        fmt = str(fmt).lower()
        if fmt not in FORMATS:
            raise RecordError(f"{path}: unknown format {fmt!r}; choose one of "
                              f"{', '.join(FORMATS)}")
        told = f"format {fmt} (as asked)"
    if fmt in TABLE_FORMATS:
        if source is not None:
            raise RecordError(f"{path}: --source {source!r} applies to logs with several IMUs "
                              f"or topics (ulog, dataflash), not to a {fmt} file")
        df, meta, units, notes = read_table(path, fmt)
        return Source(df, meta, units, notes, None, fmt)
    try:
        log = reader(fmt)(path, source=source)
    except RecordError:
        raise
    except (OSError, ValueError, KeyError, IndexError, TypeError, EOFError) as exc:
        raise RecordError(f"{path}: not a readable {fmt} file ({one_line(exc)})") from None
    if log.data.shape[0] == 0:
        raise RecordError(f"{path}: the {fmt} file holds no data rows")
    return Source(log.data, dict(log.meta), {}, [told, *log.notes], log, fmt)


def start_meta(src: Source, source: str | None) -> tuple[dict[str, Any], Any, list[str]]:
    """The record's metadata to start from, its stored name and the notes of earlier loads.

    A saved record's metadata is kept, less :data:`PER_LOAD_KEYS` (they described the load
    that made it); a log adds what it says about itself, its ``format`` and the ``--source``.
    """
    meta = dict(src.meta)
    stored_name = meta.pop("name", None)
    notes: list[str] = [str(n) for n in meta.pop("loader_notes", None) or []]
    for key in PER_LOAD_KEYS:  # these describe this load, not an earlier one
        meta.pop(key, None)
    if src.log is not None:  # a log: say what was read and how (a plain table says nothing new)
        meta.update(src.log.meta)
        meta["format"] = src.fmt
        if source is not None:
            meta["log_source"] = str(source)
    return meta, stored_name, notes
