"""Studies and reports of motion drives of any family (issue 22 items 1 and 5): a study's rows
are the assessments of each family computed on their own; a family's simulated OMCT and
Sinacori points are a CWA's analytic ones when the family is a CWA (adaptive washout, rates 0);
a bad family file is refused in one line naming it; ``--bound`` starts ``U`` from the best drive
and gives each row its share of the achievable gain."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from physics_util import PLATFORM, distinct_mts, multisine_record
from typer.testing import CliRunner

import cuetune.study.bounds as B
from cuetune.assess import assess, prepare_record
from cuetune.cli import app
from cuetune.criteria.omct import OMCT_FREQUENCIES, omct
from cuetune.criteria.sinacori import sinacori
from cuetune.errors import CuetuneError
from cuetune.mda import assess_drive, load_drive
from cuetune.mda.adaptive import AdaptiveWashout
from cuetune.mda.frequency import drive_omct, drive_sinacori
from cuetune.study import add_bounds, load_study, metrics_json, metrics_row
from cuetune.washout import channel_tf


def _spec(tmp_path: Path, sources: list[tuple[str, str]], n_records: int = 1) -> Path:
    """A study file over short synthetic records with the given (label, source) MTSs."""
    lines = ['name = "families"']
    for i in range(n_records):
        multisine_record(8.0, seed=i, dt=0.02, name=f"r{i}").save(tmp_path / f"r{i}.parquet")
        lines += ["[[record]]", f'path = "r{i}.parquet"', f'label = "c{i}"']
    for lab, src in sources:
        lines += ["[[mts]]", f'source = "{src}"', f'label = "{lab}"']
    path = tmp_path / "study.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y, k


def test_study_rows_are_each_familys_own_assessment(tmp_path) -> None:
    """One CWA MTS, the LQ-optimal, the adaptive and the MPC presets on two records: every row
    is the Assessment that assess (CWA) or assess_drive (the others) gives on that record
    alone, number for number; metrics.json names each label's family."""
    sources = [("Benign", "heliflight-r-baseline"), ("LQ", "heliflight-r-optimal"),
               ("Adaptive", "heliflight-r-adaptive"), ("MPC", "heliflight-r-mpc")]
    spec = load_study(_spec(tmp_path, sources, n_records=2))
    res = spec.run()
    assert res.families == ["cwa", "optimal", "adaptive", "mpc"]
    rows = {(r["condition"], r["mts"]): r for r in res.metrics.to_dict(orient="records")}
    for i in range(2):
        rec = spec.records[i]
        for lab, src in sources:
            a = (assess(rec, src, PLATFORM) if lab == "Benign"
                 else assess_drive(rec, load_drive(src), PLATFORM))
            _same(rows[(f"c{i}", lab)], metrics_row(f"c{i}", lab, a))
    # the families differ from one another on these records: the rows are not one copy
    v = res.vmpe_table()["c0"]
    assert len(set(np.round(v.to_numpy(), 9))) == 4
    assert metrics_json(res)["mts_family"] == {"Benign": "cwa", "LQ": "optimal",
                                               "Adaptive": "adaptive", "MPC": "mpc"}


def test_bad_family_file_in_a_study_is_one_line_naming_it(tmp_path) -> None:
    """A family file with a misspelt parameter: one line naming the study file, the [[mts]]
    entry, the family file and the parameter; the CLI exits 2 with that line."""
    bad = tmp_path / "lq.toml"
    bad.write_text('family = "optimal"\n[parameters]\nw_rot_z = 1.0\n')
    path = _spec(tmp_path, [("Benign", "heliflight-r-baseline"), ("LQ", "lq.toml")])
    with pytest.raises(CuetuneError) as err:
        load_study(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert str(path) in msg and "[[mts]] 2" in msg and str(bad) in msg and "w_rot_z" in msg
    out = CliRunner().invoke(app, ["study", str(path), "--out", str(tmp_path / "o")])
    assert out.exit_code == 2
    assert "lq.toml" in out.output and "w_rot_z" in out.output
    assert not (tmp_path / "o").exists()


def _cwa_adaptive(tmp_path: Path) -> tuple[AdaptiveWashout, object]:
    """The adaptive washout with every adaptation rate 0 on an MTS whose channels all differ:
    a CWA (tests/test_mda_adaptive.py)."""
    mts = distinct_mts()
    path = mts.save(tmp_path / "distinct.toml")
    a = AdaptiveWashout({}, settings={"mts": str(path)})
    return a.with_values({n: 0.0 for n in a.names if n.startswith("rate_")}), mts


def test_simulated_omct_of_a_cwa_family_is_the_analytic_omct(tmp_path) -> None:
    """The simulated OMCT of the adaptive washout at zero rates (a CWA) equals the CWA's
    analytic OMCT (the linearised chain) to 1 % in gain and 0.1 deg in phase: the analytic
    chain is linearised (small angles, T_s = I), the sines are 0.5 deg and 0.05 m/s². On four
    of the frequencies the phase is compared modulo 360 deg (a sparse grid leaves its branch
    open); on the whole grid its branch too."""
    drive, mts = _cwa_adaptive(tmp_path)
    tests = ["roll->roll", "pitch->pitch", "yaw->yaw", "surge->surge", "sway->sway",
             "heave->heave", "pitch->surge", "sway->roll"]
    w = OMCT_FREQUENCIES[[3, 5, 8, 11]]
    sim = drive_omct(drive, PLATFORM, tests=tests, frequencies=w)
    ana = omct(mts, PLATFORM, tests=tests, frequencies=w)
    for t in tests:
        assert sim[t].method == "simulated" and not sim[t].limited.any(), t
        np.testing.assert_allclose(sim[t].gain, ana[t].gain, rtol=0.01, err_msg=t)
        d = (sim[t].phase_deg - ana[t].phase_deg + 180.0) % 360.0 - 180.0
        np.testing.assert_allclose(d, 0.0, atol=0.1, err_msg=t)
    for t in ("sway->sway", "surge->pitch"):
        sim = drive_omct(drive, PLATFORM, tests=t)[t]
        ana = omct(mts, PLATFORM, tests=t)[t]
        np.testing.assert_allclose(sim.gain, ana.gain, rtol=0.01, err_msg=t)
        np.testing.assert_allclose(sim.phase_deg, ana.phase_deg, atol=0.1, err_msg=t)
    # one multisine run per test (every frequency at once, the report's method for the MPC)
    tests = ["roll->roll", "sway->roll"]
    sim = drive_omct(drive, PLATFORM, tests=tests, method="multisine")
    ana = omct(mts, PLATFORM, tests=tests)
    for t in tests:
        assert sim[t].method == "simulated multisine" and not sim[t].limited.any(), t
        np.testing.assert_allclose(sim[t].gain, ana[t].gain, rtol=0.01, err_msg=t)
        np.testing.assert_allclose(sim[t].phase_deg, ana[t].phase_deg, atol=0.1, err_msg=t)


def test_simulated_sinacori_of_a_cwa_family_is_its_filters(tmp_path) -> None:
    """At zero rates, the adaptive washout's simulated Sinacori points are the CWA's filters at
    1 rad/s: the rotational and heave high-passes (cuetune.criteria.sinacori), and the surge and
    sway high-passes times 1 - the tilt low-pass (the tilt takes its share of a pure
    translation), to 1e-3 in gain and 0.02 deg in phase."""
    drive, mts = _cwa_adaptive(tmp_path)
    sim = drive_sinacori(drive, PLATFORM)
    ana = sinacori(mts)
    j = np.array([1.0])
    for ax in ("heave", "roll", "pitch", "yaw"):
        assert sim[ax].gain == pytest.approx(ana[ax].gain, rel=1e-3), ax
        assert sim[ax].phase_deg == pytest.approx(ana[ax].phase_deg, abs=0.02), ax
    for ax, tilt in (("surge", "tilt_pitch"), ("sway", "tilt_roll")):
        h = channel_tf(mts, ax).freqresp(j)[0] * (1 - channel_tf(mts, tilt).freqresp(j)[0])
        assert sim[ax].gain == pytest.approx(abs(h), rel=1e-3), ax
        assert sim[ax].phase_deg == pytest.approx(np.degrees(np.angle(h)) % 360, abs=0.02), ax


def test_bound_starts_from_the_best_drive_and_shares_are_from_the_baseline(tmp_path,
                                                                            monkeypatch):
    """With the LQ washout best, ``U`` is started from its trajectory (and the study's CWA);
    each row's share is (baseline - VMPE) / (baseline - U), the baseline assessed on its own.
    The bound itself is replaced by a stand-in (its own tests are elsewhere)."""
    spec = load_study(_spec(tmp_path, [("Soft", "heliflight-r-phase1"),
                                       ("LQ", "heliflight-r-optimal")]))
    res = spec.run()
    assert res.vmpe_table().loc["LQ", "c0"] < res.vmpe_table().loc["Soft", "c0"]
    seen = {}

    class Fake:
        within_limits = True
        optimum_vmpe_nrmse_percent = 0.5
        lower_bound_value = 0.1

    def fake_bound(rec, platform, **kw):
        seen.update(kw)
        return Fake()

    monkeypatch.setattr(B, "bound", fake_bound)
    add_bounds(res)
    lq = load_drive("heliflight-r-optimal").trajectory(prepare_record(spec.records[0],
                                                                      PLATFORM))
    np.testing.assert_array_equal(seen["start_trajectory"].pose, lq.pose)
    assert seen["start"].name == "heliflight-r-phase1" and "mts" not in seen
    base = assess(spec.records[0], "heliflight-r-baseline", PLATFORM).vmpe_nrmse_percent
    m = res.metrics.set_index("mts")
    for lab in ("Soft", "LQ"):
        v = m.loc[lab, "vmpe_nrmse_percent"]
        assert m.loc[lab, "share_of_achievable_gain"] == pytest.approx((base - v) / (base - 0.5))
        assert m.loc[lab, "achievable_optimum_vmpe_percent"] == 0.5
        assert m.loc[lab, "lower_bound_vmpe_percent"] == 0.1


def test_report_tables_and_chart_of_a_mixed_study(tmp_path) -> None:
    """The report's coefficient table has "—" in a drive's column and the family table the
    drive's own parameters; the Sinacori chart draws a drive's markers only on the axes where
    it has a point (none on the tilt panels)."""
    from cuetune.criteria.sinacori import SinacoriPoint
    from cuetune.report.html import coefficient_rows, family_parameter_rows
    from cuetune.report.sinacori_chart import plot_sinacori_points
    from cuetune.tuning import load_mts

    res = load_study(_spec(tmp_path, [("Benign", "heliflight-r-baseline"),
                                      ("Adaptive", "heliflight-r-adaptive")])).run()
    base, ad = load_mts("heliflight-r-baseline"), load_drive("heliflight-r-adaptive")
    coef = {name: vals for name, _, vals in coefficient_rows(res)}
    assert coef["surge.k"] == [base.channel("surge").k, "—"]
    assert coef["yaw.wn"] == [base.channel("yaw").wn, "—"]
    fam = {name: vals for name, _, vals in family_parameter_rows(res)}
    assert len([n for n in fam if not n.startswith("adaptive.settings.")]) == len(ad.names)
    for n in ad.names:
        assert fam[f"adaptive.{n}"] == ["", ad.value(n)]
    assert fam["adaptive.settings.mts"] == ["", "heliflight-r-baseline"]
    drive_pts = {ax: SinacoriPoint(0.5, 40.0, "low") for ax in ("surge", "sway", "heave",
                                                                 "roll", "pitch")}
    drive_pts["yaw"] = None
    fig = plot_sinacori_points([sinacori(base), drive_pts], ["Benign", "Adaptive"])
    markers = [sum(1 for ln in ax.get_lines() if ln.get_marker() not in ("None", None, ""))
               for ax in fig.axes[:8]]
    assert markers == [2, 2, 2, 2, 2, 1, 1, 1]  # six axes, then tilt pitch and tilt roll
