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
