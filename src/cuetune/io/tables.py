"""Readers of the plain table formats: CSV (with a JSON sidecar), Parquet, MATLAB ``.mat``.

Unlike the log readers (:mod:`cuetune.io.jsbsim`, ...) these do not map columns: a table's
headers are the canonical names, or a column mapping names them (:mod:`cuetune.io.columns`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import RecordError
from .base import jsonable, listing, one_line
from .units import is_signal

#: the only cell texts read as missing values in a CSV file
NA_TEXT = ["", "nan", "NaN", "NAN", "-nan"]
TABLE_SUFFIXES = (".csv", ".txt", ".parquet", ".pq", ".mat")


def read_table(path: Path, fmt: str | None = None
               ) -> tuple[pd.DataFrame, dict[str, Any], dict[str, str], list[str]]:
    """Read a CSV, Parquet or MATLAB file (``fmt``: ``csv``, ``parquet``, ``mat``; default by
    extension).

    Returns
    -------
    the data, its stored metadata, units given inside a MATLAB file, notes on the reading
    """
    suffix = path.suffix.lower()
    units: dict[str, str] = {}
    notes: list[str] = []
    meta: dict[str, Any] = {}
    if fmt is None:
        if suffix not in TABLE_SUFFIXES:
            raise RecordError(
                f"{path}: unknown record format {suffix!r}; use .csv, .parquet or .mat")
        fmt = {".parquet": "parquet", ".pq": "parquet", ".mat": "mat"}.get(suffix, "csv")
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise RecordError(f"{path}: cannot read the file ({one_line(exc)})") from None
    if size == 0:
        raise RecordError(f"{path}: the file is empty")
    if fmt == "csv":
        df, notes = read_csv(path)
        meta = read_sidecar(path.with_suffix(path.suffix + ".json"))
    elif fmt == "parquet":
        df, meta = read_parquet(path)
    else:
        df, units, meta, notes = read_mat(path)
    if df.shape[1] == 0:
        raise RecordError(f"{path}: the file holds no columns")
    if df.shape[0] == 0:
        raise RecordError(f"{path}: the file holds no data rows (columns: {listing(df.columns)})")
    return df, meta, units, notes


def read_sidecar(side: Path) -> dict[str, Any]:
    """The metadata of a CSV record from its ``<file>.csv.json`` sidecar ({} without one)."""
    if not side.is_file():
        return {}
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except (ValueError, OSError) as exc:
        raise RecordError(
            f"{side}: metadata sidecar is not valid JSON ({one_line(exc)})"
        ) from None
    if not isinstance(meta, dict):
        raise RecordError(f"{side}: metadata sidecar must hold a JSON object")
    return meta


def read_parquet(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A Parquet table and the metadata cuetune stored in its schema (key ``cuetune``)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
        df = table.to_pandas()
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise RecordError(f"{path}: not a readable Parquet file ({one_line(exc)})") from None
    raw = (table.schema.metadata or {}).get(b"cuetune")
    meta: dict[str, Any] = {}
    if raw:
        try:
            meta = json.loads(raw.decode("utf-8"))
        except ValueError as exc:
            raise RecordError(
                f"{path}: the cuetune metadata is not valid JSON ({one_line(exc)})"
            ) from None
    return df, meta


def read_csv(path: Path) -> tuple[pd.DataFrame, list[str]]:
    """A text table with a header line; ``,`` (or ``;``/tab if the header has no comma)."""
    with path.open("rb") as fh:
        head = fh.read(65536)
    if b"\x00" in head:
        raise RecordError(f"{path}: not a text CSV file (it holds binary data)")
    first = head.split(b"\n", 1)[0]
    sep = ","
    if b"," not in first:
        sep = ";" if b";" in first else ("\t" if b"\t" in first else ",")
    notes: list[str] = []
    for encoding in ("utf-8-sig", "latin-1"):
        try:
            # only empty cells and "nan" are missing values: "n/a", "NA", "null"... are text,
            # reported as such in a numeric column and kept as they are in a label column
            df = pd.read_csv(path, sep=sep, skipinitialspace=True, encoding=encoding,
                             keep_default_na=False, na_values=NA_TEXT)
            break
        except UnicodeDecodeError:
            notes = ["read as Latin-1 text (the file is not UTF-8)"]
        except pd.errors.EmptyDataError:
            raise RecordError(f"{path}: the file is empty") from None
        except (pd.errors.ParserError, ValueError, OSError) as exc:
            raise RecordError(f"{path}: not a readable CSV file ({one_line(exc)})") from None
    df.columns = [str(c).strip() for c in df.columns]
    return df, notes


def read_mat(path: Path) -> tuple[pd.DataFrame, dict[str, str], dict[str, Any], list[str]]:
    """MATLAB v4-v7 file: one vector per variable (``t``, ``fx``...), optional ``units`` struct.

    Numeric and text scalars that are not signals go to the metadata (``meta["mat"]``);
    matrices and vectors of another length than ``t`` that are not signals are skipped, noted.

    Returns
    -------
    the data, the units of the ``units`` struct, the metadata, notes on the reading
    """
    from scipy.io import loadmat

    try:
        raw = loadmat(path, squeeze_me=True, struct_as_record=False)
    except NotImplementedError:  # scipy's answer to the HDF5-based v7.3 format
        raise RecordError(
            f"{path}: MATLAB v7.3 (HDF5) files are not supported; save with save(..., '-v7')"
        ) from None
    except Exception as exc:  # noqa: BLE001 - scipy raises many kinds on a corrupt file
        raise RecordError(f"{path}: not a readable MATLAB file ({one_line(exc)})") from None
    units, cols, scalars, skipped = _mat_variables(raw)
    if not cols:
        raise RecordError(f"{path}: no vector variables found (expected t, fx, ..., p, q, r)")
    n = len(cols["t"]) if "t" in cols else max(len(v) for v in cols.values())
    bad = [k for k, v in cols.items() if len(v) != n and is_signal(k)]
    if bad:
        raise RecordError(f"{path}: variables {listing(bad)} do not have the length of t ({n})")
    skipped += [k for k, v in cols.items() if len(v) != n]
    cols = {k: v for k, v in cols.items() if len(v) == n}
    notes = [f"MATLAB variables skipped (not vectors of the length of t): {listing(skipped)}"] \
        if skipped else []
    meta: dict[str, Any] = {"mat": jsonable(scalars)} if scalars else {}
    return pd.DataFrame(cols), units, meta, notes


def _mat_variables(raw: dict[str, Any]) -> tuple[dict[str, str], dict[str, np.ndarray],
                                                 dict[str, Any], list[str]]:
    """Sort a MATLAB file's variables: the units struct, vectors, scalars, the rest (names)."""
    units: dict[str, str] = {}
    cols: dict[str, np.ndarray] = {}
    scalars: dict[str, Any] = {}
    skipped: list[str] = []
    for key, val in raw.items():
        if key.startswith("__"):
            continue
        if key == "units" and hasattr(val, "_fieldnames"):
            units = {f: str(getattr(val, f)) for f in val._fieldnames}
            continue
        arr = np.asarray(val)
        if arr.ndim == 1 and arr.size > 0:
            cols[key] = arr
        elif arr.ndim == 0 and is_signal(key) and arr.dtype.kind in "fiu":
            cols[key] = arr.reshape(1)  # a one-sample signal; reported as such later
        elif arr.ndim == 0 and arr.dtype.kind in "fiubU":
            scalars[key] = arr.item()
        else:
            skipped.append(key)
    return units, cols, scalars, skipped
