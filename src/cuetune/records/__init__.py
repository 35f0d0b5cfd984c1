"""Flight records: what an aircraft did, as a uniformly sampled time history.

A :class:`FlightRecord` (:mod:`cuetune.records.record`) holds, in SI units and body axes
(x forward, y right, z down), the time ``t`` [s], the specific force at the c.g. ``f_cg``
[m/s²], the body rates ``omega`` [rad/s] and accelerations ``omega_dot`` [rad/s²], the Euler
angles ``euler`` [rad] when known, the other columns (``extra``) and the provenance (``meta``).

:func:`load_record` (:mod:`cuetune.records.load`) reads CSV, Parquet and MATLAB ``.mat`` files
and flight logs. A column header may carry its unit in brackets (``p[deg/s]``,
``fx[ft/s^2]``, ``fz[g]``); without one the column is SI. The specific force is taken from
``fx, fy, fz`` or, failing those, built from the body states of Eqn 1 (``u, v, w, udot, vdot,
wdot, phi, theta`` with ``p, q, r``). Angular accelerations missing from the file are
differentiated with a Savitzky-Golay filter. Irregular time is resampled onto a uniform grid,
and the record says so in ``meta["resampled"]``. Each of these steps is a stage of
:mod:`cuetune.io`; the names below are re-exported from there, where they now live, so that
``from cuetune.records import ...`` keeps working.

References
----------
Eqn numbers refer to the seed paper (VMPE method, Heliflight-R), see ``DESIGN.md``.
"""

from __future__ import annotations

from ..io.base import jsonable as _jsonable
from ..io.derive import angular_accelerations as _angular_accelerations
from ..io.derive import differentiate, differentiation_window
from ..io.read import OMEGA_DOT_CHOICES, PER_LOAD_KEYS
from ..io.read import check_range as _check_range
from ..io.tables import read_table as _read_table
from ..io.timebase import GAP_FACTOR, UNIFORM_RTOL
from ..io.timebase import check_time as _check_time
from ..io.timebase import resample as _resample
from ..io.units import (
    AXES_XYZ,
    BODY_STATE_COLUMNS,
    CORE_COLUMNS,
    EULER_COLUMNS,
    FT,
    QUANTITY,
    UNITS,
    parse_header,
    unit_factor,
)
from ..io.units import to_si as _to_si
from .load import load_record
from .record import FlightRecord, _check_uniform

_PER_LOAD_KEYS = PER_LOAD_KEYS

__all__ = ["FlightRecord", "load_record", "differentiate", "parse_header", "unit_factor"]
# also importable from here, as before the split (not in __all__, as before)
_REEXPORTED = (AXES_XYZ, BODY_STATE_COLUMNS, CORE_COLUMNS, EULER_COLUMNS, FT, GAP_FACTOR,
               OMEGA_DOT_CHOICES, QUANTITY, UNIFORM_RTOL, UNITS, differentiation_window,
               _angular_accelerations, _check_range, _check_time, _check_uniform, _jsonable,
               _read_table, _resample, _to_si)
