"""The families on the command line (issue 22 item 1): ``assess --mts`` takes any family,
``optimise --family`` tunes one, CWA-only commands refuse a family file by name."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from cuetune.cli import app
from cuetune.errors import TuningError
from cuetune.mda import load_drive
from cuetune.mda.optimal import OptimalWashout
from cuetune.tuning import load_mts

runner = CliRunner()


def test_assess_takes_a_family_file(tiny_record_csv, tmp_path) -> None:
    rec = tiny_record_csv(duration_s=6.0)
    fam = OptimalWashout(name="my-optimal").save(tmp_path / "o.toml")
    r = runner.invoke(app, ["assess", str(rec), "--mts", str(fam), "--json",
                            str(tmp_path / "m.json"), "--signals", str(tmp_path / "s.csv")])
    assert r.exit_code == 0, r.output
    assert "MTS my-optimal" in r.output and "VMPE_NRMSE" in r.output
    d = json.loads((tmp_path / "m.json").read_text())
    assert d["mts"] == "my-optimal" and d["vmpe_nrmse_percent"] > 0
    r2 = runner.invoke(app, ["assess", str(rec), "--mts", "heliflight-r-adaptive"])
    assert r2.exit_code == 0, r2.output


def test_optimise_family_writes_a_loadable_drive(tiny_record_csv, tmp_path) -> None:
    rec = tiny_record_csv(duration_s=6.0)
    out = tmp_path / "best.toml"
    r = runner.invoke(app, ["optimise", str(rec), "--family", "optimal", "--budget", "12",
                            "--out", str(out), "--json", str(tmp_path / "o.json")])
    assert r.exit_code == 0, r.output
    best = load_drive(out)
    assert best.FAMILY == "optimal"
    d = json.loads((tmp_path / "o.json").read_text())
    assert d["evaluations"] >= 12 and d["objective"] <= d["start_objective"] + 1e-12
    bad = runner.invoke(app, ["optimise", str(rec), "--family", "optimal", "--free", "gains"])
    assert bad.exit_code == 2 and "--free work only for the CWA" in bad.output
    wrong = runner.invoke(app, ["optimise", str(rec), "--family", "adaptive", "--mts",
                                str(out)])
    assert wrong.exit_code == 2 and "a 'optimal' drive, but --family adaptive" in wrong.output


def test_cwa_only_loader_names_the_family(tmp_path) -> None:
    p = OptimalWashout().save(tmp_path / "o.toml")
    with pytest.raises(TuningError, match="family = 'optimal': this is not a classical"):
        load_mts(p)
    q = tmp_path / "c.toml"
    q.write_text('family = "cwa"\n' + load_mts("heliflight-r-baseline").to_toml())
    assert load_mts(q).to_params().tolist() == load_mts("heliflight-r-baseline").to_params(
    ).tolist()
