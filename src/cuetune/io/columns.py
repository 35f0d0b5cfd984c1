"""Stage "map columns": which column of the file is which record signal, in what unit.

The file's headers are matched to the canonical names of :mod:`cuetune.io.units` (``t, fx,
..., p, q, r, pdot, ..., phi, theta, psi`` or the Eqn 1 body states): first the log reader's
default mapping, then the user's (``--map CANONICAL=FILE_COLUMN``, a leading ``-`` negates),
which wins for the names it gives; every other header is its own name less its unit. The unit
of each signal is the header's, else the user's ``--unit``, else the one the reader assumed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from ..errors import RecordError
from .base import LogData, listing
from .units import (
    BODY_STATE_COLUMNS,
    EULER_COLUMNS,
    QUANTITY,
    RATE_DOT_COLUMNS,
    parse_header,
    unit_factor,
    unit_key,
)


@dataclass
class ColumnMap:
    """The file's columns named: canonical name → header, and what else travels along.

    Attributes
    ----------
    headers : list of str
        The file's headers as written.
    data : dict
        Canonical name (or a free column's own name) → header.
    negated : set of str
        Canonical names whose column is negated (``--map fz=-Nz``).
    loose : list of str
        Headers that travel as extras only (the reader gave their name to another column).
    reader_units : dict
        Header → the unit the log reader assumed.
    units : dict
        Canonical name → the unit its column is read in (None: SI), set by
        :func:`column_units`.
    """

    headers: list[str]
    data: dict[str, str]
    negated: set[str]
    loose: list[str]
    reader_units: dict[str, str]
    units: dict[str, str | None] = field(default_factory=dict)


def _lookup(headers: list[str]) -> dict[str, str]:
    """A name a mapping may use (the header, or its name without the unit) → header."""
    lookup: dict[str, str] = {}
    for h in headers:
        lookup.setdefault(h, h)
        lookup.setdefault(parse_header(h)[0], h)
    return lookup


def _mapping(headers: list[str], lookup: Mapping[str, str], log: LogData | None,
             columns: Mapping[str, str] | None, where: str
             ) -> tuple[dict[str, tuple[str, bool]], set[str]]:
    """Canonical → (header, negated), the reader's then the user's, and the reader's names."""
    user_map = {str(k): str(v) for k, v in (columns or {}).items()}
    mapping: dict[str, tuple[str, bool]] = {}
    from_reader: set[str] = set()
    for origin, pairs in (("reader", log.columns if log is not None else {}),
                          ("user", user_map)):
        for canon, file_col in pairs.items():
            name_ = str(file_col).strip()
            neg = False
            h = lookup.get(name_)
            if h is None and name_.startswith("-") and name_[1:].strip() in lookup:
                h, neg = lookup[name_[1:].strip()], True
            if h is None:
                raise RecordError(
                    f"{where}: column mapping {canon}={file_col!r}: the file has no column "
                    f"{file_col!r} (columns: {listing(headers)})"
                )
            if origin == "user":  # the user's word wins over the reader's for this column
                for c in [c for c, (hh, _) in mapping.items() if hh == h and c in from_reader]:
                    del mapping[c]
                from_reader.discard(str(canon))
            else:
                from_reader.add(str(canon))
            mapping[str(canon)] = (h, neg)
    return mapping, from_reader


def map_columns(headers: list[str], log: LogData | None, columns: Mapping[str, str] | None,
                where: str, say: Callable[[str], None]) -> ColumnMap:
    """Name every column of the file: the reader's mapping, the user's, then the headers.

    Parameters
    ----------
    headers : list of str
        The file's headers.
    log : LogData or None
        A log reader's answer (its default mapping and units); None for a plain table.
    columns : mapping or None
        The user's mapping, canonical name → file column (``-`` in front negates).
    where : str
        The file, for messages.
    say : callable
        Takes a note (ArduPilot's ``TimeUS`` read as the time, in µs).

    Raises
    ------
    RecordError
        A mapping names a column that is not there, gives a column two names, or two columns
        give one name.
    """
    lookup = _lookup(headers)
    mapping, from_reader = _mapping(headers, lookup, log, columns, where)
    mapped: dict[str, str] = {}  # header -> canonical name, from the mapping
    for canon, (h, _neg) in mapping.items():
        if h in mapped:
            raise RecordError(
                f"{where}: column mapping gives column {h!r} two names, {mapped[h]!r} and "
                f"{canon!r}"
            )
        mapped[h] = canon
    data: dict[str, str] = {}  # canonical -> header
    loose: list[str] = []
    for h in headers:
        canon = mapped.get(h)
        if canon is None:
            canon = parse_header(h)[0]
            if canon in from_reader and mapping[canon][0] != h:
                loose.append(h)  # the reader mapped another column to this name
                continue
        if canon in data:
            hint = " (check the column mapping)" if columns else ""
            raise RecordError(
                f"{where}: columns {data[canon]!r} and {h!r} both give {canon!r}{hint}"
            )
        data[canon] = h
    reader_units = dict(log.units) if log is not None else {}
    if "t" not in data and "TimeUS" in lookup and "TimeUS" not in mapped:
        data["t"] = lookup["TimeUS"]
        data.pop("TimeUS", None)
        reader_units.setdefault(data["t"], "us")
        say("time from column 'TimeUS' in microseconds (ArduPilot's name)")
    negated = {c for c, (_h, neg) in mapping.items() if neg}
    return ColumnMap(headers, data, negated, loose, reader_units)


def column_units(cmap: ColumnMap, units: Mapping[str, str] | None, mat_units: Mapping[str, str],
                 file_fmt: str, where: str, say: Callable[[str], None]) -> dict[str, str | None]:
    """The unit of each named column (sets and returns ``cmap.units``).

    The header's unit (or a MATLAB ``units`` struct's), else the user's ``units``, else the
    reader's assumption; an unknown unit fails whether the column is used or not.

    Raises
    ------
    RecordError
        A unit given for a column the file lacks, a unit that contradicts the header's, an
        unknown unit.
    """
    opt_units = {str(k): str(v) for k, v in (units or {}).items()}
    for canon in opt_units:
        if canon not in cmap.data:
            raise RecordError(
                f"{where}: a unit is given for {canon!r}, which is not a column of the file "
                f"(columns: {listing(cmap.headers)})"
            )
    for canon, h in cmap.data.items():
        name, in_header = parse_header(h)
        in_header = in_header if canon in QUANTITY else None
        in_header = in_header or mat_units.get(h) or mat_units.get(name)
        given = opt_units.get(canon)
        if in_header and given and unit_key(in_header) != unit_key(given):
            raise RecordError(
                f"{where}: column {h!r} is in {in_header!r}, but a unit of {given!r} is given "
                "for it"
            )
        assumed = cmap.reader_units.get(h)
        if given and assumed and unit_key(given) != unit_key(assumed):
            say(f"column {h!r} read in {given} as asked ({file_fmt} reader: {assumed})")
        cmap.units[canon] = in_header or given or assumed
        unit_factor(canon, cmap.units[canon], where, h)  # an unknown unit fails, used or not
    return cmap.units


def used_signals(cmap: ColumnMap, omega_dot: str, where: str, hint: str | None = None
                 ) -> tuple[list[str], bool]:
    """The canonical signals the record is made of, and whether fx, fy, fz are among them.

    Required: ``t, p, q, r`` and ``fx, fy, fz`` or the Eqn 1 body states. ``pdot, qdot,
    rdot`` and the Euler angles are used when present, the angular accelerations not with
    ``omega_dot="derive"`` and all three required with ``"file"``.

    Raises
    ------
    RecordError
        A required column is missing (naming those found, the ``--map`` option and the
        reader's ``hint``), or ``"file"`` without the three angular accelerations.
    """
    data = cmap.data
    missing = [repr(c) for c in ("t", "p", "q", "r") if c not in data]
    has_f = all(c in data for c in ("fx", "fy", "fz"))
    if not has_f:
        need = [c for c in BODY_STATE_COLUMNS if c not in data]
        if need:
            missing += [repr(c) for c in ("fx", "fy", "fz") if c not in data]
            missing += [f"(or the Eqn 1 body states {', '.join(need)})"]
    if missing:
        hint = f"; {hint}" if hint else ""
        raise RecordError(
            f"{where}: missing required column(s) {', '.join(missing)}; found "
            f"{listing(cmap.headers)}; use a column mapping if the names differ (--map "
            f"CANONICAL=FILE_COLUMN){hint}"
        )
    used = ["t", "p", "q", "r", *(("fx", "fy", "fz") if has_f else BODY_STATE_COLUMNS)]
    used += [c for c in (*RATE_DOT_COLUMNS, *EULER_COLUMNS) if c in data and c not in used]
    if omega_dot == "file":
        absent = [c for c in RATE_DOT_COLUMNS if c not in data]
        if absent:
            raise RecordError(
                f"{where}: --omega-dot file: the file has no {', '.join(absent)} column; use "
                "--omega-dot auto or derive (the smoothed derivative of the rates)"
            )
    if omega_dot == "derive":
        used = [c for c in used if c not in RATE_DOT_COLUMNS]
    return used, has_f
