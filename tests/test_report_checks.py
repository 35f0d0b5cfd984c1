"""The report's numbers and conventions: layers, limit flags, the smoothed spectrum, dominant
axes, OMCT phase branches, Sinacori marker spreading and one-run-per-condition studies."""

from __future__ import annotations

import ast
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal
from test_report import _Tables
from test_study import synthetic_record, variant_mts
from trial_util import stub_heavy_figures, trial_record

import cuetune
from cuetune.metrics import NEAR_LIMIT_PERCENT
from cuetune.records import FlightRecord
from cuetune.report.figures import band_rms_spectrum
from cuetune.report.folder import write_study
from cuetune.study import limit_status, metrics_json, run_study

SRC = Path(cuetune.__file__).parent


# ----- 13: one-way layers -------------------------------------------------------------------
def _imports(path: Path) -> set[str]:
    """Every module a file imports, resolved to ``cuetune.*`` names."""
    tree = ast.parse(path.read_text())
    pkg = "cuetune." + ".".join(path.relative_to(SRC).parent.parts) if path.parent != SRC \
        else "cuetune"
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = pkg.split(".")
            if node.level:
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def test_study_does_not_import_the_report():
    study = sorted(str(p.relative_to(SRC)) for p in (SRC / "study").glob("*.py"))
    assert "study/spec.py" in study  # the study package's modules, each checked
    for mod in (*study, "trial.py"):
        bad = [m for m in _imports(SRC / mod) if m.startswith("cuetune.report")]
        assert not bad, (mod, bad)
    # and at run time: importing and running a study loads no report module or matplotlib
    code = ("import sys; import cuetune.study as S; "
            "bad = [m for m in sys.modules if m.startswith(('cuetune.report', 'matplotlib'))]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_report_depends_on_the_study_not_the_reverse():
    folder = _imports(SRC / "report" / "folder.py")
    assert "cuetune.study" in folder
    cli = (SRC / "cli" / "study.py").read_text()
    assert "from ..report.folder import run_study_cli" in cli


# ----- 10: near the limit -----------------------------------------------------------------
def test_limit_status_thresholds():
    assert NEAR_LIMIT_PERCENT == 90.0
    assert limit_status(50.0) == "inside"
    assert limit_status(90.0) == "inside"
    assert limit_status(90.01) == "near"
    assert limit_status(99.9995) == "near"
    assert limit_status(100.5) == "beyond"
    assert limit_status(40.0, within_limits=False) == "beyond"


@pytest.fixture(scope="module")
def phase2(tmp_path_factory):
    """A Phase II study on records that carry a trajectory and controls (like the demo's)."""
    d = tmp_path_factory.mktemp("p2")
    recs = []
    for i, w in enumerate((1.0, 3.0)):
        r = trial_record(0.5 + i, w, 0.1 * (i + 1), f"run{i}", i)
        r.meta["pilot"] = {"model": "test"}  # as the scenarios' records say
        recs.append(r)
    res = run_study(recs, [variant_mts("soft", 0.5), variant_mts("firm", 1.3)], "heliflight-r",
                    record_labels=["25 kt", "45 kt"], name="p2")
    with pytest.MonkeyPatch.context() as mp:
        stub_heavy_figures(mp)
        write_study(res, d / "out")
    html = (d / "out" / "report.html").read_text(encoding="utf-8")
    p = _Tables()
    p.feed(html)
    return {"result": res, "html": html, "parsed": p, "out": d / "out",
            "json": json.loads((d / "out" / "metrics.json").read_text())}


def test_peak_use_and_flags_agree_with_the_use_columns(phase2):
    for row in phase2["json"]["rows"]:
        uses = [v for k, v in row.items() if k.endswith("_use_percent") and k.startswith(
            ("envelope_", "max_stroke"))]
        assert row["max_limit_use_percent"] == pytest.approx(max(uses), rel=1e-12)
        want = ("beyond" if not row["within_limits"] or max(uses) > 100 else
                "near" if max(uses) > 90 else "inside")
        assert row["limit_status"] == want
    h = phase2["html"]
    statuses = {r["limit_status"] for r in phase2["json"]["rows"]}
    if "near" in statuses:
        assert 'id="limits-near"' in h
    if statuses == {"inside"}:
        assert "every peak use at or below 90 %" in h


def test_one_run_per_condition_is_labelled_no_trial(phase2):
    res, js, h = phase2["result"], phase2["json"], phase2["html"]
    assert not res.is_trial
    assert [r["kind"] for r in js["runs"]] == ["pilot-model", "pilot-model"]
    assert all(r["mts"] is None for r in js["runs"])
    assert "fig-trajectory" in phase2["parsed"].ids and "fig-controls" in phase2["parsed"].ids
    assert "so this is no trial" in h and "pilot-model runs" in h
    # the runs table has one row per condition, not per MTS
    assert len(phase2["parsed"].tables["runs"]) - 1 == 2


def test_one_unit_spelling_and_one_correlation_convention(phase2):
    h, js = phase2["html"], phase2["json"]
    assert "m/s^2" not in h and "m/s²" in h
    assert js["units"]["rmse_translational"] == "m/s²"
    assert "ρ [%]" not in h and "ρ [-]" in h
    svg = (phase2["out"] / "figures" / "correlation.svg").read_text()
    assert "[%]" not in svg
    fft = (phase2["out"] / "figures" / "fft.svg").read_text()
    assert "|f_" not in fft and "[Hz]" not in fft and "rad/s" in fft


def test_provenance_is_compact(phase2):
    h = phase2["html"]
    table = phase2["parsed"].tables["records"]
    assert len(table) - 1 == 2
    # the metadata is collapsed: inside <details>, not in the table
    i, j = h.index('id="records"'), h.index("</table>", h.index('id="records"'))
    assert "<pre>" not in h[i:j]
    assert h.count("<details") == 2 and "&quot;amp&quot;" in h


# ----- 9: the smoothed spectrum -------------------------------------------------------------
def test_band_rms_of_a_sine_is_its_rms():
    dt, n = 0.01, 6000
    t = np.arange(n) * dt
    dw = 2 * np.pi / (n * dt)
    for w0, a, exact in ((29 * dw, 0.7, True), (200 * dw, 0.05, True), (3.0, 0.7, False),
                         (20.0, 0.05, False)):
        x = 1.0 + a * np.sin(w0 * t + 0.3)
        w, rms = band_rms_spectrum(x, dt)
        k = int(np.argmax(rms))
        assert w[k] / 2 ** (1 / 12) <= w0 <= w[k] * 2 ** (1 / 12) * 1.0001
        if exact:  # a sine on an FFT bin: all of it in one band
            assert rms[k] == pytest.approx(a / math.sqrt(2), rel=1e-9)
            assert np.sum(rms**2) == pytest.approx(a**2 / 2, rel=1e-9)
        else:  # between bins it leaks, but stays within the neighbouring bands
            near = slice(max(k - 2, 0), k + 3)
            assert math.sqrt(np.sum(rms[near] ** 2)) == pytest.approx(a / math.sqrt(2),
                                                                       rel=0.03)


def test_band_rms_obeys_parseval_and_welch():
    rng = np.random.default_rng(3)
    dt, n = 0.01, 2**15
    x = signal.lfilter([1.0], [1.0, -0.95], rng.standard_normal(n))
    w, rms = band_rms_spectrum(x, dt, w_min=2 * np.pi / (n * dt) * 0.999)
    assert np.sum(rms**2) == pytest.approx(np.var(x), rel=1e-9)
    # each band's mean square equals the integral of a Welch PSD over that band (±20 %)
    f, psd = signal.welch(x, fs=1 / dt, nperseg=2048)
    wf = 2 * np.pi * f
    for wc, r in zip(w, rms, strict=True):
        lo, hi = wc / 2 ** (1 / 12), wc * 2 ** (1 / 12)
        if lo < 2 * np.pi * 4 / (2048 * dt):  # the Welch bins are too coarse down there
            continue
        band = (wf >= lo) & (wf < hi)
        if band.sum() < 4:
            continue
        assert r**2 == pytest.approx(np.sum(psd[band]) * (f[1] - f[0]), rel=0.2)


# ----- 9: dominant axes ---------------------------------------------------------------------
def _record(f_amp: tuple, w_amp: tuple, name: str, meta: dict | None = None) -> FlightRecord:
    t = np.arange(2001) / 100.0
    f = np.zeros((t.size, 3))
    f[:, 2] = -9.80665
    w, wd = np.zeros_like(f), np.zeros_like(f)
    for i in range(3):  # slow rotations: little specific force at the head from the lever arm
        f[:, i] += f_amp[i] * np.sin(2 * np.pi * 0.5 * t + i)
        w[:, i] = w_amp[i] * np.sin(2 * np.pi * 0.1 * t + i)
        wd[:, i] = w_amp[i] * 2 * np.pi * 0.1 * np.cos(2 * np.pi * 0.1 * t + i)
    return FlightRecord(t=t, f_cg=f, omega=w, omega_dot=wd, name=name, meta=meta or {})


def test_dominant_axes_from_shares_or_metadata():
    rec = _record((3.0, 0.05, 0.01), (0.001, 0.1, 0.001), "headwind hover")
    tagged = _record((3.0, 0.05, 0.01), (0.001, 0.1, 0.001), "tagged",
                     meta={"dominant_axes": ["sway", "yaw"]})
    res = run_study([rec, tagged], [variant_mts("m", 1.0)], "heliflight-r",
                    record_labels=["a", "b"])
    axes, shares, src = res.dominant_axes("a")
    assert sorted(axes) == ["pitch", "surge"] and src == "perceived-signal share"
    assert sum(shares.values()) == pytest.approx(1.0)
    # the shares are the aircraft's perceived std per axis in threshold units, independently
    s = res.assessment("a", "m").signals
    thr = res.thresholds.as_array()
    raw = [np.std(s[f"ac_perceived_{a}_{'m_s2' if i < 3 else 'rad_s'}"]) / thr[i]
           for i, a in enumerate(("surge", "sway", "heave", "roll", "pitch", "yaw"))]
    assert shares["pitch"] == pytest.approx(raw[4] / sum(raw), rel=1e-9)
    assert res.dominant_axes("b")[0] == ["sway", "yaw"]
    assert res.dominant_axes("b")[2] == "record metadata"
    assert metrics_json(res)["dominant_axes"]["a"]["axes"] == axes


def test_bad_dominant_axes_metadata_is_refused():
    from cuetune.errors import CuetuneError

    rec = _record((3.0, 0.05, 0.01), (0.001, 0.1, 0.001), "r", meta={"dominant_axes": ["wm"]})
    res = run_study([rec], [variant_mts("m", 1.0)], "heliflight-r")
    with pytest.raises(CuetuneError, match="dominant_axes"):
        res.dominant_axes(res.conditions[0])


# ----- 7: OMCT phases on one branch ---------------------------------------------------------
def test_omct_phases_continuous_from_the_transparent_end_for_every_mts():
    from cuetune.criteria.omct import OMCT_TESTS, omct

    family = [variant_mts(f"s{s}", s) for s in (0.4, 0.7, 1.0, 1.3, 1.6, 1.9)]
    dense = np.logspace(-1, 1.2, 400)
    res = [omct(m, "heliflight-r") for m in family]
    for test in res[0]:
        end = -1 if OMCT_TESTS[test].phase_anchor == "high" else 0
        for m, r in zip(family, res, strict=True):
            ph = r[test].phase_deg
            # at the end where the cueing is transparent, on the principal branch: one
            # convention for every MTS
            assert -180.0 < ph[end] <= 180.0 + 1e-9, (test, m.name, ph[end])
            # continuous along frequency (a dense grid: phase moves fast near a gain notch)
            d = omct(m, "heliflight-r", tests=[test], frequencies=dense)[test].phase_deg
            assert np.all(np.abs(np.diff(d)) < 45.0), (test, m.name)
            assert d[0] == pytest.approx(ph[0], abs=1e-6)
        # neighbouring members of a continuous family stay on one branch there
        at_end = np.array([r[test].phase_deg[end] for r in res])
        assert np.all(np.abs(np.diff(at_end)) < 60.0), (test, at_end)


def test_omct_phase_against_an_independent_filter_response():
    """yaw → yaw has no tilt path: its response is the yaw high-pass alone (seed Eqn of the
    rotational channel, 3rd order with ωb), whose phase from scipy must match on one branch."""
    from cuetune.criteria.omct import omct

    m = variant_mts("m", 1.0)
    ch = m.channel("yaw")
    r = omct(m, "heliflight-r", tests=["yaw->yaw"])["yaw->yaw"]
    num = np.polymul([ch.k, 0.0, 0.0], [1.0, 0.0])
    den = np.polymul([1.0, 2 * ch.zeta * ch.wn, ch.wn**2], [1.0, ch.wb])
    _, h = signal.freqs(num, den, worN=r.frequency_rad_s)
    ref = np.degrees(np.unwrap(np.angle(h)))
    ref -= 360.0 * np.ceil(ref[-1] / 360.0 - 0.5)  # the high-pass is transparent up high
    assert np.allclose(r.phase_deg, ref, atol=1e-6)
    assert np.allclose(r.gain, np.abs(h), rtol=1e-9)


# ----- 10: Sinacori markers: see tests/test_sinacori.py (true coordinates, none clipped) ------


def test_short_record_still_has_a_spectrum():
    rec = synthetic_record(1.0, "r", 3.0)
    w, rms = band_rms_spectrum(rec.f_cg[:, 0], rec.dt)
    assert w.size > 10 and np.all(np.isfinite(rms)) and np.all(np.diff(w) > 0)


def test_summary_flags_a_run_near_the_limit(phase2):
    """The same result with one run's peak use set to 95 %: the summary says "near the limit"
    for that MTS (amber), names the run, and no longer says every run stayed inside."""
    from cuetune.report.html import _summary

    res = phase2["result"]
    rows = [dict(r) for r in phase2["json"]["rows"]]
    for r in rows:
        r.update(max_limit_use_percent=50.0, limit_status="inside", within_limits=True)
    rows[1].update(max_limit_use_percent=95.0, limit_status="near")
    html = _summary(res, rows, {"near_limit_percent": NEAR_LIMIT_PERCENT})
    p = _Tables()
    p.feed(html)
    status = {tr[0][0]: next(a for _, a in tr if a.get("data-key") == "limit_status")
              for tr in p.tables["summary"][2:]}
    assert status[rows[1]["mts"]]["data-value"] == "near"
    assert "near" in status[rows[1]["mts"]]["class"]
    assert all(a["data-value"] == "inside" for m, a in status.items() if m != rows[1]["mts"])
    assert f"{rows[1]['condition']} × {rows[1]['mts']} (95.0 %)" in html
    assert "stayed inside" not in html and 'id="limits-near"' in html
    rows[1].update(max_limit_use_percent=40.0, limit_status="inside")
    assert "with every peak use at or below 90 %" in _summary(res, rows, {})
