"""The record type: what an aircraft did, as a uniformly sampled time history.

A :class:`FlightRecord` holds, in SI units and body axes (x forward, y right, z down):

* ``t`` [s], uniformly sampled;
* ``f_cg`` [m/s²], specific force at the centre of gravity (``f = a - g``; level at rest it is
  ``(0, 0, -g)``);
* ``omega`` [rad/s], body rates ``p, q, r``;
* ``omega_dot`` [rad/s²], body angular accelerations;
* ``euler`` [rad], Euler angles ``phi, theta, psi`` (3-2-1) when known, else ``None``;
* ``extra``, any other columns (positions, controls, a ``phase`` label...), aligned with ``t``;
* ``meta``, a dict of provenance that travels with the file.

It checks itself on construction (shapes, uniform time, pilot offset), slices, resamples and
saves itself (CSV with a JSON sidecar, or Parquet); :func:`cuetune.records.load_record` makes
one from a file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..aircraft import OFFSET_SOURCES, PilotOffset, check_pilot_offset, resolve_pilot_offset
from ..errors import RecordError
from ..io.base import jsonable as _jsonable
from ..io.timebase import resample as _resample
from ..io.units import AXES_XYZ, EULER_COLUMNS, QUANTITY


@dataclass
class FlightRecord:
    """A uniformly sampled aircraft time history in SI units and body axes.

    Parameters
    ----------
    t : (N,) array, s
        Uniformly spaced sample times.
    f_cg : (N, 3) array, m/s²
        Specific force at the c.g., body axes.
    omega : (N, 3) array, rad/s
        Body angular rates p, q, r.
    omega_dot : (N, 3) array, rad/s²
        Body angular accelerations.
    euler : (N, 3) array, rad, optional
        Euler angles phi, theta, psi (3-2-1).
    extra : DataFrame, optional
        Further columns aligned with ``t`` (not used by the core).
    meta : dict, optional
        Provenance (source file, scenario settings, notes). ``meta["pilot_offset_m"]`` (3
        numbers, m) is the pilot's head from the c.g. in body axes, see :attr:`pilot_offset`.
    name : str
        A short label (file stem or scenario name).
    """

    t: np.ndarray
    f_cg: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    euler: np.ndarray | None = None
    extra: pd.DataFrame | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    name: str = "record"

    def __post_init__(self) -> None:
        self.t = np.ascontiguousarray(self.t, dtype=float)
        n = self.t.shape[0]
        for attr in ("f_cg", "omega", "omega_dot", "euler"):
            val = getattr(self, attr)
            if val is None:
                continue
            arr = np.ascontiguousarray(val, dtype=float)
            if arr.shape != (n, 3):
                raise RecordError(f"{self.name}: {attr} has shape {arr.shape}, expected ({n}, 3)")
            setattr(self, attr, arr)
        if self.extra is not None and len(self.extra) != n:
            raise RecordError(f"{self.name}: extra columns have {len(self.extra)} rows, not {n}")
        if n < 2:
            raise RecordError(f"{self.name}: a record needs at least 2 samples, it has {n}")
        _check_uniform(self.t, self.name)
        if self.meta.get("pilot_offset_m") is not None:
            check_pilot_offset(self.meta["pilot_offset_m"], f"{self.name}: pilot_offset_m")

    @property
    def pilot_offset(self) -> PilotOffset:
        """The pilot's head from the aircraft c.g. and where that came from.

        Set by :func:`load_record` (option → the file's metadata → aircraft → c.g., see
        :mod:`cuetune.aircraft`) or :meth:`set_pilot_offset`; a record built in Python takes
        ``meta["pilot_offset_m"]`` (source ``"record"``), else the c.g. (source ``"cg"``).
        """
        src = self.meta.get("pilot_offset_source")
        vec = self.meta.get("pilot_offset_m")
        if src in OFFSET_SOURCES and (vec is not None or src == "cg"):
            return PilotOffset(np.zeros(3) if vec is None else np.asarray(vec, dtype=float),
                               src, str(self.meta.get("pilot_offset_detail", "")))
        return resolve_pilot_offset(self.meta, where=self.name)

    @property
    def pilot_offset_m(self) -> np.ndarray:
        """Pilot's head from the c.g., body axes (x forward, y right, z down) [m], (3,)."""
        return self.pilot_offset.vector_m

    def set_pilot_offset(self, offset: PilotOffset) -> None:
        """Record ``offset`` in :attr:`meta` (it travels with slices, resampling and files)."""
        keys = ("pilot_offset_m", "pilot_offset_source", "pilot_offset_detail")
        if offset.source == "cg":  # nothing known: the record says nothing (as before loading)
            for key in keys:
                self.meta.pop(key, None)
            return
        self.meta["pilot_offset_m"] = [float(x) for x in offset.vector_m]
        self.meta["pilot_offset_source"] = offset.source
        self.meta["pilot_offset_detail"] = offset.detail

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Sample interval [s]."""
        return float((self.t[-1] - self.t[0]) / (self.n - 1))

    @property
    def rate_hz(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Length of the record [s]."""
        return float(self.t[-1] - self.t[0])

    def to_frame(self) -> pd.DataFrame:
        """All signals as a DataFrame with SI column names (``t, fx, ..., rdot, phi...``)."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        for i, a in enumerate(AXES_XYZ):
            cols[f"f{a}"] = self.f_cg[:, i]
        for i, a in enumerate("pqr"):
            cols[a] = self.omega[:, i]
        for i, a in enumerate("pqr"):
            cols[f"{a}dot"] = self.omega_dot[:, i]
        if self.euler is not None:
            for i, a in enumerate(EULER_COLUMNS):
                cols[a] = self.euler[:, i]
        df = pd.DataFrame(cols)
        if self.extra is not None:
            extra = self.extra.reset_index(drop=True)
            df = pd.concat([df, extra.drop(columns=[c for c in extra if c in df])], axis=1)
        return df

    def slice(self, t_start: float | None = None, t_end: float | None = None) -> FlightRecord:
        """The part of the record with ``t_start <= t <= t_end`` [s]."""
        mask = np.ones(self.n, dtype=bool)
        if t_start is not None:
            mask &= self.t >= t_start - 1e-9
        if t_end is not None:
            mask &= self.t <= t_end + 1e-9
        return FlightRecord(
            t=self.t[mask], f_cg=self.f_cg[mask], omega=self.omega[mask],
            omega_dot=self.omega_dot[mask],
            euler=None if self.euler is None else self.euler[mask],
            extra=None if self.extra is None else self.extra.loc[mask].reset_index(drop=True),
            meta=dict(self.meta), name=self.name,
        )

    def resample(self, rate_hz: float) -> FlightRecord:
        """The record on a uniform grid at ``rate_hz`` [Hz], by linear interpolation.

        The same interpolation as :func:`load_record` uses for irregular files (angles
        unwrapped, numeric extras interpolated, labels held). No anti-alias filter is applied
        when the rate is lowered.
        """
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise RecordError(f"{self.name}: resampling rate must be a positive number of Hz")
        frame = self.to_frame()
        core = [c for c in frame.columns if c in QUANTITY]
        si = {c: frame[c].to_numpy(dtype=float) for c in core}
        extra = {c: frame[c].to_numpy() for c in frame.columns if c not in QUANTITY}
        t, si, extra = _resample(self.t, si, extra, float(rate_hz), self.name)

        def stack(*names: str) -> np.ndarray:
            return np.column_stack([si[c] for c in names])

        meta = dict(self.meta)
        meta["resampled"] = {"rate_hz": float(rate_hz), "from_rate_hz": self.rate_hz}
        return FlightRecord(t=t, f_cg=stack("fx", "fy", "fz"), omega=stack("p", "q", "r"),
                            omega_dot=stack("pdot", "qdot", "rdot"),
                            euler=None if self.euler is None else stack(*EULER_COLUMNS),
                            extra=pd.DataFrame(extra) if extra else None, meta=meta,
                            name=self.name)

    def save(self, path: str | Path) -> Path:
        """Write the record as CSV (with a ``.json`` metadata sidecar) or Parquet (metadata inside).

        The format follows the extension: ``.csv`` or ``.parquet``/``.pq``. The file is written
        to a temporary name first and moved into place, so a failure leaves nothing half-written.
        """
        path = Path(path)
        df = self.to_frame()
        meta = {"name": self.name, **_jsonable(self.meta)}
        suffix = path.suffix.lower()
        tmp = path.with_name(path.name + ".part")
        side = path.with_suffix(path.suffix + ".json")
        side_tmp = side.with_name(side.name + ".part")
        try:
            if suffix == ".csv":
                # 12 significant digits: 1e-12 relative, far below any measured signal
                df.to_csv(tmp, index=False, float_format="%.12g")
                side_tmp.write_text(json.dumps(meta, indent=2), encoding="utf-8")
                tmp.replace(path)
                side_tmp.replace(side)
            elif suffix in (".parquet", ".pq"):
                import pyarrow as pa
                import pyarrow.parquet as pq

                table = pa.Table.from_pandas(df, preserve_index=False)
                md = dict(table.schema.metadata or {})
                md[b"cuetune"] = json.dumps(meta).encode()
                pq.write_table(table.replace_schema_metadata(md), tmp)
                tmp.replace(path)
            else:
                raise RecordError(f"{path}: unknown record format {suffix!r}; use .csv or .parquet")
        finally:
            for part in (tmp, side_tmp):
                if part.exists():
                    part.unlink()
        return path


def _check_uniform(t: np.ndarray, name: str, rtol: float = 1e-6) -> None:
    """Raise unless ``t`` is strictly increasing with a constant step (to ``rtol``)."""
    d = np.diff(t)
    if not np.all(np.isfinite(t)):
        row = int(np.flatnonzero(~np.isfinite(t))[0])
        raise RecordError(f"{name}: time is not finite at row {row}")
    if np.any(d <= 0):
        row = int(np.flatnonzero(d <= 0)[0]) + 1
        raise RecordError(f"{name}: time does not increase at row {row} (t={t[row]!r} s)")
    step = (t[-1] - t[0]) / (len(t) - 1)
    if np.max(np.abs(d - step)) > rtol * max(step, 1e-12) + 1e-9:
        raise RecordError(
            f"{name}: time is not uniformly sampled; load it with load_record(), which resamples"
        )
