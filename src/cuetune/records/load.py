"""The loader: :func:`load_record` composes the stages of :mod:`cuetune.io` into a record.

The stages, in order (each a short function with its own tests, ``tests/test_io_stages.py``):

1. check the request and read the file (:mod:`cuetune.io.read`: the format's reader, or
   :mod:`cuetune.io.tables` for CSV, Parquet and MATLAB files), start the metadata;
2. map the columns onto the canonical names and find their units (:mod:`cuetune.io.columns`);
3. trim to ``start_s <= t <= end_s`` in the file's time (:mod:`cuetune.io.trim`);
4. convert the used signals to SI (:mod:`cuetune.io.convert`, :mod:`cuetune.io.units`);
5. check the time and make it uniform, rebuilt or resampled (:mod:`cuetune.io.timebase`);
6. derive the specific force (given, or Eqn 1), the attitude and ω̇ (:mod:`cuetune.io.derive`);
7. run the plausibility checks between them (:mod:`cuetune.io.checks`);
8. resolve the pilot offset (:func:`cuetune.aircraft.resolve_pilot_offset`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ..aircraft import resolve_pilot_offset
from ..io import checks
from ..io.columns import column_units, map_columns, used_signals
from ..io.convert import convert
from ..io.derive import angular_accelerations, body_signals
from ..io.read import Notes, check_request, read_source, start_meta
from ..io.timebase import check_time, regrid
from ..io.trim import trim
from .record import FlightRecord


def load_record(
    path: str | Path,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    rate_hz: float | None = None,
    name: str | None = None,
    warn: Callable[[str], None] | None = None,
    *,
    fmt: str | None = None,
    source: str | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    check: bool = True,
    omega_dot: str = "auto",
    pilot_offset_m: Any = None,
    aircraft: Any = None,
) -> FlightRecord:
    """Load a flight record from a table (CSV, Parquet, MATLAB) or a flight log.

    Parameters
    ----------
    path : file path
        ``.csv`` (a header line; ``,``, or ``;``/tab when the header has no comma; metadata in a
        ``<file>.csv.json`` sidecar), ``.parquet`` (metadata inside), ``.mat`` (MATLAB v4-v7,
        one vector per signal, optional ``units`` struct naming the unit of each), or a log
        read by :mod:`cuetune.io`: JSBSim CSV output, PX4 ``.ulg``, ArduPilot ``.bin``/``.log``,
        X-Plane ``Data.txt``.
    columns : mapping, optional
        Canonical name → name in the file, for files whose names differ, e.g.
        ``{"fx": "AccX", "p": "RollRate"}``. The file's name may be given with or without its
        unit; a leading ``-`` negates the column (``{"fz": "-Nz"}``). Overrides a reader's
        own mapping for that name.
    units : mapping, optional
        Canonical name → unit, for columns whose header carries none (``{"p": "deg/s"}``);
        overrides the unit a log reader assumed. Time may be in ``s, ms, us, ns, min``.
    rate_hz : float, optional
        Resample onto this uniform rate [Hz]. Default: keep a uniform file as it is and resample
        an irregular one at its median rate.
    name : str, optional
        Label of the record (default: the stored name, else the file stem).
    warn : callable, optional
        Called with a message for each change made to the data (resampling, differentiation).
    fmt : str, optional
        ``"csv"``, ``"parquet"``, ``"mat"``, ``"jsbsim"``, ``"ulog"``, ``"dataflash"`` or
        ``"xplane"``; default: detected from the extension and the header (the notes say which).
    source : str, optional
        For logs with several IMUs or topics, which one (``"IMU2"``, ``"1"``,
        ``"sensor_combined"``...); default the primary one, named in the notes.
    start_s, end_s : float, optional
        Keep only ``start_s <= t <= end_s`` [s, in the file's time] (before resampling).
    check : bool
        Run the plausibility checks of :mod:`cuetune.io.checks` (units and signs); False skips
        them (the CLI's ``--no-check``).
    omega_dot : {"auto", "file", "derive"}
        Angular accelerations: the file's own where it has them, else the smoothed derivative
        of the rates (``auto``); the file's, all three required (``file``); the derivative
        always (``derive``). The notes say which were used, and how far the file's differ from
        the derivative.
    pilot_offset_m : 3 numbers or ``"X,Y,Z"``, optional
        Pilot's head from the c.g. [m], body axes; wins over the file's ``pilot_offset_m``.
    aircraft : preset name or TOML path, optional
        Aircraft whose pilot offset is used when neither the option nor the file gives one
        (:func:`cuetune.aircraft.resolve_pilot_offset`; else the c.g. itself).

    Returns
    -------
    FlightRecord
        In SI units. ``meta`` holds the file's stored metadata, ``source_file``, ``format``,
        ``units_in_file`` (the units converted from), ``resampled`` (if it was), ``trimmed``,
        ``omega_dot_source`` and ``loader_notes`` (every choice and change the loader made,
        earlier loads' notes first). Columns that are not used (positions, labels, unused body
        states) travel in ``extra`` under their header as written, values untouched except for
        resampling and trimming.

    Raises
    ------
    RecordError
        Missing or unreadable file, empty file, missing required column, NaN or inf, a string in
        a numeric column, duplicated or decreasing time, a gap, a single sample, an unknown unit,
        a column mapping naming a column that is not there, a failed plausibility check. The
        message is one line naming the file, the column and the row (rows count the samples
        from 1, the header not included) and, for a check, the option that fixes it.
    """
    path = Path(path)
    where = str(path)
    check_request(path, rate_hz, omega_dot, start_s, end_s)
    src = read_source(path, fmt, source)
    meta, stored_name, earlier_notes = start_meta(src, source)
    notes = Notes(path, warn, earlier_notes)
    for msg in src.notes:
        notes.say(msg)
    say = notes.say
    # the columns named, their units, the signals used; the rows kept (in the file's time)
    cmap = map_columns([str(c) for c in src.data.columns], src.log, columns, where, say)
    column_units(cmap, units, src.units, src.fmt, where, say)
    used, has_f = used_signals(cmap, omega_dot, where, src.log.hint if src.log else None)
    df, rows = trim(src.data, cmap, start_s, end_s, where, say, meta)
    si, extra = convert(df, cmap, used, where, meta)
    # time: increasing, no gaps; uniform (rebuilt without float jitter) or resampled
    check_time(si["t"], cmap.data["t"], where, rows)
    cols = checks.columns_read(cmap.data, cmap.units, cmap.negated, used)
    if check:
        checks.check_samples(si["t"], si, cols, rows, where)
    t, si, extra = regrid(si["t"], si, extra, rate_hz, where, say, meta)
    dt = float((t[-1] - t[0]) / (t.size - 1))
    # specific force at the c.g. (given, or Eqn 1), attitude, angular accelerations
    omega, f_cg, euler, psi_known = body_signals(si, has_f, say, meta)
    if check:
        checks.check_signals(t, omega, f_cg, euler, psi_known, cols, where, not has_f, say)
    quiet = src.log is None and omega_dot != "file"  # a plain table: say only what was done
    omega_dot_arr = angular_accelerations(omega, si, dt, cmap.data, omega_dot, meta, say, quiet)
    if check:
        checks.check_file_omega_dot(si, omega, dt, cols, where)
    meta["source_file"] = where
    offset = resolve_pilot_offset(meta, pilot_offset_m, aircraft, where)
    if notes.notes:
        meta["loader_notes"] = notes.notes
    rec = FlightRecord(t=t, f_cg=f_cg, omega=omega, omega_dot=omega_dot_arr, euler=euler,
                       extra=pd.DataFrame(extra) if extra else None, meta=meta,
                       name=name or str(stored_name or path.stem))
    rec.set_pilot_offset(offset)
    return rec
