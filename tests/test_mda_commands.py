"""Every command that takes an MTS takes any family (issue 22 item 1): ``bound --mts``, the
campaign's ``mts = [...]``, ``ladder --mts`` and the browser tuner, on short records with the
fast families (optimal, adaptive)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from physics_util import PLATFORM
from test_bound import _rigid_body_record
from typer.testing import CliRunner

from cuetune.assess import assess
from cuetune.cli import app
from cuetune.errors import TuningError
from cuetune.mda import assess_drive, load_drive
from cuetune.metrics import worst_margin
from cuetune.ocp import bound
from cuetune.records import load_record

runner = CliRunner()


# ---- bound --mts ------------------------------------------------------------------------------
def test_bound_from_a_family_drive_starts_from_its_trajectory(tmp_path: Path) -> None:
    """``bound --mts heliflight-r-optimal``: the drive is judged by its own trajectory (its
    VMPE equals the MDA scorer's), U starts from it (it is better than the baseline and
    inside the limits) and is at most its VMPE; the share is (start - drive) / (start - U)."""
    path = tmp_path / "rec.csv"
    _rigid_body_record(duration_s=2.0, rate_hz=25.0).save(path)
    rec = load_record(path)  # as the command reads it
    drive = load_drive("heliflight-r-optimal")
    own = assess_drive(rec, drive, PLATFORM, signals=False)
    base = assess(rec, "heliflight-r-baseline", PLATFORM, signals=False)
    # preconditions of "U started from the drive": better than the start, inside at 95 %
    assert own.vmpe_nrmse_percent < base.vmpe_nrmse_percent
    use = worst_margin({k: np.asarray(v)[None] for k, v in own.summary.items()})[0]
    assert use <= 0.95
    out = tmp_path / "b.json"
    r = runner.invoke(app, ["bound", str(path), "--mts", "heliflight-r-optimal", "--rounds",
                            "1", "--json", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())["bounds"][0]
    c = d["comparison"]
    assert c["mts"] == "heliflight-r-optimal" and c["start"] == "heliflight-r-baseline"
    assert d["optimum_started_from"]["mts"] == "heliflight-r-optimal"
    assert c["mts_vmpe_nrmse_percent"] == pytest.approx(own.vmpe_nrmse_percent, rel=1e-9)
    assert c["start_vmpe_nrmse_percent"] == pytest.approx(base.vmpe_nrmse_percent, rel=1e-9)
    u = d["optimum_objective"]
    assert d["within_limits"] and u <= c["mts_value"] + 1e-12
    assert d["lower_bound_objective"] <= u + 1e-9
    share = (c["start_value"] - c["mts_value"]) / (c["start_value"] - u)
    assert c["share_of_achievable_gain"] == pytest.approx(share, rel=1e-12)
    # the Python API takes the drive itself; a family's name is refused with what to do
    res = bound(rec, PLATFORM, mts=drive, max_rounds=1, compute_lower=False)
    assert res.optimum_value == pytest.approx(u, rel=1e-12)
    for name in ("heliflight-r-optimal", drive.save(tmp_path / "o.toml")):
        with pytest.raises(TuningError, match="pass the drive, cuetune.mda.load_drive"):
            bound(rec, PLATFORM, mts=name)


def test_bound_refuses_a_diverging_drive_trajectory() -> None:
    """A drive whose trajectory is not finite is refused naming it and the sample."""
    rec = _rigid_body_record(duration_s=1.0, rate_hz=25.0)
    drive = load_drive("heliflight-r-optimal")

    class Broken:
        name = "broken"

        def trajectory(self, prep):
            tr = drive.trajectory(prep)
            tr.accel[7, 2] = np.nan
            return tr

    with pytest.raises(Exception, match="drive 'broken': trajectory accel is not finite at "
                                        "sample 7"):
        bound(rec, PLATFORM, mts=Broken(), compute_lower=False, max_rounds=1)


# ---- the campaign's mts = [...] ----------------------------------------------------------------
def test_campaign_assesses_a_family_and_reassesses_a_changed_weight_without_reflying(
        tmp_path: Path) -> None:
    """A family file in ``mts = [...]``: its row equals ``assess_drive`` on the stored record;
    one weight changed re-assesses that drive only and flies nothing; the CWA's case hash is
    the MTS's as before (``content_hash("mts", MTS)``)."""
    from cuetune.campaign import load_campaign, run_campaign
    from cuetune.campaign.cases import content_hash
    from cuetune.mda.optimal import OptimalWashout
    from cuetune.tuning import load_mts

    OptimalWashout(name="lq").save(tmp_path / "lq.toml")
    camp = tmp_path / "c.toml"
    camp.write_text('name = "fam"\n[[group]]\nname = "hov"\nscenario = "hover"\n'
                    'wind_kt = [20]\nseed_count = 1\nmts = ["heliflight-r-baseline", '
                    '"lq.toml"]\n[group.options]\nduration_s = 3.0\n', encoding="utf-8")
    out = tmp_path / "out"
    first = run_campaign(load_campaign(camp), out, scheduler="serial")
    assert first.complete and (first.flown, first.assessed) == (1, 2)
    t1 = first.table.set_index("mts")
    assert t1.loc["heliflight-r-baseline", "mts_hash"] == content_hash(
        "mts", load_mts("heliflight-r-baseline"))
    rec = load_record(out / "flights" / f"{t1.loc['lq', 'flight_hash']}.parquet")
    lq = load_drive(tmp_path / "lq.toml")
    assert t1.loc["lq", "vmpe"] == pytest.approx(
        assess_drive(rec, lq, signals=False).vmpe, rel=1e-12)
    assert load_drive(out / "mts" / f"{t1.loc['lq', 'mts_hash']}.toml").values == lq.values
    # one weight changed, the name kept: the drive is re-assessed, nothing re-flown
    lq2 = lq.with_values({"q_pos_x": 4.0 * lq.value("q_pos_x")})
    lq2.save(tmp_path / "lq.toml")
    second = run_campaign(load_campaign(camp), out, scheduler="serial")
    assert (second.flown, second.reused_flights) == (0, 1)
    assert (second.assessed, second.reused_assessments) == (1, 1)
    t2 = second.table.set_index("mts")
    assert t2.loc["lq", "assess_hash"] != t1.loc["lq", "assess_hash"]
    assert t2.loc["heliflight-r-baseline", "assess_hash"] == t1.loc["heliflight-r-baseline",
                                                                     "assess_hash"]
    want = assess_drive(rec, lq2, signals=False).vmpe
    assert t2.loc["lq", "vmpe"] == pytest.approx(want, rel=1e-12)
    assert abs(want - t1.loc["lq", "vmpe"]) > 1e-6  # the weight matters on this record


# ---- ladder --mts FAMILY ----------------------------------------------------------------------
def _unit_cube(drive, values: np.ndarray) -> np.ndarray:
    """A parameter vector in the unit cube of ``drive``'s bounds (log where the spec says),
    computed here from the specs, not by the search's own encoder."""
    out = []
    for spec, v in zip(drive.SPECS, values, strict=True):
        lo, hi = drive.bounds()[0][drive.names.index(spec.name)], drive.bounds()[1][
            drive.names.index(spec.name)]
        if hi == lo:
            out.append(0.0)
        elif spec.log:
            out.append((np.log(v) - np.log(lo)) / (np.log(hi) - np.log(lo)))
        else:
            out.append((v - lo) / (hi - lo))
    return np.array(out)


def test_ladder_of_a_family_spaces_rungs_on_the_unit_cube_path(tmp_path: Path) -> None:
    """``ladder --mts SOFT.toml --optimum heliflight-r-optimal``: four rungs of the optimal
    family whose VMPE (re-assessed from the written files) is evenly spaced from the start's
    to the optimum's within 2 % of a step, each inside 95 % of every limit, each on the
    straight unit-cube segment between the two ends; CWA-only options are refused."""
    path = tmp_path / "rec.csv"
    _rigid_body_record(duration_s=2.0, rate_hz=25.0).save(path)
    rec = load_record(path)
    best = load_drive("heliflight-r-optimal")
    hi = best.bounds()[1]
    soft = best.with_values({n: float(h) for n, h in zip(best.names, hi, strict=True)
                             if n.startswith("r_")}, name="soft")  # heavy control penalties
    soft.save(tmp_path / "soft.toml")
    out = tmp_path / "rungs"
    r = runner.invoke(app, ["ladder", str(path), "--mts", str(tmp_path / "soft.toml"),
                            "--optimum", "heliflight-r-optimal", "--out-dir", str(out),
                            "--json", str(tmp_path / "l.json")])
    assert r.exit_code == 0, r.output
    names = ["benign", "intermediate", "responsive", "optimised"]
    rungs = [load_drive(out / f"{n}.toml") for n in names]
    assert all(d.FAMILY == "optimal" for d in rungs)
    got = [assess_drive(rec, d, PLATFORM, signals=False) for d in rungs]
    v = np.array([a.vmpe_nrmse_percent for a in got])
    v0 = assess_drive(rec, soft, PLATFORM, signals=False).vmpe_nrmse_percent
    v1 = assess_drive(rec, best, PLATFORM, signals=False).vmpe_nrmse_percent
    step = (v1 - v0) / 3
    assert step < -1.0  # a real spread: several % of VMPE between the ends
    np.testing.assert_allclose(v, v0 + step * np.arange(4), rtol=0, atol=0.02 * abs(step))
    for a in got:
        use = worst_margin({k: np.asarray(x)[None] for k, x in a.summary.items()})[0]
        assert use <= 0.95
    z0, z1 = _unit_cube(soft, soft.vector()), _unit_cube(soft, best.vector())
    table = json.loads((tmp_path / "l.json").read_text())["rungs"]
    for d, row in zip(rungs, table, strict=True):
        np.testing.assert_allclose(_unit_cube(soft, d.vector()),
                                   z0 + row["path_fraction"] * (z1 - z0), atol=1e-9)
    bad = runner.invoke(app, ["ladder", str(path), "--mts", "heliflight-r-optimal",
                              "--out-dir", str(out), "--free", "gains"])
    assert bad.exit_code == 2 and "--free work only for the CWA" in bad.output


# ---- tune (the browser tuner) -----------------------------------------------------------------
@pytest.fixture(scope="module")
def family_tuner(tmp_path_factory: pytest.TempPathFactory):
    """A tuner session on the optimal family's preset, one 4-s record."""
    from cuetune.tuner import TunerSession

    path = tmp_path_factory.mktemp("fam-tuner") / "rec.csv"
    _rigid_body_record(duration_s=4.0, rate_hz=25.0).save(path)
    rec = load_record(path)
    return TunerSession([rec], load_drive("heliflight-r-optimal"), PLATFORM), rec, path


def test_tuner_sliders_are_the_family_parameters_and_numbers_are_assess_drive(family_tuner
                                                                              ) -> None:
    """``tune --mts heliflight-r-optimal``: one control per parameter of SPECS with its bounds,
    unit and scale; an edited drive (the file's structure as JSON) is assessed as
    ``assess_drive`` assesses it; a CWA MTS is refused in that session; save/parse round-trip;
    the optimiser returns a drive of the family no worse than its start."""
    from cuetune.tuner.session import mts_from_json, mts_from_toml, mts_to_json
    from cuetune.tuning import load_mts

    session, rec, _ = family_tuner
    drive = load_drive("heliflight-r-optimal")
    info = session.info()
    assert info["family"] == "optimal"
    lo, hi = drive.bounds()
    assert [t["name"] for t in info["tuned"]] == [s.name for s in drive.SPECS]
    assert [t["min"] for t in info["tuned"]] == lo.tolist()
    assert [t["max"] for t in info["tuned"]] == hi.tolist()
    assert [t["log"] for t in info["tuned"]] == [s.log for s in drive.SPECS]
    assert info["start"]["parameters"] == drive.values
    edited = mts_to_json(drive)
    edited["parameters"]["q_pos_x"] = 3.0 * drive.value("q_pos_x")
    out = session.assess_all(mts_from_json(edited), view={"record": 0, "points": 50})
    want = assess_drive(rec, drive.with_values({"q_pos_x": edited["parameters"]["q_pos_x"]}),
                        PLATFORM, signals=False)
    assert out["records"][0]["vmpe_nrmse_percent"] == pytest.approx(want.vmpe_nrmse_percent,
                                                                    rel=1e-12)
    assert out["records"][0]["vmpe_nrmse_percent"] != pytest.approx(
        info["start_result"]["records"][0]["vmpe_nrmse_percent"], rel=1e-6)
    assert out["sinacori"] == {} and len(out["view"]["t"]) <= 60
    with pytest.raises(Exception, match="this session tunes family 'optimal'"):
        session.assess_all(load_mts("heliflight-r-baseline"))
    back = mts_from_toml(mts_from_json(edited).to_toml(), "x.toml")
    assert mts_to_json(back)["parameters"] == edited["parameters"]
    session.start_optimise(mts_from_json(edited), budget=6)
    st = session.wait_optimise(120.0)
    assert st["state"] == "done", st
    best = mts_from_json(st["result"])
    assert best.FAMILY == "optimal"
    v_best = assess_drive(rec, best, PLATFORM, signals=False).vmpe_nrmse_percent
    assert v_best <= want.vmpe_nrmse_percent + 1e-9


def test_tuner_page_of_a_family_shows_its_sliders_and_the_assess_drive_vmpe(family_tuner
                                                                            ) -> None:
    """The page in headless chromium on an optimal-family session: one slider per parameter,
    no CWA control; typing a weight shows the VMPE ``assess_drive`` gives; no console error."""
    from test_tuner_browser import ARGS, CHROMIUM, _need_browser

    from cuetune.tuner import TunerServer

    session, rec, _ = family_tuner
    drive = load_drive("heliflight-r-optimal")
    sync_playwright = _need_browser()
    server = TunerServer(session, port=0)
    server.start_background()
    pw = sync_playwright().start()
    try:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(server.url)
        page.wait_for_function("() => window.cuetuneTimings && window.cuetuneTimings.length > 0",
                               timeout=60000)
        ids = page.evaluate("""() => [...document.querySelectorAll(
            '#coefficients input[type=range]')].map(e => e.id.slice(3))""")
        assert ids == [s.name for s in drive.SPECS]
        assert page.locator("#lim-enabled").count() == 0
        n = page.evaluate("() => window.cuetuneTimings.length")
        box = page.locator("#ctl-q_pos_x")
        box.fill("0.5")
        box.press("Enter")
        box.blur()
        page.wait_for_function(f"() => window.cuetuneTimings.length > {n}")
        page.wait_for_timeout(50)
        want = assess_drive(rec, drive.with_values({"q_pos_x": 0.5}), PLATFORM,
                            signals=False).vmpe_nrmse_percent
        cell = page.locator("#vmpe-0")
        assert float(cell.get_attribute("data-value")) == pytest.approx(want, rel=1e-12)
        assert cell.inner_text() == f"{want:.2f}"
        assert not errors, errors
        browser.close()
    finally:
        pw.stop()
        server.shutdown()
        server.server_close()
