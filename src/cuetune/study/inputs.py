"""Checks of a study's inputs: labels (and the file names they give), record hashes and
ratings files."""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import CuetuneError
from ..mda import MotionDrive, list_drive_presets, load_drive
from ..records import FlightRecord
from ..trial import RATING_SCALES
from ..tuning import MotionTuningSet, load_mts

#: what a study compares: a classical washout MTS, or a motion drive of another family
Motion = MotionTuningSet | MotionDrive


def slug(label: str) -> str:
    """A file-name-safe form of a label (``"25 kt"`` → ``"25_kt"``)."""
    s = re.sub(r"[^A-Za-z0-9.+-]+", "_", label.strip()).strip("._")
    return s or "x"


def _check_labels(labels: Sequence[str], what: str) -> None:
    seen: dict[str, str] = {}
    for lab in labels:
        if not isinstance(lab, str) or not lab.strip():
            raise CuetuneError(f"{what} label {lab!r}: must be a non-empty string")
        if lab in seen.values():
            raise CuetuneError(f"duplicate {what} label {lab!r}; give each {what} its own label")
        s = slug(lab)
        if s in seen:
            raise CuetuneError(f"{what} labels {seen[s]!r} and {lab!r} give the same file name "
                               f"{s!r}; make them differ in letters or digits")
        seen[s] = lab


def record_sha256(record: FlightRecord, path: Path | None = None) -> str:
    """SHA-256 of the record's file, or of its arrays (t, f_cg, ω, ω̇; float64) when in memory."""
    h = hashlib.sha256()
    if path is not None and Path(path).is_file():
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    else:
        for arr in (record.t, record.f_cg, record.omega, record.omega_dot):
            h.update(np.ascontiguousarray(arr, dtype="<f8").tobytes())
    return h.hexdigest()


def _family_of_file(path: Path) -> str:
    """The ``family`` key of a TOML file ("cwa" when absent, or when the file does not parse:
    then :func:`cuetune.tuning.load_mts` reports the error as before)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return "cwa"
    family = data.get("family", "cwa")
    return family if isinstance(family, str) else repr(family)


def load_motion(source: Any) -> Motion:
    """What a study's ``[[mts]]`` source names: an MTS or a motion drive of any family.

    A classical washout (a CWA file or preset, a :class:`~cuetune.tuning.MotionTuningSet`, a
    ``cuetune.mda.cwa.CwaDrive``) is returned as a :class:`~cuetune.tuning.MotionTuningSet`,
    loaded by :func:`cuetune.tuning.load_mts` exactly as before, so that it is assessed by
    :func:`cuetune.assess.assess` bit for bit; a ``family = "optimal" | "adaptive" | "mpc"``
    file, a family preset (``heliflight-r-optimal`` ...) or a :class:`~cuetune.mda.MotionDrive`
    of such a family is returned as the drive (:func:`cuetune.mda.load_drive`).

    Raises
    ------
    TuningError
        Whatever :func:`~cuetune.tuning.load_mts` or :func:`~cuetune.mda.load_drive` refuses
        (the message names the file and the key).
    """
    if isinstance(source, MotionTuningSet):
        return source
    if isinstance(source, MotionDrive):
        return source.mts if source.FAMILY == "cwa" else source  # type: ignore[attr-defined]
    path = Path(source)
    if str(source) in list_drive_presets() or (
            path.is_file() and _family_of_file(path) != "cwa"):
        return load_drive(source)
    return load_mts(source)


def motion_family(m: Motion) -> str:
    """The family of a study's MTS or drive: ``"cwa"`` for a classical washout MTS."""
    return "cwa" if isinstance(m, MotionTuningSet) else m.FAMILY


def _read_ratings(path: Path, where: str, mts_label: str | None = None) -> pd.DataFrame:
    """Read ``condition,mts,rating,scale`` (``mts`` optional when ``mts_label`` is given)."""
    if not path.is_file():
        raise CuetuneError(f"{where}: ratings file {path} not found")
    try:
        df = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError,
            pd.errors.EmptyDataError) as exc:
        raise CuetuneError(f"{path}: cannot read ratings ({str(exc).splitlines()[0]})") from None
    df.columns = [str(c).strip().lower() for c in df.columns]
    need = ["condition", "rating", "scale"] + ([] if mts_label else ["mts"])
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise CuetuneError(f"{path}: ratings need columns condition,mts,rating,scale; "
                           f"missing {', '.join(missing)}")
    if mts_label is not None:
        if "mts" not in df.columns:
            df["mts"] = mts_label
        else:
            bad = df[(df["mts"].str.strip() != mts_label) & (df["mts"].str.strip() != "")]
            if len(bad):
                raise CuetuneError(f"{path}: row {bad.index[0] + 2}: MTS {bad['mts'].iloc[0]!r} "
                                   f"in the ratings of MTS {mts_label!r}")
            df["mts"] = mts_label
    out = []
    for i, row in df.iterrows():
        line = f"{path}: row {int(i) + 2}"  # 1-based, after the header
        try:
            rating = float(row["rating"])
        except ValueError:
            raise CuetuneError(f"{line}: rating {row['rating']!r} is not a number") from None
        scale = row["scale"].strip().upper()
        if scale not in RATING_SCALES:
            raise CuetuneError(f"{line}: unknown scale {row['scale']!r}; use HMFR or OMFR")
        if not math.isfinite(rating) or (scale == "HMFR" and not 1.0 <= rating <= 10.0):
            raise CuetuneError(f"{line}: rating {row['rating']!r} outside the {scale} scale "
                               "(1-10)" if scale == "HMFR" else f"{line}: rating not finite")
        out.append({"condition": row["condition"].strip(), "mts": row["mts"].strip(),
                    "rating": rating, "scale": scale, "_where": line})
    return pd.DataFrame(out, columns=["condition", "mts", "rating", "scale", "_where"])


def check_ratings(ratings: pd.DataFrame | str | Path | None, conditions: Sequence[str],
                  mts_labels: Sequence[str]) -> pd.DataFrame | None:
    """Validate ratings against the study's labels.

    Parameters
    ----------
    ratings : DataFrame, CSV path or None
        Columns ``condition, mts, rating, scale``.
    conditions, mts_labels : sequences of str

    Returns
    -------
    DataFrame or None
        ``condition, mts, rating, scale`` (scale upper case).

    Raises
    ------
    CuetuneError
        Unknown condition or MTS, a repeated (condition, MTS, scale), a bad number or scale.
    """
    if ratings is None:
        return None
    if not isinstance(ratings, pd.DataFrame):
        ratings = _read_ratings(Path(ratings), "ratings")
    df = ratings.copy()
    for c in ("condition", "mts", "rating", "scale"):
        if c not in df.columns:
            raise CuetuneError(f"ratings: missing column {c!r}")
    if "_where" not in df.columns:
        df["_where"] = [f"ratings row {i + 1}" for i in range(len(df))]
    df["scale"] = df["scale"].astype(str).str.upper()
    for _, row in df.iterrows():
        if row["condition"] not in conditions:
            raise CuetuneError(f"{row['_where']}: unknown condition {row['condition']!r}; "
                               f"the study's conditions are {', '.join(conditions)}")
        if row["mts"] not in mts_labels:
            raise CuetuneError(f"{row['_where']}: unknown MTS {row['mts']!r}; "
                               f"the study's MTSs are {', '.join(mts_labels)}")
        if row["scale"] not in RATING_SCALES:
            raise CuetuneError(f"{row['_where']}: unknown scale {row['scale']!r}; use HMFR or OMFR")
    dup = df.duplicated(["condition", "mts", "scale"], keep="first")
    if dup.any():
        row = df[dup].iloc[0]
        raise CuetuneError(f"{row['_where']}: a second {row['scale']} rating of "
                           f"{row['condition']!r} × {row['mts']!r}")
    df["rating"] = df["rating"].astype(float)
    return df.drop(columns="_where").reset_index(drop=True)
