"""Each stage of the loading pipeline (cuetune.io: read, columns, trim, convert, timebase,
derive, checks) on its own, against hand-computed or analytic expectations.

load_record composes these stages (tests/test_records.py and the test_io_* files test it
whole); here each stage gets small inputs whose answer is known without running the loader.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.io import savemat

from cuetune.errors import RecordError
from cuetune.io import checks
from cuetune.io.base import LogData, jsonable, listing, num
from cuetune.io.columns import ColumnMap, column_units, map_columns, used_signals
from cuetune.io.convert import convert
from cuetune.io.derive import (
    angular_accelerations,
    body_signals,
    differentiate,
    differentiation_window,
)
from cuetune.io.read import PER_LOAD_KEYS, Notes, Source, check_request, read_source, start_meta
from cuetune.io.tables import read_csv, read_mat, read_sidecar, read_table
from cuetune.io.timebase import check_time, is_uniform, regrid, resample
from cuetune.io.trim import trim, trim_mask
from cuetune.io.units import parse_header, to_si, unit_factor, unit_key

G0 = 9.80665
DEG = math.pi / 180.0


def _cmap(data: dict[str, str], units: dict[str, str | None] | None = None,
          negated: set[str] | None = None, loose: list[str] | None = None) -> ColumnMap:
    return ColumnMap(list(data.values()) + list(loose or []), dict(data), negated or set(),
                     list(loose or []), {}, dict(units or {c: None for c in data}))


# ---------------------------------------------------------------------------------------------
# helpers of every stage
# ---------------------------------------------------------------------------------------------
def test_message_helpers() -> None:
    assert listing(range(3)) == "0, 1, 2"
    assert listing(range(15)) == "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 and 3 more"
    assert listing(["a\n b"]) == "a b"
    assert num(np.float64(0.08)) == "0.08"
    assert jsonable({1: (np.int64(2), np.float32(0.5)), "p": Path("x")}) == {"1": [2, 0.5],
                                                                              "p": "x"}


# ---------------------------------------------------------------------------------------------
# units
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("column", "unit", "factor"), [
    ("p", "deg/s", math.pi / 180.0), ("p", "DEG/S", math.pi / 180.0), ("p", None, 1.0),
    ("fx", "ft/s^2", 0.3048), ("fz", "g", 9.80665), ("fx", "m/s²", 1.0),
    ("u", "kt", 1852.0 / 3600.0), ("t", "ms", 1e-3), ("t", "µs", 1e-6), ("t", "min", 60.0),
    ("pdot", "deg/s^2", math.pi / 180.0), ("phi", "°", math.pi / 180.0),
    ("altitude", "furlong", 1.0),  # a free column: no quantity, no conversion
])
def test_unit_factor(column: str, unit: str | None, factor: float) -> None:
    assert unit_factor(column, unit, "f.csv") == pytest.approx(factor, rel=1e-15)


def test_unit_key_and_unknown_unit() -> None:
    assert unit_key("m/s²") == "m/s^2" and unit_key("deg / sec") == "deg/s"
    with pytest.raises(RecordError, match=r"f\.csv: column 'P \(furlong/s\)': unknown unit "
                                          r"'furlong/s'; known units for this column: rad/s, "
                                          r"deg/s$"):
        unit_factor("p", "furlong/s", "f.csv", "P (furlong/s)")


def test_parse_header_brackets_parentheses_index() -> None:
    assert parse_header(" fz [ g ] ") == ("fz", "g")
    assert parse_header("P (deg / s)") == ("P", "deg/s")
    assert parse_header("gyro_rad[2]") == ("gyro_rad[2]", None)
    assert parse_header("theta") == ("theta", None)


def test_to_si_converts_and_names_the_file_row() -> None:
    s = pd.Series([1.0, 2.0, -3.0])
    np.testing.assert_array_equal(to_si("p[deg/s]", s, "p", "deg/s", "f"),
                                  np.array([1.0, 2.0, -3.0]) * (math.pi / 180.0))
    trimmed = pd.Series(["0.1", "x", "0.3"], index=[40, 41, 42])  # rows 41-43 of the file
    with pytest.raises(RecordError, match=r"^f: column 'p', row 42: 'x' is not a number$"):
        to_si("p", trimmed, "p", None, "f")
    with pytest.raises(RecordError, match=r"column 'fx', row 2: value is inf \(2 non-finite"):
        to_si("fx", pd.Series([0.0, np.inf, np.nan]), "fx", None, "f")


# ---------------------------------------------------------------------------------------------
# tables and reading
# ---------------------------------------------------------------------------------------------
def test_read_csv_semicolons_latin1_and_na_text(tmp_path: Path) -> None:
    path = tmp_path / "a.csv"
    path.write_bytes("t;p;\xe9tat\n0;1.5;n/a\n1;;ok\n".encode("latin-1"))
    df, notes = read_csv(path)
    assert list(df.columns) == ["t", "p", "état"]
    assert notes == ["read as Latin-1 text (the file is not UTF-8)"]
    assert df["p"].iloc[0] == 1.5 and math.isnan(df["p"].iloc[1])
    assert list(df["état"]) == ["n/a", "ok"]  # "n/a" is text, not a missing value


def test_read_sidecar_and_empty_files(tmp_path: Path) -> None:
    assert read_sidecar(tmp_path / "none.json") == {}
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(RecordError, match="metadata sidecar must hold a JSON object"):
        read_sidecar(tmp_path / "list.json")
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(RecordError, match=r"e\.csv: the file is empty$"):
        read_table(tmp_path / "e.csv")
    (tmp_path / "h.csv").write_text("t,p\n")
    with pytest.raises(RecordError, match=r"holds no data rows \(columns: t, p\)"):
        read_table(tmp_path / "h.csv")
    with pytest.raises(RecordError, match=r"unknown record format '\.xls'"):
        read_table(tmp_path / "h.xls")


def test_read_mat_sorts_its_variables(tmp_path: Path) -> None:
    path = tmp_path / "r.mat"
    savemat(path, {"t": np.arange(4.0), "p": np.ones(4), "units": {"p": "deg/s"},
                   "speed": 40.0, "grid": np.ones((3, 2)), "short": np.ones(2)})
    df, units, meta, notes = read_mat(path)
    assert sorted(df.columns) == ["p", "t"] and units == {"p": "deg/s"}
    assert meta == {"mat": {"speed": 40.0}}
    assert notes == ["MATLAB variables skipped (not vectors of the length of t): grid, short"]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"rate_hz": 0.0}, r"resampling rate 0\.0 Hz: must be a positive number"),
    ({"rate_hz": math.nan}, r"resampling rate nan Hz"),
    ({"omega_dot": "guess"}, r"omega_dot 'guess': choose one of auto, file, derive"),
    ({"start_s": math.inf}, r"--start inf: must be a finite time in seconds"),
    ({"start_s": 2.0, "end_s": 2.0}, r"--end 2 s is not after --start 2 s"),
])
def test_check_request_refuses_bad_options(tmp_path: Path, kwargs: dict, message: str) -> None:
    path = tmp_path / "a.csv"
    path.write_text("t\n0\n")
    args = {"rate_hz": None, "omega_dot": "auto", "start_s": None, "end_s": None, **kwargs}
    with pytest.raises(RecordError, match=message):
        check_request(path, **args)


def test_check_request_needs_a_file(tmp_path: Path) -> None:
    with pytest.raises(RecordError, match=r"nope\.csv: file not found$"):
        check_request(tmp_path / "nope.csv", None, "auto", None, None)
    with pytest.raises(RecordError, match=r": not a file$"):
        check_request(tmp_path, None, "auto", None, None)


def test_read_source_format_choice(tmp_path: Path) -> None:
    path = tmp_path / "a.txt"
    path.write_text("t,p\n0,1\n")
    src = read_source(path, "CSV", None)  # the format's case does not matter
    assert src.fmt == "csv" and src.log is None and list(src.data.columns) == ["t", "p"]
    with pytest.raises(RecordError, match=r"unknown format 'xls'; choose one of csv, parquet"):
        read_source(path, "xls", None)
    with pytest.raises(RecordError, match=r"--source 'IMU2' applies to logs .* not to a csv"):
        read_source(path, None, "IMU2")


def test_start_meta_keeps_the_data_and_drops_the_last_load() -> None:
    stored = {"name": "saved", "loader_notes": ["earlier"], "scenario": {"wind_kt": 20},
              **{k: "old" for k in PER_LOAD_KEYS}}
    table = Source(pd.DataFrame({"t": [0.0]}), stored, {}, [], None, "csv")
    meta, name, notes = start_meta(table, None)
    assert meta == {"scenario": {"wind_kt": 20}} and name == "saved" and notes == ["earlier"]
    log = LogData(pd.DataFrame({"t": [0.0]}), meta={"ulog_topic": "sensor_combined"})
    meta, name, notes = start_meta(Source(log.data, {"format": "old"}, {}, [], log, "ulog"), "2")
    assert meta == {"ulog_topic": "sensor_combined", "format": "ulog", "log_source": "2"}
    assert name is None and notes == []


def test_notes_warn_with_the_file() -> None:
    seen: list[str] = []
    notes = Notes(Path("d/f.csv"), seen.append, ["old"])
    notes.say("new")
    assert notes.notes == ["old", "new"] and seen == ["d/f.csv: new"]


# ---------------------------------------------------------------------------------------------
# columns
# ---------------------------------------------------------------------------------------------
def test_map_columns_user_mapping_negation_and_free_names() -> None:
    headers = ["Time", "Nz[g]", "RollRate", "q", "x_pos"]
    said: list[str] = []
    cmap = map_columns(headers, None, {"t": "Time", "fz": "-Nz", "p": "RollRate"}, "f",
                       said.append)
    assert cmap.data == {"t": "Time", "fz": "Nz[g]", "p": "RollRate", "q": "q",
                         "x_pos": "x_pos"}
    assert cmap.negated == {"fz"} and cmap.loose == [] and said == []


def test_map_columns_user_wins_over_the_reader() -> None:
    log = LogData(pd.DataFrame(), columns={"p": "GyrX", "fz": "-AccZ"}, units={"GyrX": "deg/s"})
    cmap = map_columns(["TimeUS", "GyrX", "GyrX2", "AccZ"], log, {"p": "GyrX2"}, "f",
                       lambda m: None)
    # the user's p is GyrX2; the reader's GyrX is no longer p: it travels under its own name
    assert cmap.data["p"] == "GyrX2" and cmap.data["GyrX"] == "GyrX"
    assert cmap.negated == {"fz"}
    assert cmap.data["t"] == "TimeUS" and cmap.reader_units["TimeUS"] == "us"


def test_user_mapping_takes_a_column_from_the_reader() -> None:
    """The user names GyrX q: the reader's p=GyrX is dropped (p then missing), not doubled."""
    log = LogData(pd.DataFrame(), columns={"p": "GyrX", "q": "GyrY"})
    cmap = map_columns(["t", "GyrX", "GyrY"], log, {"q": "GyrX"}, "f", print)
    assert cmap.data == {"t": "t", "q": "GyrX", "GyrY": "GyrY"}


def test_map_columns_refuses_ambiguity() -> None:
    with pytest.raises(RecordError, match=r"column mapping t='T': the file has no column 'T' "
                                          r"\(columns: t, p\)"):
        map_columns(["t", "p"], None, {"t": "T"}, "f", print)
    with pytest.raises(RecordError, match=r"gives column 'p' two names, 'p' and 'q'"):
        map_columns(["t", "p"], None, {"p": "p", "q": "p"}, "f", print)
    with pytest.raises(RecordError, match=r"columns 'p\[deg/s\]' and 'p' both give 'p'$"):
        map_columns(["t", "p[deg/s]", "p"], None, None, "f", print)


def test_column_units_order_of_precedence() -> None:
    log = LogData(pd.DataFrame(), units={"Gyr": "deg/s", "Acc": "m/s/s"})
    said: list[str] = []
    cmap = map_columns(["t[ms]", "Gyr", "Acc", "w"], log, {"p": "Gyr", "fz": "Acc"}, "f",
                       said.append)
    got = column_units(cmap, {"fz": "g"}, {"w": "ft/s"}, "dataflash", "f", said.append)
    assert got == {"t": "ms", "p": "deg/s", "fz": "g", "w": "ft/s"}
    assert said == ["column 'Acc' read in g as asked (dataflash reader: m/s/s)"]
    with pytest.raises(RecordError, match=r"column 't\[ms\]' is in 'ms', but a unit of 's' is"):
        column_units(map_columns(["t[ms]"], None, None, "f", print), {"t": "s"}, {}, "csv",
                     "f", print)
    with pytest.raises(RecordError, match=r"a unit is given for 'r', which is not a column"):
        column_units(map_columns(["t"], None, None, "f", print), {"r": "deg/s"}, {}, "csv",
                     "f", print)


def test_used_signals() -> None:
    full = _cmap({c: c for c in ("t", "fx", "fy", "fz", "p", "q", "r", "pdot", "phi")})
    assert used_signals(full, "auto", "f") == (
        ["t", "p", "q", "r", "fx", "fy", "fz", "pdot", "phi"], True)
    assert "pdot" not in used_signals(full, "derive", "f")[0]
    with pytest.raises(RecordError, match=r"--omega-dot file: the file has no qdot, rdot col"):
        used_signals(full, "file", "f")
    eqn1 = _cmap({c: c for c in ("t", "p", "q", "r", "u", "v", "w", "udot", "vdot", "wdot",
                                 "phi", "theta")})
    used, has_f = used_signals(eqn1, "auto", "f")
    assert not has_f and used[4:] == ["u", "v", "w", "udot", "vdot", "wdot", "phi", "theta"]
    with pytest.raises(RecordError, match=r"missing required column\(s\) 'q', 'fz', \(or the "
                                          r"Eqn 1 body states u, v, w, udot, vdot, wdot, phi, "
                                          r"theta\); found t, p, r, fx, fy; .*--map .*; ask"):
        used_signals(_cmap({c: c for c in ("t", "p", "r", "fx", "fy")}), "auto", "f", "ask")


# ---------------------------------------------------------------------------------------------
# trim and convert
# ---------------------------------------------------------------------------------------------
def test_trim_keeps_the_window_in_file_time() -> None:
    t = np.arange(11) * 0.1
    np.testing.assert_array_equal(np.flatnonzero(trim_mask(t, 0.3, 0.7)), [3, 4, 5, 6, 7])
    np.testing.assert_array_equal(np.flatnonzero(trim_mask(t, None, 0.15)), [0, 1])
    df = pd.DataFrame({"time": t * 1000.0, "p": np.arange(11.0)})
    cmap = _cmap({"t": "time", "p": "p"}, {"t": "ms", "p": None})
    said: list[str] = []
    meta: dict = {}
    kept, rows = trim(df, cmap, 0.25, None, "f", said.append, meta)
    np.testing.assert_array_equal(rows, np.arange(3, 11))
    np.testing.assert_array_equal(kept["p"].to_numpy(), np.arange(3.0, 11.0))
    assert said == ["trimmed to 0.25 <= t <= - s (file time): 8 of 11 samples kept"]
    assert meta["trimmed"] == {"start_s": 0.25, "end_s": None, "samples_kept": 8,
                               "samples_in_file": 11}
    untouched, rows = trim(df, cmap, None, None, "f", said.append, meta)
    assert untouched is df and rows.size == 11 and len(said) == 1
    with pytest.raises(RecordError, match=r"--start 0\.95 s / --end - s leave 1 sample\(s\); "
                                          r"the file's time runs from 0 to 1 s"):
        trim(df, cmap, 0.95, None, "f", said.append, meta)


def test_convert_units_negation_and_extras() -> None:
    df = pd.DataFrame({"T": [0.0, 1.0], "Nz": [1.0, 1.5], "P": [90.0, 0.0], "lbl": ["a", "b"]})
    cmap = _cmap({"t": "T", "fz": "Nz", "p": "P", "lbl": "lbl"},
                 {"t": None, "fz": "g", "p": "deg/s", "lbl": None}, negated={"fz"})
    meta: dict = {}
    si, extra = convert(df, cmap, ["t", "fz", "p"], "f", meta)
    np.testing.assert_array_equal(si["fz"], [-G0, -1.5 * G0])
    np.testing.assert_allclose(si["p"], [math.pi / 2, 0.0], rtol=1e-15)
    assert list(extra) == ["lbl"] and list(extra["lbl"]) == ["a", "b"]
    assert meta == {"units_in_file": {"fz": "g", "p": "deg/s"}, "negated_columns": ["Nz"]}


# ---------------------------------------------------------------------------------------------
# time
# ---------------------------------------------------------------------------------------------
def test_check_time_names_the_rows_of_the_file() -> None:
    rows = np.array([10, 11, 12, 13])  # a trimmed record: file rows 11-14
    with pytest.raises(RecordError, match=r"column 'T', row 13: duplicated time \(0\.1 s at "
                                          r"row 12, 0\.1 s at row 13\); sort the file"):
        check_time(np.array([0.0, 0.1, 0.1, 0.2]), "T", "f", rows)
    with pytest.raises(RecordError, match=r"row 3: time decreases \(0\.2 s at row 2, 0\.1 s"):
        check_time(np.array([0.0, 0.2, 0.1]), "T", "f")
    t = np.r_[np.arange(20) * 0.01, 0.19 + 0.11]  # one step of 11 median steps
    with pytest.raises(RecordError, match=r"row 21: a gap of 0\.11 s in time after 0\.19 s "
                                          r"\(the median step is 0\.01 s\)"):
        check_time(t, "T", "f")
    check_time(np.r_[np.arange(20) * 0.01, 0.19 + 0.09], "T", "f")  # 9 steps: not a gap
    with pytest.raises(RecordError, match="at least 2 samples, it has 1"):
        check_time(np.array([0.0]), "T", "f")


def test_resample_linear_angles_and_labels() -> None:
    t = np.array([0.0, 0.3, 1.0, 1.1, 2.0])
    psi = np.array([3.0, 3.1, -3.1, -3.0, -2.9])  # through ±π, kept within ±π
    si = {"t": t, "p": 2.0 * t + 1.0, "psi": psi}
    extra = {"n": 10.0 * t, "label": np.array(["a", "b", "c", "d", "e"])}
    t_new, out, ex = resample(t, si, extra, 4.0, "f")
    np.testing.assert_allclose(t_new, np.arange(9) / 4.0, rtol=0, atol=0)
    np.testing.assert_allclose(out["p"], 2.0 * t_new + 1.0, rtol=1e-14)  # linear: exact
    np.testing.assert_allclose(ex["n"], 10.0 * t_new, rtol=1e-14)
    # at t = 0.75: 3.1 + (0.45 / 0.7) (2π - 6.2) = 3.1535 the short way (not -0.886 across
    # the compass), past π and wrapped back
    y = 3.1 + (0.45 / 0.7) * (2 * math.pi - 6.2)
    assert y > math.pi and out["psi"][3] == pytest.approx(y - 2 * math.pi, abs=1e-12)
    assert np.all(np.abs(out["psi"]) <= math.pi)
    assert list(ex["label"]) == ["a", "a", "b", "b", "c", "d", "d", "d", "e"]  # held
    with pytest.raises(RecordError, match=r"fewer than 2 samples at 0\.4 Hz"):
        resample(t, si, extra, 0.4, "f")


def test_regrid_rebuilds_a_jittered_uniform_grid() -> None:
    t = np.arange(101) * 0.01 + np.r_[0.0, np.tile([2e-6, -2e-6], 49), 0.0, 0.0]  # 0.04 %
    said: list[str] = []
    meta: dict = {}
    assert is_uniform(t) == (True, pytest.approx(100.0, rel=1e-12))
    t2, si, _ = regrid(t, {"t": t, "p": t}, {}, None, "f", said.append, meta)
    np.testing.assert_array_equal(t2, t[0] + np.arange(101) * ((t[-1] - t[0]) / 100))
    assert said == [] and meta == {} and si["p"] is not None
    one_pct = np.arange(101) * 0.01 + np.r_[0.0, np.tile([1e-4, -1e-4], 49), 0.0, 0.0]
    assert not is_uniform(one_pct)[0]  # 1 % off the mean step: irregular, resampled
    t3, _, _ = regrid(t, {"t": t, "p": t}, {}, 100.0, "f", said.append, meta)
    assert t3.size == 101 and said == []  # asked for the file's own rate: not resampled


def test_regrid_resamples_irregular_or_asked_rates() -> None:
    t = np.cumsum(np.r_[0.0, np.tile([0.008, 0.012], 50)])  # median step 0.01 s, irregular
    said: list[str] = []
    meta: dict = {}
    assert is_uniform(t) == (False, pytest.approx(100.0, rel=1e-9))
    t2, si, _ = regrid(t, {"t": t, "p": 3.0 * t}, {}, None, "f", said.append, meta)
    np.testing.assert_allclose(np.diff(t2), 0.01, rtol=1e-9)
    np.testing.assert_allclose(si["p"], 3.0 * t2, rtol=1e-12)
    assert said == ["resampled onto a uniform 100 Hz grid (irregular time steps, median 100 Hz;"
                    " linear interpolation)"]
    assert meta["resampled"] == {"rate_hz": pytest.approx(100.0), "method":
                                 "linear interpolation", "uniform_in_file": False,
                                 "file_rate_hz": pytest.approx(100.0)}
    said.clear()
    u = np.arange(11) * 0.1
    t3, _, _ = regrid(u, {"t": u}, {}, 5.0, "f", said.append, {})
    np.testing.assert_allclose(t3, np.arange(6) * 0.2, atol=1e-15)
    assert said == ["resampled onto a uniform 5 Hz grid (10 Hz in the file; linear "
                    "interpolation; no anti-alias filter)"]


# ---------------------------------------------------------------------------------------------
# derive
# ---------------------------------------------------------------------------------------------
def test_body_signals_eqn1_steady_turn() -> None:
    """A level coordinated turn at bank φ: ``r u = g tan φ`` gives ``f = (0, 0, -g / cos φ)``."""
    n, speed, phi = 5, 40.0, 0.5
    rate = G0 * math.tan(phi) / speed
    z = np.zeros(n)
    si = {"p": z, "q": z + rate * math.sin(phi), "r": z + rate * math.cos(phi),
          "u": z + speed, "v": z, "w": z, "udot": z, "vdot": z, "wdot": z, "phi": z + phi,
          "theta": z}
    said: list[str] = []
    meta: dict = {}
    omega, f, euler, psi_known = body_signals(si, False, said.append, meta)
    np.testing.assert_allclose(f, np.tile([0.0, 0.0, -G0 / math.cos(phi)], (n, 1)), atol=1e-12)
    np.testing.assert_array_equal(euler, np.column_stack([z + phi, z, z]))
    assert not psi_known and meta["euler"] == "psi not in the file, set to 0"
    assert said == ["specific force computed from the body states (Eqn 1)"]
    given = {**si, "fx": z + 1.0, "fy": z, "fz": z - G0}
    del given["phi"]
    _, f2, euler2, _ = body_signals(given, True, said.append, {})
    np.testing.assert_array_equal(f2[:, 0], 1.0)
    assert euler2 is None and len(said) == 1


@pytest.mark.parametrize(("dt", "window"), [(0.01, 11), (0.005, 23), (0.05, 5), (1.0, 5)])
def test_differentiation_window(dt: float, window: int) -> None:
    assert differentiation_window(dt) == window


def test_differentiate_is_exact_for_cubics_and_falls_back_on_short_records() -> None:
    t = np.arange(200) * 0.01
    x = np.column_stack([t ** 3 - 2 * t, 4 * t ** 2])
    np.testing.assert_allclose(differentiate(x, 0.01),
                               np.column_stack([3 * t ** 2 - 2, 8 * t]), atol=1e-9)
    short = np.array([0.0, 1.0, 4.0])  # 3 samples < 5: central differences
    np.testing.assert_allclose(differentiate(short, 1.0), [1.0, 2.0, 3.0])


def test_angular_accelerations_mixed_and_compared() -> None:
    """p = A sin ωt with the file's pdot twice its derivative: the rms difference is the
    derivative's rms, ``A ω / √2``, the file's ``√2 A ω`` (whole periods)."""
    amp, w, dt = 0.2, 2 * math.pi * 0.5, 0.01
    t = np.arange(1001) * dt  # 5 periods
    p = amp * np.sin(w * t)
    omega = np.column_stack([p, 0 * t, 0 * t])
    si = {"pdot": 2 * amp * w * np.cos(w * t)}
    said: list[str] = []
    meta: dict = {}
    od = angular_accelerations(omega, si, dt, {"pdot": "P_dot"}, "auto", meta, said.append)
    np.testing.assert_array_equal(od[:, 0], si["pdot"])
    np.testing.assert_allclose(od[:, 1:], 0.0, atol=1e-12)
    assert meta["omega_dot_source"] == "mixed"
    cmp = meta["omega_dot_comparison"]["pdot"]
    assert cmp["rms_difference_rad_s2"] == pytest.approx(amp * w / math.sqrt(2), rel=2e-3)
    assert cmp["rms_file_rad_s2"] == pytest.approx(math.sqrt(2) * amp * w, rel=2e-3)
    assert said[0] == ("qdot, rdot differentiated from the rates (Savitzky-Golay, cubic, 11 "
                       "samples = 0.11 s window)")
    assert said[1] == ("pdot from the file (P_dot); the smoothed derivative of the rates "
                       f"differs by pdot {cmp['rms_difference_rad_s2']:.3g} rad/s^2 (50%) rms "
                       "(--omega-dot derive uses it)")


def test_angular_accelerations_quiet_and_derived() -> None:
    t = np.arange(101) * 0.01
    omega = np.column_stack([t ** 2, 0 * t, 0 * t])
    full = {c: 0 * t + 1.0 for c in ("pdot", "qdot", "rdot")}
    meta: dict = {}
    said: list[str] = []
    od = angular_accelerations(omega, full, 0.01, {}, "auto", meta, said.append, quiet=True)
    assert np.all(od == 1.0) and meta == {} and said == []
    od = angular_accelerations(omega, {}, 0.01, {"pdot": "pdot"}, "derive", meta, said.append)
    np.testing.assert_allclose(od[:, 0], 2 * t, atol=1e-9)
    assert meta["omega_dot_source"] == "derived" and said[0].endswith("(--omega-dot derive)")


# ---------------------------------------------------------------------------------------------
# checks: the loader's entry points and the parts of check_specific_force
# ---------------------------------------------------------------------------------------------
def _level(n: int = 201, dt: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(n) * dt
    f = np.tile([0.0, 0.0, -G0], (n, 1))
    return t, f, np.zeros((n, 3))


def _cols(**units: str) -> dict[str, checks.Column]:
    return {c: checks.Column(c, units.get(c)) for c in ("t", "fx", "fy", "fz", "p", "q", "r",
                                                          "phi", "theta", "psi")}


def test_columns_read_marks_negated_columns() -> None:
    cols = checks.columns_read({"t": "T", "fz": "Nz"}, {"t": "ms", "fz": None}, {"fz"},
                               ["t", "fz"])
    assert cols == {"t": checks.Column("T", "ms"), "fz": checks.Column("-Nz", None)}


def test_check_samples_time_step_and_corrupt_sample() -> None:
    t = np.arange(10) * 10.0  # 10 s steps: ms read as s
    with pytest.raises(RecordError, match=r"time step is 10 s.*give --unit t=ms"):
        checks.check_samples(t, {"t": t}, _cols(), np.arange(10), "f")
    t = np.arange(300) * 0.01
    p = np.zeros(300)
    p[7] = 40.0  # one sample beyond 35 rad/s
    with pytest.raises(RecordError, match=r"column 'p', row 108 \(t = 0\.07 s\): 40 rad/s"):
        checks.check_samples(t, {"t": t, "p": p}, _cols(), np.arange(300) + 100, "f")


def test_check_signals_level_flight_passes_and_rates_in_degrees_fail() -> None:
    t, f, euler = _level()
    said: list[str] = []
    checks.check_signals(t, np.zeros((t.size, 3)), f, euler, True, _cols(), "f", False,
                         said.append)
    assert said == []
    omega = np.zeros((t.size, 3))
    omega[:, 0] = 20.0 * np.sin(t)  # 20 "rad/s": deg/s read as rad/s
    with pytest.raises(RecordError, match=r"give --unit p=deg/s"):
        checks.check_signals(t, omega, f, None, False, _cols(), "f", False, said.append)


def test_hypotheses_scale_the_force() -> None:
    f = np.array([[1.0, 2.0, -3.0]])
    hyps = checks._hypotheses(f, eqn1=False)
    np.testing.assert_array_equal(hyps["ft/s^2"], f * 0.3048)
    np.testing.assert_array_equal(hyps["sign"], [[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(hyps["sign+g"], [[G0, 2 * G0, 3 * G0]])
    assert set(checks._hypotheses(f, eqn1=True)) == {"ft/s^2", "g"}


def test_specific_force_with_attitude_fz_in_g_and_fz_flipped() -> None:
    t, f, euler = _level()
    # level throughout: the record cannot tell fx, fy's unit, they follow fz's
    with pytest.raises(RecordError, match=r"averages -1 m/s\^2.*fx, fy, fz look like g.*give "
                                          r"--unit fx=g --unit fy=g --unit fz=g"):
        checks.check_specific_force(f / G0, euler, _cols(), "f", t=t)
    with pytest.raises(RecordError, match=r"averages 9\.81 m/s\^2.*give --map fz=-fz"):
        checks.check_specific_force(f * [1, 1, -1], euler, _cols(), "f", t=t)


def test_specific_force_angles_in_degrees() -> None:
    """Pitched 0.5 rad, sinking at 0.05 g, with the angles read as degrees (28.6 "rad"):
    f_down misses -g as read, and is -0.95 g with the angles in degrees."""
    t, _, _ = _level()
    th = 0.5
    f = 0.95 * np.tile([G0 * math.sin(th), 0.0, -G0 * math.cos(th)], (t.size, 1))
    euler = np.column_stack([0 * t, 0 * t + th / DEG, 0 * t])
    with pytest.raises(RecordError, match=r"the angles look like degrees; give --unit "
                                          r"phi=deg --unit theta=deg"):
        checks.check_specific_force(f, euler, _cols(), "f", angles=("phi", "theta"), t=t)
    assert checks.check_specific_force(f, euler * DEG, _cols(), "f", t=t) == []


def test_vertical_speed_verdict_parabola_passes_with_a_note() -> None:
    """10 s at zero g: the vertical speed changes by g · 10 s = 98 m/s, within 300 m/s."""
    t = np.arange(201) * 0.05
    f = np.zeros((t.size, 3))
    euler = np.zeros((t.size, 3))
    notes = checks.check_specific_force(f, euler, _cols(), "f", t=t)
    assert len(notes) == 1 and "changes by up to 98.1 m/s" in notes[0]
    long = np.arange(801) * 0.05  # 40 s at zero g: 392 m/s, beyond any flight
    with pytest.raises(RecordError, match=r"would change by 392 m/s, beyond ±150 m/s"):
        checks.check_specific_force(np.zeros((long.size, 3)), np.zeros((long.size, 3)),
                                    _cols(), "f", t=long)


def test_force_magnitude_without_attitude() -> None:
    _, f, _ = _level()
    assert checks.check_specific_force(f, None, _cols(), "f") == []
    with pytest.raises(RecordError, match=r"median magnitude of 9\.81 m/s\^2 and a mean z of "
                                          r"9\.81 m/s\^2.*: fz has the other sign.*--map fz=-fz"):
        checks.check_specific_force(-f, None, _cols(), "f")
    with pytest.raises(RecordError, match=r"they look like ft/s\^2 \(without the attitude"):
        checks.check_specific_force(f / 0.3048, None, _cols(), "f")
    with pytest.raises(RecordError, match=r"check the units and signs of the specific force "
                                          r"\(body axes, z down"):
        checks.check_specific_force(f * 1e3, None, _cols(), "f")


def test_check_file_omega_dot_in_degrees() -> None:
    t = np.arange(501) * 0.01
    omega = np.column_stack([0.5 * np.sin(2 * t), 0 * t, 0 * t])
    good = {"pdot": np.cos(2 * t)}
    checks.check_file_omega_dot(good, omega, 0.01, _cols(), "f")
    with pytest.raises(RecordError, match=r"'pdot' is 57\.3 times the derivative.*deg/s\^2"):
        checks.check_file_omega_dot({"pdot": good["pdot"] / DEG}, omega, 0.01,
                                    {"pdot": checks.Column("pdot")}, "f")
    checks.check_file_omega_dot({}, omega, 0.01, _cols(), "f")  # nothing from the file
