"""The campaign's results on disk: one part file per case and a manifest, written atomically.

Layout under the output folder::

    manifest.json                 inputs, versions, every case's hash and status
    flights/<flight-hash>.parquet the flight record (FlightRecord.save, metadata inside)
    flights/<flight-hash>.failed.json   a flight that left its task (deterministic: not re-flown)
    assess/<assess-hash>.parquet  one row: one MTS on one flight (see :func:`assessment_row`)
    mts/<mts-hash>.toml           every MTS assessed, as it was (names in the rows are labels)

Each part is written to a temporary file beside it and moved into place
(:func:`cuetune.fileio.write_atomically`), so a killed run leaves only whole parts; a part that
exists is a finished case. ``pandas.read_parquet(out / "assess")`` reads every assessment.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..assess import Assessment
from ..errors import CuetuneError
from ..fileio import write_atomically, write_text_atomically
from ..mda.base import MotionDrive
from ..metrics import AXES, DOFS, KINDS, worst_margin
from ..records import FlightRecord, load_record
from ..tuning import MotionTuningSet
from .cases import AssessCase, FlightCase

MANIFEST = "manifest.json"


def assessment_row(case: AssessCase, result: Assessment) -> dict[str, Any]:
    """The row of an :class:`AssessCase` (see :func:`result_row`)."""
    return result_row(result, case.flight.hash, case.flight.inputs, case.hash, case.mts_hash,
                      case.platform_hash)


def result_row(result: Assessment, flight_hash: str, flight_inputs: dict[str, Any],
               assess_hash: str, mts_hash: str, platform_hash: str) -> dict[str, Any]:
    """The row stored for one assessment: the case's inputs and the metrics (SI and percent).

    ``flight_inputs`` is :attr:`FlightCase.inputs` (absent axes None: ``NaN`` in the float
    columns, -1 in ``sea_state`` and ``seed``). Columns: ``assess_hash, flight_hash, mts_hash,
    platform_hash, scenario, wind_kt,
    azimuth_deg, sea_state, seed, options`` (JSON), ``mts, platform, axes, record,
    duration_s``; ``vmpe`` (of ``vmpe_kind``, unit ``vmpe_unit``), ``vmpe_nrmse_percent``
    (Eqn 14), ``vmpe_rmse_translational_m_s2`` (Eqn 10), ``vmpe_rmse_rotational_deg_s``
    (Eqn 11), ``correlation_mean``; per axis ``nrmse_<axis>_percent`` and
    ``correlation_<axis>``; per DOF ``<dof>_use_percent`` (the largest of its displacement,
    velocity and acceleration use), ``envelope_use_percent`` and ``max_stroke_use_percent``
    (100 = at the limit), ``worst_limit_use_percent`` (the larger of both),
    ``envelope_time_beyond_s``, ``stroke_time_beyond_s``, ``time_beyond_s`` (their larger) and
    ``within_limits``.
    """
    d = result.to_dict()
    f = flight_inputs
    sea_state, seed = f.get("sea_state"), f.get("seed")
    row: dict[str, Any] = {
        "assess_hash": assess_hash, "flight_hash": flight_hash, "mts_hash": mts_hash,
        "platform_hash": platform_hash, "scenario": str(f.get("scenario") or ""),
        "wind_kt": _nan(f.get("wind_kt")), "azimuth_deg": _nan(f.get("azimuth_deg")),
        "sea_state": -1 if sea_state is None else int(sea_state),
        "seed": -1 if seed is None else int(seed),
        "options": json.dumps(f.get("options") or {}, sort_keys=True),
        "mts": result.mts.name, "platform": result.platform.name,
        "axes": ",".join(result.axes), "record": result.record.name,
        "duration_s": float(result.record.duration),
        "vmpe": _nan(d["vmpe"]), "vmpe_kind": d["vmpe_kind"], "vmpe_unit": d["vmpe_unit"],
        "vmpe_nrmse_percent": _nan(d["vmpe_nrmse_percent"]),
        "vmpe_rmse_translational_m_s2": _nan(d["vmpe_rmse_translational_m_s2"]),
        "vmpe_rmse_rotational_deg_s": _nan(d["vmpe_rmse_rotational_deg_s"]),
        "correlation_mean": _nan(d["correlation_mean"]),
    }
    for a in AXES:
        row[f"nrmse_{a}_percent"] = _nan(d["axes"][a]["nrmse_percent"])
        row[f"correlation_{a}"] = _nan(d["axes"][a]["correlation"])
    env_use = np.asarray(result.summary["env_use"], dtype=float) * 100.0
    for i, dof in enumerate(DOFS):
        row[f"{dof}_use_percent"] = float(np.max(env_use[i, :len(KINDS)]))
    row["envelope_use_percent"] = float(np.max(env_use))
    row["max_stroke_use_percent"] = _nan(d["actuators"]["max_stroke_use_percent"])
    row["worst_limit_use_percent"] = 100.0 * float(worst_margin(
        {k: np.asarray(v)[None] for k, v in result.summary.items()})[0])
    row["envelope_time_beyond_s"] = float(d["envelope"]["time_beyond_s"])
    row["stroke_time_beyond_s"] = float(d["actuators"]["time_beyond_s"])
    row["time_beyond_s"] = max(row["envelope_time_beyond_s"], row["stroke_time_beyond_s"])
    row["within_limits"] = bool(d["within_limits"])
    return row


def _nan(x: float | None) -> float:
    return math.nan if x is None else float(x)


class Store:
    """The part files of one output folder (see the module docstring for the layout)."""

    def __init__(self, out_dir: str | Path) -> None:
        self.root = Path(out_dir)

    # ---- folders
    def create(self) -> None:
        """Make the folders (once every input has been checked)."""
        if self.root.exists() and not self.root.is_dir():
            raise CuetuneError(f"{self.root}: --out exists and is not a folder")
        for sub in ("flights", "assess", "mts"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    def check_writable(self) -> None:
        """Fail before any work if the folder cannot be made."""
        if self.root.exists() and not self.root.is_dir():
            raise CuetuneError(f"{self.root}: --out exists and is not a folder")
        parent = self.root.parent if not self.root.exists() else self.root
        if not parent.exists():
            raise CuetuneError(f"{self.root}: folder {parent} does not exist")

    # ---- flights
    def flight_path(self, flight_hash: str) -> Path:
        return self.root / "flights" / f"{flight_hash}.parquet"

    def failure_path(self, flight_hash: str) -> Path:
        return self.root / "flights" / f"{flight_hash}.failed.json"

    def has_flight(self, flight_hash: str) -> bool:
        """The flight was flown (its record, or its failure, is stored)."""
        return self.flight_path(flight_hash).is_file() or self.failure_path(flight_hash).is_file()

    def failure(self, flight_hash: str) -> str | None:
        """Why the flight failed, if it did."""
        p = self.failure_path(flight_hash)
        if not p.is_file():
            return None
        return str(json.loads(p.read_text(encoding="utf-8"))["error"])

    def save_flight(self, case: FlightCase, record: FlightRecord) -> Path:
        return record.save(self.flight_path(case.hash))  # itself through a temporary file

    def save_failure(self, case: FlightCase, error: str) -> Path:
        return write_text_atomically(self.failure_path(case.hash), json.dumps(
            {"hash": case.hash, "inputs": case.inputs, "error": error}, indent=2))

    def load_flight(self, flight_hash: str) -> FlightRecord:
        """The stored record of a flight."""
        return load_record(self.flight_path(flight_hash))

    # ---- assessments
    def assess_path(self, assess_hash: str) -> Path:
        return self.root / "assess" / f"{assess_hash}.parquet"

    def has_assessment(self, assess_hash: str) -> bool:
        return self.assess_path(assess_hash).is_file()

    def save_assessment(self, row: dict[str, Any]) -> Path:
        frame = pd.DataFrame([row])
        return write_atomically(self.assess_path(row["assess_hash"]),
                                lambda tmp: frame.to_parquet(tmp, index=False))

    def load_assessments(self, hashes: list[str]) -> pd.DataFrame:
        """The stored rows of these assessments, in this order (missing ones left out)."""
        frames = [pd.read_parquet(self.assess_path(h)) for h in hashes if self.has_assessment(h)]
        if not frames:
            return pd.DataFrame()
        return pd.concat(frames, ignore_index=True)

    def save_mts(self, mts: MotionTuningSet | MotionDrive, mts_hash: str) -> Path:
        """``mts/<hash>.toml``: the MTS's file, or a drive's of another family."""
        return write_text_atomically(self.root / "mts" / f"{mts_hash}.toml", mts.to_toml())

    # ---- manifest
    def write_manifest(self, manifest: dict[str, Any]) -> Path:
        return write_text_atomically(self.root / MANIFEST, json.dumps(manifest, indent=1))

    def read_manifest(self) -> dict[str, Any] | None:
        p = self.root / MANIFEST
        if not p.is_file():
            return None
        return json.loads(p.read_text(encoding="utf-8"))
