"""Robust tuning: the limit statistic, validation summaries, bounds (reasons, files, at_bound)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from physics_util import PLATFORM, multisine_record
from scipy import signal
from test_optimise import _unlimited_platform

from cuetune.assess import assess
from cuetune.errors import CuetuneError
from cuetune.optimise import bounds_table, limit_statistic, make_problem, optimise
from cuetune.recordsets import disjoint, expand_record_paths
from cuetune.tuning import BOUND_REASONS, DEFAULT_BOUNDS, load_bounds, load_mts
from cuetune.validation import exceedance_probability, flight_table, summarise, validate

BASE = load_mts("heliflight-r-baseline")


# ---- the default bounds: each reason's number, recomputed with scipy -------------------------
def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"(?<![\w.])(\d+(?:\.\d+)?)", text)]


def test_translational_wn_floor_displacement_of_a_subthreshold_step() -> None:
    reason = BOUND_REASONS["translational wn lower 0.1 rad/s"]
    assert all(DEFAULT_BOUNDS[f"{c}.wn"][0] == 0.1 for c in ("surge", "sway", "heave"))
    # displacement of a step a through s^2/(s + wn)^2 (k = 1) is a / (s (s + wn)^2): its step
    # response; settle it long enough
    wn, a = 0.1, 0.05
    t = np.linspace(0.0, 400.0, 40001)
    _, x = signal.step(signal.lti([a], np.polymul([1, wn], [1, wn])), T=t)
    assert x[-1] == pytest.approx(5.0, rel=1e-3)
    assert "5 m" in reason and "0.05 m/s^2" in reason
    assert a < 0.07  # under the SIMONA surge threshold the reason names
    assert x[-1] > 10 * 0.46  # ten times the Heliflight-R's surge reach (Table 1)


def test_rotational_wn_floor_peak_angle_of_a_rate_step() -> None:
    reason = BOUND_REASONS["rotational wn lower 0.05 rad/s"]
    assert all(DEFAULT_BOUNDS[f"{c}.wn"][0] == 0.05 for c in ("roll", "pitch", "yaw"))
    # angle = rate step r through s^2/(s + wn)^2, integrated: r / (s + wn)^2, an impulse response
    wn, r_deg_s = 0.05, 3.0
    t = np.linspace(0.0, 200.0, 200001)
    _, th = signal.impulse(signal.lti([r_deg_s], np.polymul([1, wn], [1, wn])), T=t)
    assert th.max() == pytest.approx(22.07, abs=0.01)
    assert "22 deg" in reason
    assert PLATFORM.envelope.roll.displacement[1] == pytest.approx(math.radians(23.2))


def test_high_pass_ceiling_gain_at_one_rad_s() -> None:
    assert all(DEFAULT_BOUNDS[f"{c}.wn"][1] == 5.0
               for c in ("surge", "sway", "heave", "roll", "pitch", "yaw"))
    _, h = signal.freqs([1, 0, 0], np.polymul([1, 5.0], [1, 5.0]), worN=[1.0])
    assert abs(h[0]) == pytest.approx(1 / 26)
    assert "3.8 %" in BOUND_REASONS["high-pass wn upper 5 rad/s"]


def test_tilt_bounds_settling_time_and_rate_limit() -> None:
    assert DEFAULT_BOUNDS["tilt_pitch.wn"] == DEFAULT_BOUNDS["tilt_roll.wn"] == (0.5, 10.0)
    t = np.linspace(0.0, 40.0, 400001)
    _, y = signal.step(signal.lti([0.25], np.polymul([1, 0.5], [1, 0.5])), T=t)
    t90 = t[np.argmax(y >= 0.9)]
    assert t90 == pytest.approx(7.78, abs=0.01)
    assert "7.8 s" in BOUND_REASONS["tilt wn lower 0.5 rad/s"]
    # the peak rate of a unit tilt step through 100/(s + 10)^2 is wn/e: the impulse response
    _, rate = signal.impulse(signal.lti([100.0], np.polymul([1, 10.0], [1, 10.0])), T=t[:4001])
    step_deg = 3.0 / rate.max()  # the tilt step whose peak rate is the 3 deg/s limit
    assert step_deg == pytest.approx(0.82, abs=0.005)
    assert "0.82 deg" in BOUND_REASONS["tilt wn upper 10 rad/s"]
    assert BASE.tilt.rate_limit_deg_s == 3.0


def test_gain_bounds() -> None:
    for c in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        assert DEFAULT_BOUNDS[f"{c}.k"] == (0.05, 1.0)
    assert DEFAULT_BOUNDS["tilt_pitch.k"] == DEFAULT_BOUNDS["tilt_roll.k"] == (0.0, 1.0)


# ---- bounds files -----------------------------------------------------------------------------
def test_bounds_file_round_trip_and_errors(tmp_path: Path) -> None:
    p = tmp_path / "b.toml"
    p.write_text('"surge.k" = [0.1, 0.8]\n"roll.wn" = [0.2, 2]\n')
    assert load_bounds(p) == {"surge.k": (0.1, 0.8), "roll.wn": (0.2, 2.0)}
    p.write_text('[bounds]\n"surge.k" = [0.1, 0.8]\n')
    assert load_bounds(p) == {"surge.k": (0.1, 0.8)}
    for text, words in (('"surge.kk" = [0.1, 0.8]', "did you mean 'surge.k'"),
                        ('"surge.k" = [0.1, inf]', "two finite numbers"),
                        ('"surge.k" = [0.9, 0.1]', "min 0.9 > max 0.1"),
                        ('"roll.wn" = [0, 1]', "must be > 0"),
                        ('"surge.k" = 0.5', "two finite numbers"),
                        ("", "no bounds")):
        p.write_text(text + "\n")
        with pytest.raises(CuetuneError, match=re.escape(words)):
            load_bounds(p)
    with pytest.raises(CuetuneError, match="not found"):
        load_bounds(tmp_path / "missing.toml")


def test_bounds_narrow_the_search() -> None:
    rec = multisine_record(10.0, 0)
    res = optimise([rec], BASE, PLATFORM, budget=200, seed=0, free=["surge"],
                   bounds={"surge.k": (0.3, 0.55), "surge.wn": (0.8, 1.2)})
    assert 0.3 <= res.best.translational.surge.k <= 0.55
    assert 0.8 <= res.best.translational.surge.wn <= 1.2


# ---- at_bound -------------------------------------------------------------------------------
def test_unlimited_platform_optimum_is_flagged_at_its_bounds() -> None:
    rec = multisine_record(20.0, 0)
    free = ["translational", "rotational"]
    res = optimise([rec], BASE.linear(), _unlimited_platform(), budget=3000, seed=1, free=free)
    at = res.at_bound()
    # on an unlimited platform a lower break frequency is always better: every wn ends on its
    # floor; the gains need not reach 1 (with wn on the floor, the best scale of the residual
    # washout is not exactly 1), so only what the physics forces is asserted
    for ch in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        assert at.get(f"{ch}.wn") == "lower", (ch, res.bounds_table())
    table = res.bounds_table()
    assert list(table["name"]) == res.problem.names
    assert (table["lower"] <= table["best"]).all() and (table["best"] <= table["upper"]).all()


def test_at_bound_flags_by_position_in_the_search_scale() -> None:
    rec = multisine_record(5.0, 0)
    prob = make_problem([rec], BASE, PLATFORM, free=["surge", "roll"])
    # surge.k in [0.05, 1] (linear), roll.wn in [0.05, 5] (log): 0.5 % of the interval
    cases = {  # value -> flag
        ("surge.k", 1.0): "upper", ("surge.k", 0.996): "upper", ("surge.k", 0.99): "",
        ("surge.k", 0.05): "lower", ("surge.k", 0.5): "",
        ("roll.wn", 0.05): "lower", ("roll.wn", 0.05 * 100 ** 0.004): "lower",
        ("roll.wn", 0.05 * 100 ** 0.01): "", ("roll.wn", 5.0): "upper",
    }
    for (name, value), flag in cases.items():
        mts = BASE.with_tuned({name: value})
        row = bounds_table(prob, mts).set_index("name").loc[name]
        assert row["at_bound"] == flag, (name, value, row["at_bound"])
        assert row["best"] == pytest.approx(value)


def test_an_interior_optimum_is_not_flagged() -> None:
    rec = multisine_record(10.0, 0)
    # the start itself (budget 1): the baseline's coefficients are inside every default bound
    res = optimise([rec], BASE, PLATFORM, budget=1, seed=0)
    assert res.at_bound() == {}
    assert (res.bounds_table()["at_bound"] == "").all()


# ---- the limit statistic ----------------------------------------------------------------------
def test_limit_statistic_order_statistics() -> None:
    rng = np.random.default_rng(3)
    uses = rng.uniform(0.2, 1.3, (20, 7))
    srt = np.sort(uses, axis=0)
    assert np.array_equal(limit_statistic(uses), srt[-1])
    assert np.array_equal(limit_statistic(uses, 0.95), srt[-2])  # one in 20 may go beyond
    assert np.array_equal(limit_statistic(uses, 1.0), srt[-1])
    assert np.array_equal(limit_statistic(uses, 0.5), srt[9])  # the 10th of 20, a record's own
    assert np.array_equal(limit_statistic(uses[:1], 0.5), uses[0])


def test_problem_constrains_the_stated_quantile_of_the_records() -> None:
    recs = [multisine_record(10.0, s, scale=x, name=f"r{s}") for s, x in ((0, 1.0), (1, 3.0),
                                                                         (2, 6.0))]
    per = [float(assess(r, BASE, PLATFORM, signals=True).summary["leg_use"].max()) for r in recs]
    env = [float(np.max(assess(r, BASE, PLATFORM, signals=True).summary["env_use"]))
           for r in recs]
    worst = [max(a, b) for a, b in zip(per, env, strict=True)]
    z0 = None
    for q, expect in ((None, max(worst)), (0.5, sorted(worst)[1]), (1.0, max(worst))):
        prob = make_problem(recs, BASE, PLATFORM, limit_quantile=q)
        if z0 is None:
            sel = [list(prob.names).index(n) for n in prob.names]
            z0 = prob.encode(BASE.tuned_vector()[sel])
        assert prob.evaluate(z0)["use"][0] == pytest.approx(expect, rel=1e-9)
    with pytest.raises(CuetuneError, match="limit-quantile"):
        make_problem(recs, BASE, PLATFORM, limit_quantile=0.2)


def test_exceedance_probability_by_simulation() -> None:
    assert exceedance_probability(19) == 0.05
    rng = np.random.default_rng(0)
    x = rng.standard_normal((200000, 13))  # 12 training flights and one new one
    p = np.mean(x[:, 12] > x[:, :12].max(axis=1))
    assert p == pytest.approx(exceedance_probability(12), abs=0.003)


# ---- validation tables ------------------------------------------------------------------------
def test_flight_table_agrees_with_assess_and_counts_overruns() -> None:
    recs = [multisine_record(10.0, s, scale=x, name=f"r{s}")
            for s, x in ((0, 1.0), (1, 1.5), (2, 12.0))]
    gentle = BASE.model_copy(update={"name": "gentle"})
    table = flight_table([BASE, gentle], recs, PLATFORM)
    assert len(table) == 6
    for _, row in table.iterrows():
        rec = recs[[r.name for r in recs].index(row["record"])]
        a = assess(rec, BASE, PLATFORM, signals=True)  # the signal path, not the batch one
        assert row["vmpe_nrmse_percent"] == pytest.approx(a.vmpe_nrmse_percent, rel=1e-9)
        assert row["within_limits"] == a.within_limits
        assert row["max_stroke_use_percent"] == pytest.approx(
            100 * float(a.summary["leg_use"].max()), rel=1e-9)
    base = table[table["mts"] == BASE.name]
    assert list(base["record"]) == ["r0", "r1", "r2"]
    # the 12x record goes beyond the stroke; the others stay inside
    assert list(base["within_limits"]) == [True, True, False]
    s = summarise(table)
    assert list(s["mts"]) == ["heliflight-r-baseline", "gentle"]
    row = s.iloc[0]
    assert row["inside_count"] == 2 and row["inside_share"] == pytest.approx(2 / 3)
    v = base["vmpe_nrmse_percent"].to_numpy()
    assert row["vmpe_mean"] == pytest.approx(v.mean())
    assert row["vmpe_std"] == pytest.approx(np.std(v, ddof=1))
    assert row["worst_stroke_flight"] == "r2" and row["worst_stroke_use_percent"] > 100


def test_validate_reports_both_sets_and_json() -> None:
    tr = [multisine_record(10.0, 0, name="t0")]
    va = [multisine_record(10.0, 5, name="v5"), multisine_record(10.0, 6, name="v6")]
    val = validate([BASE], tr, va, PLATFORM)
    assert val.training.iloc[0]["flights"] == 1 and val.validation.iloc[0]["flights"] == 2
    d = val.to_dict()
    assert d[BASE.name]["validation"]["flights"] == 2
    json.dumps(d)


# ---- record sets ------------------------------------------------------------------------------
def test_record_sets(tmp_path: Path) -> None:
    for i in range(3):
        (tmp_path / f"f{i}.parquet").write_bytes(b"x")
    (tmp_path / "notes.md").write_text("x")
    assert [p.name for p in expand_record_paths([tmp_path])] == ["f0.parquet", "f1.parquet",
                                                                 "f2.parquet"]
    assert [p.name for p in expand_record_paths([str(tmp_path / "f[12].parquet")])] == [
        "f1.parquet", "f2.parquet"]
    with pytest.raises(CuetuneError, match="named twice"):
        expand_record_paths([tmp_path / "f0.parquet", str(tmp_path / "f*.parquet")])
    with pytest.raises(CuetuneError, match="matches no file"):
        expand_record_paths([str(tmp_path / "g*.parquet")])
    with pytest.raises(CuetuneError, match="no such file"):
        expand_record_paths([tmp_path / "missing.csv"])
    camp = tmp_path / "camp"
    (camp / "flights").mkdir(parents=True)
    (camp / "manifest.json").write_text("{}")
    with pytest.raises(CuetuneError, match="no flights yet"):
        expand_record_paths([camp])
    (camp / "flights" / "abc.parquet").write_bytes(b"x")
    assert [p.name for p in expand_record_paths([camp])] == ["abc.parquet"]
    with pytest.raises(CuetuneError, match="both a training and a validation"):
        disjoint([tmp_path / "f0.parquet"], [tmp_path / "f1.parquet", tmp_path / "f0.parquet"])


def test_cli_optimise_with_validation_flights(tmp_path: Path) -> None:
    for s in range(4):
        multisine_record(8.0, s, name=f"m{s}").save(tmp_path / f"m{s}.parquet")
    (tmp_path / "val").mkdir()
    multisine_record(8.0, 9, name="m9").save(tmp_path / "val" / "m9.parquet")
    out = tmp_path / "o.json"
    cmd = [sys.executable, "-m", "cuetune.cli", "optimise", str(tmp_path / "m0.parquet"),
           "--train", str(tmp_path / "m[12].parquet"), "--validate", str(tmp_path / "val"),
           "--budget", "60", "--free", "surge", "--json", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["limit_constraint"]["training_flights"] == 3
    best = d["mts"][d["best"]]
    assert best["training"]["flights"] == 3 and best["validation"]["flights"] == 1
    assert best["validation"]["worst_stroke_flight"] == "m9"
    assert {c["name"] for c in d["coefficients"]} == {"surge.k", "surge.wn"}
    assert "Validation flights" in r.stdout
    # a validation flight that is also a training flight is refused before any work
    bad = [*cmd[:-2], "--validate", str(tmp_path / "m1.parquet")]
    r = subprocess.run(bad, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "both a training and a validation" in r.stderr


def test_cli_optimise_calibrates_on_its_own_flights(tmp_path: Path) -> None:
    for s in range(2):
        multisine_record(8.0, s, name=f"m{s}").save(tmp_path / f"m{s}.parquet")
    (tmp_path / "cal").mkdir()
    for s in (20, 21):  # four times stronger: the tuned gains must come down on them
        multisine_record(8.0, s, scale=4.0, name=f"c{s}").save(tmp_path / "cal" / f"c{s}.parquet")
    out, toml = tmp_path / "o.json", tmp_path / "best.toml"
    cmd = [sys.executable, "-m", "cuetune.cli", "optimise", "--train", str(tmp_path / "m*.parquet"),
           "--calibrate", str(tmp_path / "cal"), "--budget", "40", "--free", "surge",
           "--json", str(out), "--out", str(toml)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    (cal,) = d["calibration"]
    assert cal["flights"] == 2 and 0 < cal["gain_scale"] < 1
    assert cal["worst_use_percent"] <= 95.0 < cal["worst_use_tuned_percent"]
    assert cal["exceedance_bound"] == pytest.approx(1 / 3)
    best = {c["name"]: c["best"] for c in d["coefficients"]}
    written = load_mts(toml)
    assert written.translational.surge.k == pytest.approx(best["surge.k"] * cal["gain_scale"])
    assert written.translational.surge.wn == pytest.approx(best["surge.wn"])
    assert f"{d['best']} (uncalibrated)" in d["mts"] and "Calibration on 2 flight" in r.stdout
    assert d["versions"]["numpy"] == np.__version__
    # a calibration flight that is also a training flight is refused before any work
    bad = [*cmd[:6], "--calibrate", str(tmp_path / "m1.parquet"), *cmd[8:]]
    r = subprocess.run(bad, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "both a training and a calibration" in r.stderr, r.stderr


# ---- the ladder's path: pulled inside the limits where the line leaves them -----------------
def test_ladder_path_scales_gains_where_the_line_leaves_the_limits() -> None:
    from cuetune.optimise import _path
    from cuetune.records import FlightRecord

    # a sustained surge force: the platform's displacement is about k a / wn^2, which along
    # the line from (k 1, wn 5) to (k 0.05, wn 0.5) (k linear, log wn linear) peaks at
    # alpha = 0.84 at ten times its start and twice its end
    dt, n = 0.01, 3001
    t = np.arange(n) * dt
    ramp = np.clip((t - 1.0) / 2.0, 0.0, 1.0)
    f = np.zeros((n, 3))
    f[:, 2] = -9.80665
    f[:, 0] = 3.3 * ramp
    rec = FlightRecord(t=t, f_cg=f, omega=np.zeros((n, 3)), omega_dot=np.zeros((n, 3)),
                       name="surge-step")
    start = BASE.with_tuned({"surge.k": 1.0, "surge.wn": 5.0, "tilt_pitch.k": 0.0,
                             "tilt_roll.k": 0.0})
    prob = make_problem([rec], start, PLATFORM, free=["surge"])
    z0 = prob.encode(np.array([1.0, 5.0]))[0]
    z1 = prob.encode(np.array([0.05, 0.5]))[0]
    alpha = np.linspace(0.0, 1.0, 41)
    line = prob.evaluate(z0 + alpha[:, None] * (z1 - z0))
    limit = 1.0 - prob.margin
    assert line["use"][0] < limit and line["use"][-1] < limit
    assert line["use"].max() > 1.2 * limit  # the case the line alone cannot ladder
    z, res = _path(prob, z0, z1, alpha)
    assert res["feasible"].all()
    inside = line["use"] <= limit
    assert np.array_equal(z[inside], (z0 + alpha[:, None] * (z1 - z0))[inside])
    assert (res["gain_scale"][inside] == 1.0).all()
    assert (res["gain_scale"][~inside] < 1.0).all()
    # the scaled points are the line's with k reduced, wn untouched
    vals, line_vals = prob.decode(z), prob.decode(z0 + alpha[:, None] * (z1 - z0))
    assert np.allclose(vals[:, 1], line_vals[:, 1])
    assert np.allclose(vals[~inside, 0], line_vals[~inside, 0] * res["gain_scale"][~inside])
    # and a scaled point keeps most of its gain: its use stays near the limit (the use is not
    # proportional to k, so the scaling may undershoot a little, never overshoot)
    assert (res["use"][~inside] > 0.9 * limit).all()
