"""The tuner's state and every answer of its JSON API, with no HTTP in it.

A :class:`TunerSession` holds the loaded records, each prepared once on the platform
(:func:`cuetune.assess.prepare_record`, which takes the pilot's offset from the record), the start
MTS and the MTS last assessed. Every number it returns comes from :func:`cuetune.assess.assess`
and :meth:`cuetune.assess.Assessment.to_dict`, the functions behind ``cuetune assess --json``;
the signals for the plots are the columns of :func:`cuetune.assess.signals_frame`, decimated.

The server (:mod:`cuetune.tuner.server`) only routes requests here, so the whole API can be
tested without HTTP or a browser.

A session may tune a motion drive of another family (:mod:`cuetune.mda`) instead of a CWA
MTS: its controls are then the family's parameters (``SPECS``: bounds, units, log scale), the
drive travels as its file's structure (``family``, ``name``, ``parameters``, ``bounds``,
``settings``), every number comes from :func:`cuetune.mda.assess_drive` (the chain ``cuetune
assess --mts`` uses for that family), there are no Sinacori points (no 1 rad/s filter gain is
defined for every family) and the optimiser is :func:`cuetune.mda.tune.optimise_drive`.
"""

from __future__ import annotations

import math
import os
import tempfile
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .. import kernel as K
from ..assess import Assessment, assess, prepare_record
from ..criteria.sinacori import DEFAULT_CRITERION, get_criterion, sinacori
from ..errors import CuetuneError, TuningError
from ..frames import G0
from ..mda.base import MotionDrive
from ..mda.registry import drive_from_dict, load_drive
from ..mda.score import assess_drive
from ..metrics import AXES, DOFS
from ..optimise import DEFAULT_MARGIN, METHODS, SearchInterrupted, optimise
from ..perception import OTOLITH, Thresholds
from ..platform import Platform
from ..records import FlightRecord
from ..tuning import (
    CHANNELS,
    DEFAULT_BOUNDS,
    ROTATIONAL,
    TILT,
    TRANSLATIONAL,
    TUNED_NAMES,
    MotionTuningSet,
    load_mts,
)

#: samples per signal sent to the page for the plots (the metrics use every sample)
DEFAULT_POINTS = 800
MIN_POINTS, MAX_POINTS = 10, 100_000
#: decimals kept in the decimated signals (m/s², deg/s, m, deg): far below what a plot resolves
SIGNAL_DECIMALS = 5
#: perceived heave at rest in 1 g [m/s²] (the otolith's steady response to -g, z down): the
#: page plots perceived heave as the change from it, like the report's perceived-motion figure
HEAVE_LEVEL_M_S2 = float(OTOLITH.dc_gain * (-G0))
#: bounds of the fixed settings offered by the page (the MTS file's own validation limits)
FIXED_BOUNDS: dict[str, tuple[float, float]] = {
    "zeta": (0.05, 10.0),
    "wb": (0.0, 100.0),
    "rate_limit_deg_s": (0.0, 60.0),
    "accel_limit_deg_s2": (0.0, 200.0),
    "level_m_s2": (0.01, 100.0),
    "level_deg_s": (0.1, 1000.0),
}


def robust_mean(values: Sequence[float | None]) -> float | None:
    """Mean over the records of a per-record number, ``None`` if any record has none."""
    if not values or any(v is None for v in values):
        return None
    return float(np.mean(np.asarray(values, dtype=float)))


#: what a session tunes: a CWA MTS or a motion drive of another family
Tuned = MotionTuningSet | MotionDrive


def mts_from_json(data: Any) -> Tuned:
    """An MTS from its TOML structure given as JSON (a dict), or a drive of another family
    when it has ``family`` (not ``"cwa"``); bad input raises TuningError."""
    if not isinstance(data, dict):
        raise TuningError("mts: expected an object in the MTS file's structure")
    if data.get("family", "cwa") != "cwa":
        return drive_from_dict(data, "mts")
    data = {k: v for k, v in data.items() if k != "family"}
    try:
        return MotionTuningSet.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
        raise TuningError(f"mts: {loc}: {msg}") from None


def mts_to_json(mts: Tuned) -> dict[str, Any]:
    """The MTS (or drive) in its TOML file's structure as JSON-ready data (see
    :func:`mts_from_json`); a drive's ``bounds`` holds every parameter's search bounds."""
    if isinstance(mts, MotionDrive):
        lo, hi = mts.bounds()
        return {"family": mts.FAMILY, "name": mts.name, "description": mts.description,
                "parameters": mts.values,
                "bounds": {n: [float(a), float(b)] for n, a, b in zip(mts.names, lo, hi,
                                                                      strict=True)},
                "settings": dict(mts.settings)}
    data = mts.model_dump(mode="json")
    data["bounds"] = {k: list(v) for k, v in mts.bounds.items()}
    return data


def mts_from_toml(text: str, name: str = "loaded.toml") -> Tuned:
    """Parse MTS TOML text with :func:`cuetune.tuning.load_mts` (same checks and messages);
    a file with ``family`` (not ``"cwa"``) with :func:`cuetune.mda.load_drive`."""
    safe = Path(name).name or "loaded.toml"
    if not safe.lower().endswith(".toml"):
        safe += ".toml"
    with tempfile.TemporaryDirectory(prefix="cuetune-tuner-") as tmp:
        path = Path(tmp) / safe
        path.write_text(text, encoding="utf-8")
        family = _family_of(text)
        mts = load_mts(path) if family == "cwa" else load_drive(path)
    return mts


def _family_of(text: str) -> Any:
    """The ``family`` key of a TOML text (``"cwa"`` when absent or the text is not TOML: the
    MTS loader then says what is wrong)."""
    import tomllib

    try:
        return tomllib.loads(text).get("family", "cwa")
    except tomllib.TOMLDecodeError:
        return "cwa"


def decimate_index(n: int, points: int) -> np.ndarray:
    """Indices of at most about ``points`` evenly strided samples of ``n``, last sample included."""
    stride = max(1, math.ceil(n / max(2, points)))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def _rounded(x: np.ndarray) -> list[float]:
    return np.round(np.asarray(x, dtype=float), SIGNAL_DECIMALS).tolist()


class TunerSession:
    """Records prepared once on a platform, the start MTS, the current MTS, an optimiser job.

    Parameters
    ----------
    records : flight records (each assessed at its own rate, as ``cuetune assess`` does)
    start : the start MTS (shown beside the current one), or a drive of another family (the
        session then tunes that family's parameters)
    platform : the motion platform
    axes : axes averaged in the VMPE (default all six), as ``cuetune assess --axes``
    thresholds : perception thresholds (default SIMONA)
    """

    def __init__(self, records: Sequence[FlightRecord], start: Tuned,
                 platform: Platform, axes: Sequence[str] | None = None,
                 thresholds: Thresholds | None = None) -> None:
        if not records:
            raise CuetuneError("no records to tune on: give at least one flight record")
        if isinstance(start, MotionDrive) and start.FAMILY == "cwa":
            start = start.mts  # type: ignore[attr-defined]
        #: the family tuned: "cwa" (an MTS) or a motion drive family's name
        self.family = start.FAMILY if isinstance(start, MotionDrive) else "cwa"
        self.records = list(records)
        self.platform = platform
        self.axes = list(axes) if axes else None
        self.thresholds = thresholds or Thresholds()
        self.preps: list[K.Prepared] = [prepare_record(r, platform, self.thresholds)
                                        for r in self.records]
        self.start = start
        self.current = start
        self._pool = ThreadPoolExecutor(max_workers=max(1, min(len(self.records),
                                                                os.cpu_count() or 1)),
                                        thread_name_prefix="cuetune-tuner-assess")
        self._criterion = get_criterion(DEFAULT_CRITERION)
        self._lock = threading.Lock()
        self._job: dict[str, Any] | None = None
        self._job_lock = threading.Lock()
        self.start_result = self.assess_all(start, remember=False)

    # ----- assessment -----------------------------------------------------------------------
    def _check_family(self, mts: Tuned) -> None:
        """Refuse an MTS or drive of another family than the session's."""
        family = mts.FAMILY if isinstance(mts, MotionDrive) else "cwa"
        if family != self.family:
            raise CuetuneError(f"mts: family {family!r}, but this session tunes family "
                               f"{self.family!r}: restart `cuetune tune --mts` with the other "
                               "file")

    def assessments(self, mts: Tuned, signals_for: int | None = None) -> list[Assessment]:
        """:func:`assess` (or, for a drive, :func:`cuetune.mda.assess_drive`) on every
        record (signals only for record ``signals_for``)."""
        how = assess_drive if isinstance(mts, MotionDrive) else assess

        def one(i: int) -> Assessment:
            return how(self.records[i], mts, self.platform, axes=self.axes,  # type: ignore
                       thresholds=self.thresholds, signals=(i == signals_for),
                       prepared=self.preps[i])

        # the compiled loop releases the GIL: the records run side by side on the cores
        return list(self._pool.map(one, range(len(self.records))))

    def assess_all(self, mts: Tuned, view: dict[str, Any] | None = None,
                   remember: bool = True) -> dict[str, Any]:
        """The answer of ``POST /api/assess``.

        Returns
        -------
        dict
            ``records``: :meth:`Assessment.to_dict` of each record (what ``cuetune assess --json``
            writes); ``robust_mean_vmpe_nrmse_percent``: their VMPE's mean [%]; ``sinacori``: the
            gain and phase at 1 rad/s of each channel; with ``view`` (``{"record": i, "points":
            n}``) also ``view``: that record's signals decimated for the plots.
        """
        self._check_family(mts)
        sel = None
        points = DEFAULT_POINTS
        if view is not None:
            sel = view.get("record", 0)
            points = view.get("points", DEFAULT_POINTS)
            if not (isinstance(sel, int) and 0 <= sel < len(self.records)):
                raise CuetuneError(f"view.record {sel!r}: give the index of one of the "
                                   f"{len(self.records)} records, from 0")
            if not (isinstance(points, int) and MIN_POINTS <= points <= MAX_POINTS):
                raise CuetuneError(f"view.points {points!r}: give a whole number from "
                                   f"{MIN_POINTS} to {MAX_POINTS}")
        t0 = time.perf_counter()
        results = self.assessments(mts, sel)
        dicts = [a.to_dict() for a in results]
        out: dict[str, Any] = {
            "records": dicts,
            "robust_mean_vmpe_nrmse_percent": robust_mean([d["vmpe_nrmse_percent"]
                                                           for d in dicts]),
            "mts": mts_to_json(mts),
            "sinacori": ({} if isinstance(mts, MotionDrive)
                         else sinacori_points(mts, self._criterion)),
        }
        if sel is not None:
            out["view"] = self.view(results[sel], sel, points)
        out["server_ms"] = 1000.0 * (time.perf_counter() - t0)
        if remember:
            with self._lock:
                self.current = mts
        return out

    def view(self, result: Assessment, index: int, points: int) -> dict[str, Any]:
        """Decimated signals of one assessment: perceived motion, pose, actuator use.

        Perceived specific force in m/s², perceived rates in deg/s (the units of the RMSE
        columns), platform position in m and attitude in deg (inertial, z down), actuator use
        signed in percent of the half stroke. Perceived heave is the change from the 1 g
        perceived level (``heave_level_m_s2``, the otolith's steady response to -g), as the
        report plots it (:func:`cuetune.report.figures.plot_perceived`): the error is the same,
        the plot no longer sits 9 m/s² off zero.
        """
        sig = result.signals
        assert sig is not None
        idx = decimate_index(len(sig), points)
        col = {c: sig[c].to_numpy() for c in sig.columns}
        perceived: dict[str, Any] = {}
        for i, a in enumerate(AXES):
            unit, conv = ("m_s2", 1.0) if i < 3 else ("rad_s", math.degrees(1.0))
            level = HEAVE_LEVEL_M_S2 if a == "heave" else 0.0
            perceived[a] = {
                "aircraft": _rounded(col[f"ac_perceived_{a}_{unit}"][idx] * conv - level),
                "simulator": _rounded(col[f"sim_perceived_{a}_{unit}"][idx] * conv - level)}
        pose = {**{d: _rounded(col[f"pos_{d}_m"][idx]) for d in DOFS[:3]},
                **{d: _rounded(np.degrees(col[f"ang_{d}_rad"][idx])) for d in DOFS[3:]}}
        legs = [_rounded(100.0 * col[f"leg{i + 1}_stroke_use"][idx]) for i in range(6)]
        return {"record": index, "t": _rounded(col["t"][idx]), "perceived": perceived,
                "heave_level_m_s2": HEAVE_LEVEL_M_S2,
                "pose": pose, "stroke_use_percent": legs,
                "beyond": np.asarray(col["beyond_envelope"][idx] | col["beyond_stroke"][idx],
                                     dtype=int).tolist()}

    # ----- what the page needs once ---------------------------------------------------------
    def info(self) -> dict[str, Any]:
        """The answer of ``GET /api/session``: records, controls, platform geometry, regions;
        ``family`` the family tuned, ``tuned`` its controls (a drive's: every parameter of its
        ``SPECS``, with its unit and description)."""
        crit = self._criterion
        hexa = self.platform.hexapod
        return {
            "records": [{"name": r.name, "samples": r.n, "rate_hz": r.rate_hz,
                         "duration_s": r.duration,
                         "pilot_offset_m": _pilot_offset(r),
                         "pilot_offset": _pilot_offset_text(r)} for r in self.records],
            "platform": {
                "name": self.platform.name,
                "base_joints_m": hexa.base_joints.tolist(),
                "top_joints_m": hexa.top_joints.tolist(),
                "r_z_m": self.platform.r_z_m.tolist(),
            },
            "axes": list(AXES),
            "rmse_units": {a: ("m/s^2" if i < 3 else "deg/s") for i, a in enumerate(AXES)},
            "channels": {"translational": list(TRANSLATIONAL), "rotational": list(ROTATIONAL),
                         "tilt": list(TILT), "all": list(CHANNELS)},
            "family": self.family,
            "tuned": self._controls(),
            "fixed_bounds": {k: list(v) for k, v in FIXED_BOUNDS.items()},
            "start": mts_to_json(self.start),
            "start_result": self.start_result,
            "sinacori_regions": {
                "criterion": crit.name, "title": crit.title,
                "polygons": {k: v.tolist() for k, v in crit.polygons.items()},
            },
            "optimise_methods": list(METHODS),
        }

    def _controls(self) -> list[dict[str, Any]]:
        """The sliders: the CWA's tuned coefficients, or a drive's parameters."""
        start = self.start
        if isinstance(start, MotionDrive):
            lo, hi = start.bounds()
            return [{"name": s.name, "min": float(a), "max": float(b), "default_min": s.lo,
                     "default_max": s.hi, "log": s.log, "unit": "" if s.unit == "-" else s.unit,
                     "description": s.description}
                    for s, a, b in zip(start.SPECS, lo, hi, strict=True)]
        lo, hi = start.tuned_bounds()
        return [{"name": n, "min": float(a), "max": float(b),
                 "default_min": DEFAULT_BOUNDS[n][0], "default_max": DEFAULT_BOUNDS[n][1],
                 "log": n.endswith(".wn"), "unit": "rad/s" if n.endswith(".wn") else ""}
                for n, a, b in zip(TUNED_NAMES, lo, hi, strict=True)]

    def current_mts(self) -> dict[str, Any]:
        """The answer of ``GET /api/mts``: the MTS last assessed (or loaded, or optimised)."""
        with self._lock:
            return mts_to_json(self.current)

    # ----- optimiser in a background thread -------------------------------------------------
    def start_optimise(self, mts: Tuned, budget: int = 2000, method: str = "de",
                       seed: int = 0, free: str = "all", margin: float = DEFAULT_MARGIN,
                       robust: str = "mean") -> dict[str, Any]:
        """Run :func:`cuetune.optimise.optimise` from ``mts`` in a background thread.

        The objective is the VMPE (Eqn 14) over the session's axes, combined over the records
        by their ``robust`` ``"mean"`` or worst (``"max"``); every limit of every record at or
        below ``1 - margin`` (the optimiser's default headroom). A cancelled run keeps the best
        MTS within the limits found so far as its ``result``, when there is one.

        A drive of another family is tuned by :func:`cuetune.mda.tune.optimise_drive` (CMA-ES
        then a compass search over its parameters; ``method`` and ``free`` do not apply); a
        cancelled run of it stops after its current generation with no result.
        """
        self._check_family(mts)
        if method not in METHODS:
            raise CuetuneError(f"unknown method {method!r}; choose {', '.join(METHODS)}")
        if not isinstance(budget, int) or budget < 1:
            raise CuetuneError(f"budget must be a positive whole number, got {budget!r}")
        with self._job_lock:
            if self._job is not None and self._job["state"] == "running":
                raise CuetuneError("an optimisation is already running; cancel it first")
            job: dict[str, Any] = {"state": "running", "robust": robust,
                                   "evaluations": 0, "total": budget,
                                   "best_score": None, "feasible": False, "error": None,
                                   "result": None, "cancel": threading.Event(),
                                   "started": time.time()}
            self._job = job

        def progress(done: int, total: int, best: float, feasible: bool) -> None:
            job.update(evaluations=int(done), total=int(total),
                       best_score=float(best) if math.isfinite(best) else None,
                       feasible=bool(feasible))

        def run() -> None:
            res = optimise(self.records, start=mts, platform=self.platform, method=method,
                           budget=budget, seed=seed, free=free, axes=self.axes,
                           robust=robust, margin=margin, progress=progress,
                           name=f"{mts.name}-optimised", stop=job["cancel"])
            job.update(state="cancelled" if res.interrupted else "done",
                       result=mts_to_json(res.best))

        def work() -> None:
            _run_job(job, run, SearchInterrupted)

        if isinstance(mts, MotionDrive):
            work = self._family_work(job, mts, budget, seed, margin, robust)
        threading.Thread(target=work, name="cuetune-tuner-optimise", daemon=True).start()
        return self.optimise_status()

    def _family_work(self, job: dict[str, Any], drive: MotionDrive, budget: int, seed: int,
                     margin: float, robust: str) -> Any:
        """The background work of a drive's optimisation (see :meth:`start_optimise`)."""
        from ..mda.tune import optimise_drive

        def progress(done: int, best: float) -> None:
            if job["cancel"].is_set():
                raise _Cancelled
            job.update(evaluations=int(done),
                       best_score=float(best) if math.isfinite(best) else None,
                       feasible=bool(math.isfinite(best)))

        def run() -> None:
            res = optimise_drive(self.records, drive, self.platform, axes=self.axes,
                                 margin=margin, budget=budget, seed=seed, robust=robust,
                                 name=f"{drive.name}-optimised", progress=progress)
            job.update(state="done", result=mts_to_json(res.drive),
                       evaluations=res.evaluations, feasible=res.feasible,
                       best_score=res.objective if res.feasible else None)

        return lambda: _run_job(job, run, _Cancelled)

    def optimise_status(self) -> dict[str, Any]:
        """The answer of ``GET /api/optimise``."""
        with self._job_lock:
            if self._job is None:
                return {"state": "idle"}
            job = dict(self._job)
        job.pop("cancel", None)
        job["seconds"] = time.time() - job.pop("started")
        return job

    def cancel_optimise(self) -> dict[str, Any]:
        """Ask a running optimisation to stop at its next batch."""
        with self._job_lock:
            if self._job is not None and self._job["state"] == "running":
                self._job["cancel"].set()
        return self.optimise_status()

    def wait_optimise(self, timeout_s: float = 600.0) -> dict[str, Any]:
        """Block until the optimisation is no longer running (for scripts and tests)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            st = self.optimise_status()
            if st["state"] != "running":
                return st
            time.sleep(0.05)
        raise CuetuneError(f"optimisation still running after {timeout_s:g} s")


def _run_job(job: dict[str, Any], run: Any, cancelled: type[BaseException]) -> None:
    """Run an optimisation job's body; ``cancelled`` ends it as cancelled, any error as
    failed with its message (the page must hear of it; the server keeps running)."""
    try:
        run()
    except cancelled:
        job.update(state="cancelled")
    except CuetuneError as exc:
        job.update(state="failed", error=str(exc))
    except Exception as exc:
        job.update(state="failed", error=f"{type(exc).__name__}: {exc}")


class _Cancelled(Exception):
    """A drive's optimisation cancelled from the page."""


def _pilot_offset(record: FlightRecord) -> list[float] | None:
    off = getattr(record, "pilot_offset_m", None)
    return None if off is None else np.asarray(off, dtype=float).tolist()


def _pilot_offset_text(record: FlightRecord) -> str | None:
    off = getattr(record, "pilot_offset", None)
    return None if off is None else off.describe()


def sinacori_points(mts: MotionTuningSet, criterion: Any = DEFAULT_CRITERION
                    ) -> dict[str, dict[str, Any]]:
    """Gain [-], phase [deg] at 1 rad/s and region of each channel (:func:`sinacori`)."""
    return {ch: {"gain": float(p.gain), "phase_deg": float(p.phase_deg), "region": p.region}
            for ch, p in sinacori(mts, criterion).items()}
