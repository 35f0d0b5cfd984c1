"""Study: records × MTSs, the study file, bad input, and the atomic study folder.

Records are short synthetic sines (no JSBSim). Writes that only test the folder handling use a
stand-in for the figures (the real figures are checked in ``test_report.py``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cuetune.report.figures as F
from cuetune.assess import assess
from cuetune.errors import CuetuneError
from cuetune.records import FlightRecord
from cuetune.report.folder import MARKER, run_study_cli, write_study
from cuetune.study import load_study, record_sha256, run_study, slug
from cuetune.tuning import load_mts

G0 = 9.80665


def synthetic_record(amp: float = 1.0, name: str = "rec", duration_s: float = 20.0,
                     rate_hz: float = 100.0, seed: int = 0) -> FlightRecord:
    """Level hover with a few sines on every axis: force ``amp``·(0.4-0.8) m/s², rates
    ``amp``·(0.03-0.06) rad/s; ω̇ is the exact derivative."""
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    rng = np.random.default_rng(seed)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G0
    w, wd = np.zeros_like(f), np.zeros_like(f)
    for i, (a, hz) in enumerate([(0.6, 0.4), (0.4, 0.25), (0.8, 0.9)]):
        f[:, i] += amp * a * np.sin(2 * np.pi * hz * t + rng.uniform(0, 2 * np.pi))
    for i, (a, hz) in enumerate([(0.05, 0.3), (0.06, 0.5), (0.03, 0.2)]):
        ph, om = rng.uniform(0, 2 * np.pi), 2 * np.pi * hz
        w[:, i] = amp * a * np.sin(om * t + ph)
        wd[:, i] = amp * a * om * np.cos(om * t + ph)
    return FlightRecord(t=t, f_cg=f, omega=w, omega_dot=wd, name=name,
                        meta={"synthetic": True, "amp": amp})


def variant_mts(name: str, gain_scale: float):
    """The baseline MTS with every gain scaled (clipped to 1)."""
    base = load_mts("heliflight-r-baseline")
    v = base.tuned_vector().copy()
    v[0::2] = np.clip(v[0::2] * gain_scale, 0.0, 1.0)
    return base.with_tuned(v, name=name)


def four_mts():
    return [variant_mts(n, s) for n, s in
            (("Benign", 0.5), ("Intermediate", 0.8), ("Responsive", 1.1), ("Optimised", 1.4))]


@pytest.fixture(scope="module")
def small_result():
    """2 conditions × 2 MTSs, 10 s records."""
    recs = [synthetic_record(0.5, "a", 10.0, seed=1), synthetic_record(1.0, "b", 10.0, seed=2)]
    return run_study(recs, [variant_mts("lo", 0.5), variant_mts("hi", 1.0)], "heliflight-r",
                     record_labels=["25 kt", "45 kt"], name="small")


@pytest.fixture
def fast_figures(monkeypatch):
    """Replace the figures by one tiny figure, to test folder handling quickly."""

    def tiny(result, condition=None, mts=None):
        fig = F._figure(2.0, 1.5)
        fig.add_subplot().plot([0, 1], [0, 1])
        return [F.StudyFigure("tiny", "tiny", "a tiny stand-in figure", fig)]

    monkeypatch.setattr(F, "study_figures", tiny)


# ----- running ------------------------------------------------------------------------------
def test_study_metrics_equal_standalone_metrics_only_assessments(small_result):
    r = small_result
    assert len(r.metrics) == 4
    assert list(r.metrics["condition"]) == ["25 kt", "25 kt", "45 kt", "45 kt"]
    for (cond, lab), a in r.assessments.items():
        rec = r.records[r.conditions.index(cond)]
        single = assess(rec, r.mts[r.mts_labels.index(lab)], r.platform, signals=False)
        row = r.metrics[(r.metrics.condition == cond) & (r.metrics.mts == lab)].iloc[0]
        assert row.vmpe_nrmse_percent == pytest.approx(single.vmpe_nrmse_percent, rel=1e-9)
        assert row.correlation_mean == pytest.approx(single.correlation_mean, rel=1e-9)
        assert bool(row.within_limits) == single.within_limits
        assert a.signals is not None and len(a.signals) == rec.n
        # the signals' own perceived error gives the metrics' RMSE back
        e = a.signals["ac_perceived_surge_m_s2"] - a.signals["sim_perceived_surge_m_s2"]
        assert math.sqrt(float(np.mean(e * e))) == pytest.approx(row.rmse_surge_m_s2, rel=1e-6)


def test_metrics_columns_and_units(small_result):
    cols = set(small_result.metrics.columns)
    for a in ("surge", "sway", "heave"):
        assert f"rmse_{a}_m_s2" in cols
    for a in ("roll", "pitch", "yaw"):
        assert f"rmse_{a}_deg_s" in cols
    for c in ("vmpe_nrmse_percent", "correlation_mean", "nrmse_roll_percent",
              "correlation_yaw", "envelope_heave_displacement_use_percent",
              "envelope_pitch_acceleration_use_percent", "max_stroke_use_percent",
              "within_limits"):
        assert c in cols


def test_more_motion_more_platform_use(small_result):
    m = small_result.metrics.set_index(["condition", "mts"])
    # twice the aircraft motion, same MTS: more stroke used; more gain, same record: more too
    assert m.loc[("45 kt", "lo"), "max_stroke_use_percent"] > \
        m.loc[("25 kt", "lo"), "max_stroke_use_percent"]
    assert m.loc[("25 kt", "hi"), "max_stroke_use_percent"] > \
        m.loc[("25 kt", "lo"), "max_stroke_use_percent"]
    assert small_result.hardest_condition() == "45 kt"


def test_progress_is_called_for_every_pair():
    calls = []
    run_study([synthetic_record(duration_s=2.0)], [variant_mts("a", 0.5), variant_mts("b", 1)],
              progress=lambda d, n, msg: calls.append((d, n)))
    assert calls == [(1, 2), (2, 2)]


def test_record_hash_file_or_arrays(tmp_path):
    rec = synthetic_record(duration_s=1.0)
    h_mem = record_sha256(rec)
    assert h_mem == record_sha256(synthetic_record(duration_s=1.0))
    assert h_mem != record_sha256(synthetic_record(amp=2.0, duration_s=1.0))
    p = rec.save(tmp_path / "r.parquet")
    import hashlib

    assert record_sha256(rec, p) == hashlib.sha256(p.read_bytes()).hexdigest()


def test_slug():
    assert slug("25 kt") == "25_kt"
    assert slug("a/b\\c") == "a_b_c"
    assert slug("///") == "x"


# ----- study file ---------------------------------------------------------------------------
def _study_dir(tmp_path: Path, n_rec: int = 2, extra: str = "", mts_extra: str = "") -> Path:
    for i in range(n_rec):
        synthetic_record(0.5 + 0.5 * i, f"r{i}", 2.0, seed=i).save(tmp_path / f"r{i}.parquet")
    variant_mts("soft", 0.5).save(tmp_path / "soft.toml")
    recs = "".join(f'[[record]]\npath = "r{i}.parquet"\nlabel = "{25 + 10 * i} kt"\n'
                   for i in range(n_rec))
    text = (f'name = "deck"\nplatform = "heliflight-r"\n{extra}\n{recs}'
            '[[mts]]\nsource = "heliflight-r-baseline"\nlabel = "Baseline"\n'
            f'[[mts]]\nsource = "soft.toml"\n{mts_extra}')
    (tmp_path / "study.toml").write_text(text)
    return tmp_path / "study.toml"


def test_load_study_resolves_relative_paths_and_labels(tmp_path):
    spec = load_study(_study_dir(tmp_path, extra='axes = ["roll", "pitch"]'))
    assert spec.name == "deck"
    assert spec.record_labels == ["25 kt", "35 kt"]
    assert spec.mts_labels == ["Baseline", "soft"]  # default label: the MTS's name
    assert spec.record_sources[0] == tmp_path / "r0.parquet"
    res = spec.run()
    assert res.axes == ("roll", "pitch")
    assert len(res.metrics) == 4
    assert res.record_sha256[0] == record_sha256(res.records[0], tmp_path / "r0.parquet")


def test_study_file_ratings(tmp_path):
    pd.DataFrame({"condition": ["25 kt", "35 kt"], "mts": ["Baseline", "soft"],
                  "rating": [3, 5], "scale": ["hmfr", "HMFR"]}).to_csv(tmp_path / "rt.csv",
                                                                     index=False)
    spec = load_study(_study_dir(tmp_path, extra='ratings = "rt.csv"'))
    assert list(spec.ratings["scale"]) == ["HMFR", "HMFR"]
    res = spec.run()
    m = res.metrics.set_index(["condition", "mts"])
    assert m.loc[("35 kt", "soft"), "rating_HMFR"] == 5
    assert math.isnan(m.loc[("25 kt", "soft"), "rating_HMFR"])


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('path = "r1.parquet"', 'path = "nope.parquet"'),
     r"\[\[record\]\] 2: record file 'nope.parquet' not found"),
    (lambda t: t.replace('source = "soft.toml"', 'source = "missing.toml"'),
     r"\[\[mts\]\] 2: .*missing.toml: MTS file not found"),
    (lambda t: t.replace('source = "heliflight-r-baseline"', 'source = "no-such-preset"'),
     r"\[\[mts\]\] 1: unknown MTS preset 'no-such-preset'"),
    (lambda t: t.replace('label = "35 kt"', 'label = "25 kt"'), r"duplicate record label '25 kt'"),
    (lambda t: t.replace('label = "35 kt"', 'label = "25-kt"').replace('label = "25 kt"',
                                                                       'label = "25+kt"'),
     None),  # distinct labels and file names: fine
    (lambda t: t.replace('label = "35 kt"', 'label = "25/kt"'), r"same file name '25_kt'"),
    (lambda t: t + 'label = "Baseline"\n', r"duplicate MTS label 'Baseline'"),
    (lambda t: t.split("[[record]]")[0] + "[[mts]]" + t.split("[[mts]]", 1)[1],
     r"no records"),
    (lambda t: t.split("[[mts]]")[0], r"no MTSs"),
    (lambda t: "colour = 1\n" + t, r"unknown key 'colour'"),
    (lambda t: t.replace('name = "deck"', 'name = "deck'), r"not valid TOML"),
    (lambda t: t.replace('platform = "heliflight-r"', 'platform = "nowhere"'), r"platform:"),
])
def test_study_file_bad_input(tmp_path, edit, message):
    path = _study_dir(tmp_path)
    path.write_text(edit(path.read_text()))
    if message is None:
        load_study(path)
        return
    with pytest.raises(CuetuneError, match=message) as exc:
        load_study(path)
    assert "\n" not in str(exc.value)
    assert str(path) in str(exc.value) or "label" in str(exc.value)


@pytest.mark.parametrize("rows, message", [
    ([("25 kt", "Baseline", 3, "HMFR"), ("99 kt", "Baseline", 3, "HMFR")],
     r"row 3: unknown condition '99 kt'"),
    ([("25 kt", "Mystery", 3, "HMFR")], r"row 2: unknown MTS 'Mystery'"),
    ([("25 kt", "Baseline", 3, "CHR")], r"unknown scale 'CHR'"),
    ([("25 kt", "Baseline", "good", "HMFR")], r"rating 'good' is not a number"),
    ([("25 kt", "Baseline", 11, "HMFR")], r"outside the HMFR scale"),
    ([("25 kt", "Baseline", 3, "HMFR"), ("25 kt", "Baseline", 4, "HMFR")],
     r"a second HMFR rating of '25 kt' × 'Baseline'"),
])
def test_bad_ratings(tmp_path, rows, message):
    pd.DataFrame(rows, columns=["condition", "mts", "rating", "scale"]).to_csv(
        tmp_path / "rt.csv", index=False)
    with pytest.raises(CuetuneError, match=message):
        load_study(_study_dir(tmp_path, extra='ratings = "rt.csv"'))


def test_per_mts_ratings_file(tmp_path):
    pd.DataFrame({"condition": ["25 kt"], "rating": [2], "scale": ["OMFR"]}).to_csv(
        tmp_path / "soft.csv", index=False)
    spec = load_study(_study_dir(tmp_path, mts_extra='ratings = "soft.csv"\n'))
    assert spec.ratings.to_dict("records") == [
        {"condition": "25 kt", "mts": "soft", "rating": 2.0, "scale": "OMFR"}]


def test_run_study_bad_input():
    rec = synthetic_record(duration_s=1.0)
    m = variant_mts("a", 0.5)
    with pytest.raises(CuetuneError, match="no records"):
        run_study([], [m])
    with pytest.raises(CuetuneError, match="no MTSs"):
        run_study([rec], [])
    with pytest.raises(CuetuneError, match="duplicate record label 'rec'"):
        run_study([rec, rec], [m])
    with pytest.raises(CuetuneError, match="duplicate MTS label 'a'"):
        run_study([rec], [m, m])
    with pytest.raises(CuetuneError, match="record 1: file 'gone.csv' not found"):
        run_study(["gone.csv"], [m])
    with pytest.raises(CuetuneError, match="unknown axes"):
        run_study([rec], [m], axes=["up"])
    bad = pd.DataFrame({"condition": ["rec"], "mts": ["b"], "rating": [1.0], "scale": ["HMFR"]})
    with pytest.raises(CuetuneError, match="unknown MTS 'b'"):
        run_study([rec], [m], ratings=bad)


# ----- writing ------------------------------------------------------------------------------
def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_write_files_and_replace_study_folder(tmp_path, small_result, fast_figures):
    out = tmp_path / "out"
    report = write_study(small_result, out, command_line="cuetune study x")
    assert report == out / "report.html"
    assert (out / MARKER).is_file()
    for c in ("25_kt", "45_kt"):
        for m in ("lo", "hi"):
            sig = pd.read_parquet(out / "signals" / f"{c}__{m}.parquet")
            assert len(sig) == 1001 and "sim_perceived_roll_rad_s" in sig
    assert {p.name for p in (out / "figures").iterdir()} == {"tiny.png", "tiny.svg"}
    csv = pd.read_csv(out / "metrics.csv")
    js = json.loads((out / "metrics.json").read_text())
    assert len(csv) == len(js["rows"]) == 4
    from importlib import metadata
    assert js["versions"]["numba"] == metadata.version("numba")  # what computed the numbers
    for row, jrow in zip(csv.to_dict("records"), js["rows"], strict=True):
        assert row["vmpe_nrmse_percent"] == pytest.approx(jrow["vmpe_nrmse_percent"], rel=1e-9)
        assert bool(row["within_limits"]) == jrow["within_limits"]
    # a second write replaces the study folder and leaves nothing beside it
    (out / "stale.txt").write_text("old")
    write_study(small_result, out)
    assert not (out / "stale.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_refuses_file_and_foreign_folder(tmp_path, small_result, fast_figures):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(CuetuneError, match="is a file"):
        write_study(small_result, f)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    with pytest.raises(CuetuneError, match="not a cuetune study folder"):
        write_study(small_result, foreign)
    assert (foreign / "thesis.tex").read_text() == "precious"
    with pytest.raises(CuetuneError, match="does not exist"):
        write_study(small_result, tmp_path / "no" / "such" / "dir")
    empty = tmp_path / "empty"
    empty.mkdir()
    write_study(small_result, empty)  # an empty folder is fine
    assert (empty / "report.html").is_file()


@pytest.mark.parametrize("where", ["figures", "html", "move"])
def test_failure_mid_write_leaves_old_study(tmp_path, small_result, fast_figures, monkeypatch,
                                            where):
    out = tmp_path / "out"
    write_study(small_result, out)
    before = _tree(out)

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    if where == "figures":
        monkeypatch.setattr(F, "save_figure", boom)
    elif where == "html":
        import cuetune.report.html as H

        monkeypatch.setattr(H, "render_report", boom)
    else:  # the final move of the new folder into place fails after the old one moved aside
        import cuetune.report.folder as S

        real = S.os.replace
        calls = []

        def replace(src, dst):
            calls.append((src, dst))
            if len(calls) == 2:
                boom()
            return real(src, dst)

        monkeypatch.setattr(S.os, "replace", replace)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_study(small_result, out)
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary folder left


def test_failure_on_new_folder_leaves_nothing(tmp_path, small_result, fast_figures,
                                              monkeypatch):
    import cuetune.report.html as H

    monkeypatch.setattr(H, "render_report", lambda *a, **k: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        write_study(small_result, tmp_path / "new")
    assert list(tmp_path.iterdir()) == []


# ----- the CLI entry point ------------------------------------------------------------------
def test_run_study_cli_lists(tmp_path, fast_figures):
    synthetic_record(0.5, "calm", 2.0).save(tmp_path / "calm.parquet")
    synthetic_record(1.0, "gusty", 2.0, seed=3).save(tmp_path / "gusty.csv")
    res = run_study_cli(None, [f"25 kt={tmp_path / 'calm.parquet'}", str(tmp_path / "gusty.csv")],
                        ["heliflight-r-baseline", "Soft=heliflight-r-baseline"], "heliflight-r",
                        tmp_path / "out", None, ["roll", "pitch"], "cuetune study ...")
    assert res.conditions == ["25 kt", "gusty"]
    assert res.mts_labels == ["heliflight-r-baseline", "Soft"]
    assert (tmp_path / "out" / "report.html").is_file()
    assert "cuetune study ..." in (tmp_path / "out" / "report.html").read_text()


def test_run_study_cli_errors(tmp_path, fast_figures):
    study = _study_dir(tmp_path)
    out = tmp_path / "out"
    with pytest.raises(CuetuneError, match="not both"):
        run_study_cli(study, ["x.csv"], [], "heliflight-r", out, None, None, "")
    with pytest.raises(CuetuneError, match="no records"):
        run_study_cli(None, [], ["heliflight-r-baseline"], "heliflight-r", out, None, None, "")
    with pytest.raises(CuetuneError, match="no MTSs"):
        run_study_cli(None, [str(tmp_path / "r0.parquet")], [], "heliflight-r", out, None,
                      None, "")
    with pytest.raises(CuetuneError, match="--record 1: record file 'nope.csv' not found"):
        run_study_cli(None, ["nope.csv"], ["heliflight-r-baseline"], "heliflight-r", out, None,
                      None, "")
    with pytest.raises(CuetuneError, match="--mts 1: unknown MTS preset"):
        run_study_cli(None, [str(tmp_path / "r0.parquet")], ["nah"], "heliflight-r", out, None,
                      None, "")
    (tmp_path / "afile").write_text("x")
    with pytest.raises(CuetuneError, match="is a file"):
        run_study_cli(study, [], [], "heliflight-r", tmp_path / "afile", None, None, "")
    pd.DataFrame({"condition": ["25 kt"], "mts": ["Ghost"], "rating": [2], "scale": ["HMFR"]}
                 ).to_csv(tmp_path / "rt.csv", index=False)
    with pytest.raises(CuetuneError, match="unknown MTS 'Ghost'"):
        run_study_cli(study, [], [], "heliflight-r", out, tmp_path / "rt.csv", None, "")
    assert not out.exists()
