"""``cuetune sinacori`` and ``cuetune omct`` take a motion drive of any family (issue 22 item 1):
a family's numbers are its simulated ones (``drive_sinacori``, ``drive_omct``) computed here on
their own, labelled simulated, an axis without a steady sinusoidal response given no number; the
adaptive washout with zero adaptation rates (a CWA) gives the CWA's analytic numbers through the
commands; a CWA's JSON and chart are what the analytic path alone writes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from physics_util import PLATFORM, distinct_mts
from typer.testing import CliRunner

import cuetune.report.figures as F
import cuetune.report.omct_plot as OP
import cuetune.report.sinacori_chart as SC
from cuetune.cli import app
from cuetune.criteria.omct import omct, omct_json
from cuetune.criteria.sinacori import get_criterion, sinacori, sinacori_json
from cuetune.mda.adaptive import AdaptiveWashout
from cuetune.mda.frequency import drive_omct, drive_sinacori
from cuetune.report.omct_plot import drive_omct_method
from cuetune.tuning import load_mts
from cuetune.washout import channel_tf

runner = CliRunner()
ROT_TRANS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _run(args: list[str]) -> str:
    res = runner.invoke(app, args, env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    return res.output


def _spy(monkeypatch, module, name: str) -> list:
    """Replace ``module.name`` (a chart function) by one that records its arguments and returns
    a one-inch blank figure: what the command draws is checked without drawing it (seconds)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    calls: list = []

    def record(*args, **kwargs):
        calls.append((args, kwargs))
        fig = Figure(figsize=(1, 1))
        FigureCanvasAgg(fig)
        return fig

    monkeypatch.setattr(module, name, record)
    return calls


def test_sinacori_command_of_families_is_drive_sinacori(tmp_path, monkeypatch) -> None:
    """A CWA preset, the LQ and the adaptive presets: each family's axes are drive_sinacori's
    points on the Heliflight-R, labelled simulated, without tilt channels; the LQ preset's yaw
    (its washout does not settle) has no numbers and says why; the CWA's entry is its analytic
    one; the chart is the study report's mixed chart of these points and labels."""
    mixed = _spy(monkeypatch, SC, "plot_sinacori_points")
    cwa_only = _spy(monkeypatch, SC, "plot_sinacori")
    js, png = tmp_path / "s.json", tmp_path / "s.png"
    srcs = ["heliflight-r-baseline", "heliflight-r-optimal", "heliflight-r-adaptive"]
    regions = tmp_path / "regions.toml"  # own regions: high up to 100 deg, medium to 150
    regions.write_text("[c.high]\npoints = [[0, 0], [100, 0], [100, 2], [0, 2], [0, 0]]\n"
                       "[c.medium]\npoints = [[0, 0], [150, 0], [150, 2], [0, 2], [0, 0]]\n")
    text = _run(["sinacori", *srcs, "--criterion", "c", "--regions", str(regions),
                 "--json", str(js), "--out", str(png)])
    got = json.loads(js.read_text())
    assert list(got) == srcs
    crit = get_criterion("c", regions)
    assert got["heliflight-r-baseline"] == sinacori_json(["heliflight-r-baseline"], crit)[
        "heliflight-r-baseline"]
    direct = {p: drive_sinacori(p, PLATFORM, crit) for p in srcs[1:]}
    # the criterion matters here: regions differ from the default criterion's
    default = drive_sinacori("heliflight-r-optimal", PLATFORM)
    assert any(q is not None and q.region != default[a].region
               for a, q in direct["heliflight-r-optimal"].items())
    assert direct["heliflight-r-optimal"]["yaw"] is None  # the case below is a real one
    for p, pts in direct.items():
        assert list(got[p]) == list(ROT_TRANS), p  # no tilt channel
        for ax, q in pts.items():
            v = got[p][ax]
            assert v["method"] == "simulated", (p, ax)
            if q is None:
                assert v["gain"] is v["phase_deg"] is v["region"] is None, (p, ax)
                assert "no steady sinusoidal response" in v["note"], (p, ax)
                continue
            assert v["gain"] == pytest.approx(q.gain, rel=1e-12), (p, ax)
            assert v["phase_deg"] == pytest.approx(q.phase_deg, rel=1e-12), (p, ax)
            assert v["region"] == q.region and "note" not in v, (p, ax)
    assert "heliflight-r-optimal (simulated)" in text and "no steady sinusoid" in text
    assert not cwa_only and len(mixed) == 1 and png.is_file()
    (points, names, got_crit), kw = mixed[0]
    assert names == ["heliflight-r-baseline", "heliflight-r-optimal (optimal, simulated)",
                     "heliflight-r-adaptive (adaptive, simulated)"]
    assert kw == {"legend_title": "MTS or motion drive"} and got_crit.name == "c"
    assert points == [sinacori("heliflight-r-baseline", crit), *direct.values()]


def test_omct_command_of_a_family_is_drive_omct(tmp_path, monkeypatch) -> None:
    """The adaptive preset beside a CWA: its tests are drive_omct's at the given amplitude
    ("simulated", one run per test and frequency, the not-sinusoidal pitch->surge response at
    15.8 rad/s flagged and said so); the CWA's analytic. A family of MULTISINE_FAMILIES (the
    MPC; here the adaptive put in it) gets drive_omct's multisine by default and its sines with
    --method simulated."""
    js = tmp_path / "o.json"
    tests = ["pitch->surge", "roll->roll"]
    args = ["omct", "heliflight-r-baseline", "heliflight-r-adaptive", "--amplitude", "0.7",
            "--test", tests[0], "--test", tests[1], "--json", str(js)]
    text = _run(args)
    got = json.loads(js.read_text())
    sim = drive_omct("heliflight-r-adaptive", PLATFORM, tests=tests, amplitude=0.7)
    assert got["heliflight-r-adaptive"] == omct_json({"a": sim})["a"]
    assert got["heliflight-r-adaptive"]["roll->roll"]["amplitude"] == 0.7
    assert sim["pitch->surge"].limited[-1] and "distorted" in sim["pitch->surge"].limiters
    assert "not sinusoidal" in text and "heliflight-r-adaptive (simulated)" in text
    ana = omct(load_mts("heliflight-r-baseline"), PLATFORM, tests=tests, amplitude=0.7)
    assert got["heliflight-r-baseline"] == omct_json({"b": ana})["b"]

    assert drive_omct_method("mpc", "analytic") == "multisine"
    monkeypatch.setattr(F, "MULTISINE_FAMILIES", ("adaptive",))
    _run(["omct", "heliflight-r-adaptive", "--test", "roll->roll", "--json", str(js)])
    multi = drive_omct("heliflight-r-adaptive", PLATFORM, tests="roll->roll",
                       method="multisine")
    assert json.loads(js.read_text()) == omct_json({"heliflight-r-adaptive": multi})
    assert multi["roll->roll"].method == "simulated multisine"
    _run(["omct", "heliflight-r-adaptive", "--test", "roll->roll", "--method", "simulated",
          "--json", str(js)])
    sines = drive_omct("heliflight-r-adaptive", PLATFORM, tests="roll->roll")
    assert json.loads(js.read_text()) == omct_json({"heliflight-r-adaptive": sines})


def test_commands_give_a_zero_rate_adaptive_file_the_cwas_numbers(tmp_path) -> None:
    """The adaptive washout with every adaptation rate 0 on an MTS whose channels all differ
    (a CWA, tests/test_study_families.py), as a family file: ``omct`` gives the CWA's analytic
    OMCT to 1 % in gain and 0.1 deg in phase, ``sinacori`` its filters at 1 rad/s to 1e-3 in
    gain and 0.02 deg in phase (surge and sway: the high-pass times 1 - the tilt low-pass)."""
    mts = distinct_mts()
    a = AdaptiveWashout({}, name="zero-rates",
                        settings={"mts": str(mts.save(tmp_path / "distinct.toml"))})
    path = a.with_values({n: 0.0 for n in a.names if n.startswith("rate_")}).save(
        tmp_path / "zero.toml")
    js = tmp_path / "o.json"
    tests = ["sway->sway", "surge->pitch"]
    _run(["omct", str(path), "--test", tests[0], "--test", tests[1], "--json", str(js)])
    got = next(iter(json.loads(js.read_text()).values()))
    ana = omct(mts, PLATFORM, tests=tests)
    for t in tests:
        assert got[t]["method"] == "simulated" and not any(got[t]["limited"]), t
        np.testing.assert_allclose(got[t]["gain"], ana[t].gain, rtol=0.01, err_msg=t)
        np.testing.assert_allclose(got[t]["phase_deg"], ana[t].phase_deg, atol=0.1, err_msg=t)

    _run(["sinacori", str(path), "--json", str(js)])
    got = next(iter(json.loads(js.read_text()).values()))
    cwa = sinacori(mts)
    j = np.array([1.0])
    for ax in ("heave", "roll", "pitch", "yaw"):
        assert got[ax]["gain"] == pytest.approx(cwa[ax].gain, rel=1e-3), ax
        assert got[ax]["phase_deg"] == pytest.approx(cwa[ax].phase_deg, abs=0.02), ax
    for ax, tilt in (("surge", "tilt_pitch"), ("sway", "tilt_roll")):
        h = channel_tf(mts, ax).freqresp(j)[0] * (1 - channel_tf(mts, tilt).freqresp(j)[0])
        assert got[ax]["gain"] == pytest.approx(abs(h), rel=1e-3), ax
        assert got[ax]["phase_deg"] == pytest.approx(np.degrees(np.angle(h)) % 360,
                                                     abs=0.02), ax


def test_cwa_output_is_the_analytic_paths(tmp_path, monkeypatch) -> None:
    """CWA MTSs only (a preset, a file): the JSON of both commands is, byte for byte, what the
    analytic functions give on their own, and the charts are drawn as before (plot_sinacori of
    the MTSs, plot_omct of the analytic results), not by the mixed chart."""
    mixed = _spy(monkeypatch, SC, "plot_sinacori_points")
    cwa_only = _spy(monkeypatch, SC, "plot_sinacori")
    omct_plot = _spy(monkeypatch, OP, "plot_omct")
    mine = load_mts("heliflight-r-baseline").with_tuned({"yaw.k": 1.0}, name="mine")
    srcs = ["heliflight-r-baseline", str(mine.save(tmp_path / "mine.toml"))]
    mtss = [load_mts(s) for s in srcs]
    js, png = tmp_path / "s.json", tmp_path / "s.png"
    _run(["sinacori", *srcs, "--criterion", "sinacori1973", "--json", str(js),
          "--out", str(png)])
    crit = get_criterion("sinacori1973")
    assert js.read_text() == json.dumps(sinacori_json(mtss, crit), indent=2) + "\n"
    assert not mixed and len(cwa_only) == 1 and png.is_file()
    (got_mtss, got_crit), kw = cwa_only[0]
    assert got_mtss == mtss and got_crit.name == "sinacori1973" and kw == {}

    tests = ["pitch->pitch", "surge->pitch"]
    _run(["omct", *srcs, "--test", tests[0], "--test", tests[1], "--json", str(js),
          "--out", str(png)])
    res = {m.name: omct(m, PLATFORM, tests=tests) for m in mtss}
    assert js.read_text() == json.dumps(omct_json(res), indent=2, ensure_ascii=False) + "\n"
    ((got, got_tests, bounds), _), = omct_plot
    assert list(got) == list(res) and list(got_tests) == tests and bounds is None
    assert omct_json(got) == omct_json(res)


def test_a_bad_family_file_is_refused_naming_it(tmp_path) -> None:
    """A family file with a misspelt parameter: both commands exit 2 with a line naming the file
    and the parameter, and write nothing."""
    bad = tmp_path / "lq.toml"
    bad.write_text('family = "optimal"\n[parameters]\nw_rot_z = 1.0\n')
    for cmd in ("sinacori", "omct"):
        res = runner.invoke(app, [cmd, str(bad), "--json", str(tmp_path / "o.json")],
                            env={"COLUMNS": "200"})
        assert res.exit_code == 2, res.output
        assert "lq.toml" in res.output and "w_rot_z" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lq.toml"]
