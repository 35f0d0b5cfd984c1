"""Readers for the flight logs people have: one module per format (pvlib ``iotools`` pattern).

============  ===========================================  ==================================
format        files                                         module
============  ===========================================  ==================================
csv           ``.csv``/``.txt`` tables, units in brackets    :mod:`cuetune.io.tables`
              or parentheses (``p[deg/s]``, ``P (deg/s)``)
parquet       ``.parquet``/``.pq``                           :mod:`cuetune.io.tables`
mat           MATLAB ``.mat`` v4-v7                          :mod:`cuetune.io.tables`
jsbsim        JSBSim's ``<output type="CSV">`` (or           :mod:`cuetune.io.jsbsim`
              ``TABULAR``) files
ulog          PX4 ``.ulg``                                   :mod:`cuetune.io.ulog`
dataflash     ArduPilot ``.bin`` and text ``.log``           :mod:`cuetune.io.dataflash`
xplane        X-Plane ``Data.txt`` (``|``-separated)         :mod:`cuetune.io.xplane`
============  ===========================================  ==================================

Each reader module has ``read_<format>(path, source=None) -> LogData`` (:class:`LogData`) and
a ``parse_<format>`` beneath it working on text or parsed messages; the canonical loader
:func:`cuetune.records.load_record` sits on top of all of them. Adding a format is adding a
module and a line in :data:`READERS` and :func:`detect_format`.

The rest of loading is done the same for every format, in stages, each a module here:
:mod:`~cuetune.io.read` (find the reader, read), :mod:`~cuetune.io.columns` (map columns,
their units), :mod:`~cuetune.io.trim`, :mod:`~cuetune.io.convert` (to SI, with
:mod:`~cuetune.io.units`), :mod:`~cuetune.io.timebase` (check time, resample),
:mod:`~cuetune.io.derive` (Eqn 1, attitude, ω̇) and :mod:`~cuetune.io.checks`
(plausibility); :func:`cuetune.records.load_record` composes them.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from pathlib import Path

from ..errors import RecordError
from .base import LogData

#: formats read by :mod:`cuetune.io.tables` (plain tables, no reader of their own)
TABLE_FORMATS = ("csv", "parquet", "mat")
#: format name -> (module, reader function) of the log readers
READERS = {
    "jsbsim": ("jsbsim", "read_jsbsim"),
    "ulog": ("ulog", "read_ulog"),
    "dataflash": ("dataflash", "read_dataflash"),
    "xplane": ("xplane", "read_xplane"),
}
FORMATS = TABLE_FORMATS + tuple(READERS)
_TABLE_SUFFIX = {".csv": "csv", ".txt": "csv", ".parquet": "parquet", ".pq": "parquet",
                 ".mat": "mat"}


def _first_line(path: Path) -> bytes:
    with path.open("rb") as fh:
        head = fh.read(65536)
    return head.split(b"\n", 1)[0].lstrip(b"\xef\xbb\xbf")


def detect_format(path: str | Path) -> tuple[str, str]:
    """The format of ``path`` and how it was told: from the extension, then the header.

    Returns
    -------
    (format, how) : ``format`` is one of :data:`FORMATS`; ``how`` says what decided it.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".ulg":
        return "ulog", "the .ulg extension"
    if suffix == ".bin":
        return "dataflash", "the .bin extension"
    try:
        first = _first_line(path)
    except OSError:
        first = b""
    if suffix == ".log":
        return "dataflash", "the .log extension"
    if suffix in (".csv", ".txt", ".tsv"):
        from .jsbsim import looks_like_jsbsim
        from .xplane import looks_like_xplane

        text = first.decode("latin-1")
        if looks_like_xplane(text):
            return "xplane", "its header: X-Plane Data.txt, '|'-separated 'name,unit' fields"
        if looks_like_jsbsim(text):
            return "jsbsim", "its header: JSBSim text output, 'Time' first, JSBSim's names"
        return "csv", f"the {suffix} extension"
    if suffix in _TABLE_SUFFIX:
        return _TABLE_SUFFIX[suffix], f"the {suffix} extension"
    if first.startswith(b"ULog"):
        return "ulog", "its ULog magic bytes"
    raise RecordError(
        f"{path}: unknown record format {suffix!r}; use .csv, .parquet, .mat, .ulg, .bin, "
        f".log or X-Plane's Data.txt, or name the format (--format {'|'.join(FORMATS)})"
    )


def reader(fmt: str) -> Callable[..., LogData]:
    """The ``read_<format>`` function of a log format (not of the plain table formats)."""
    if fmt not in READERS:
        raise RecordError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    module, func = READERS[fmt]
    return getattr(import_module(f".{module}", __name__), func)


__all__ = ["FORMATS", "LogData", "READERS", "TABLE_FORMATS", "detect_format", "reader"]
