"""Campaigns on Dask (issue 19): a real LocalCluster and a real scheduler + worker, checked
against a serial run and against :func:`cuetune.assess` on the stored records.

Short hovers keep it fast (a 10-s hover is about 0.5 s of JSBSim after the first; a deck
landing about 6.5 s, so none is flown here).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from cuetune.assess import assess
from cuetune.campaign import (
    CampaignError,
    Engine,
    FlightCase,
    assess_cases,
    fly_cases,
    load_campaign,
    parse_campaign,
    run_campaign,
)
from cuetune.cli import app
from cuetune.records import load_record
from cuetune.scenarios import hover
from cuetune.tuning import load_mts

SRC = str(Path(__file__).resolve().parents[1] / "src")
HOVER_S = 3.0
CAMPAIGN = f"""
name = "test"
[[group]]
name = "hov"
scenario = "hover"
wind_kt = [15, 30]
seed_count = 2
mts = ["heliflight-r-baseline", "heliflight-r-phase1"]
[group.options]
duration_s = {HOVER_S}
"""
N_FLIGHTS, N_MTS = 4, 2


def _env() -> dict[str, str]:
    """Subprocesses import this worktree's cuetune (also the Dask workers they start)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def campaign_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write(tmp_path_factory.mktemp("campaign") / "c.toml", CAMPAIGN)


@pytest.fixture(scope="module")
def serial(campaign_file: Path, tmp_path_factory: pytest.TempPathFactory):
    """The reference: the campaign run in this process, without Dask."""
    out = tmp_path_factory.mktemp("serial") / "out"
    return run_campaign(load_campaign(campaign_file), out, scheduler="serial")


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster of 2 worker processes for the tests that share it."""
    with Engine(workers=2) as eng:
        yield eng


def _key(df: pd.DataFrame) -> pd.DataFrame:
    return df.sort_values("assess_hash").reset_index(drop=True)


def assert_same_results(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Same rows; numbers equal to 1e-12, everything else exactly."""
    a, b = _key(a), _key(b)
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b) and list(a["assess_hash"]) == list(b["assess_hash"])
    for col in a.columns:
        if pd.api.types.is_float_dtype(a[col]):
            np.testing.assert_allclose(a[col].to_numpy(), b[col].to_numpy(), rtol=1e-12,
                                       atol=1e-12, err_msg=col)
        else:
            assert list(a[col]) == list(b[col]), col


# ---- the serial reference is right ------------------------------------------------------------
def test_serial_run_matches_assess_on_the_stored_records(serial) -> None:
    """Every row equals cuetune.assess on the record the dataset holds, and that record is the
    scenario's own flight of the case (flown again here)."""
    table = serial.table
    assert len(table) == N_FLIGHTS * N_MTS and serial.complete
    assert serial.flown == N_FLIGHTS and serial.assessed == N_FLIGHTS * N_MTS
    assert sorted(set(zip(table["wind_kt"], table["seed"], strict=True))) == [
        (w, s) for w in (15.0, 30.0) for s in (0, 1)]
    for row in table.itertuples():
        rec = load_record(serial.out_dir / "flights" / f"{row.flight_hash}.parquet")
        a = assess(rec, row.mts, "heliflight-r", signals=False)
        assert row.vmpe == pytest.approx(a.vmpe_nrmse_percent, rel=1e-12)
        assert row.within_limits == a.within_limits
        assert row.max_stroke_use_percent == pytest.approx(
            a.to_dict()["actuators"]["max_stroke_use_percent"], rel=1e-12)
    # one record re-flown directly by the scenario: the campaign's flight is that flight
    row = table.iloc[0]
    direct = hover(seed=int(row.seed), wind_kt=float(row.wind_kt), duration_s=HOVER_S)
    stored = load_record(serial.out_dir / "flights" / f"{row.flight_hash}.parquet")
    np.testing.assert_allclose(stored.f_cg, direct.f_cg, rtol=0, atol=1e-12)
    manifest = json.loads(serial.manifest_path.read_text())
    assert manifest["counts"] == {"flights": N_FLIGHTS, "flights_done": N_FLIGHTS,
                                  "flights_failed": 0, "assessments": N_FLIGHTS * N_MTS,
                                  "assessments_done": N_FLIGHTS * N_MTS}
    assert set(manifest["versions"]) >= {"cuetune", "numpy", "numba", "jsbsim", "dask"}


# ---- LocalCluster ---------------------------------------------------------------------------
def test_local_cluster_equals_serial(serial, campaign_file: Path, cluster: Engine,
                                     tmp_path: Path) -> None:
    res = run_campaign(load_campaign(campaign_file), tmp_path / "out", engine=cluster)
    assert cluster.worker_count() == 2
    assert res.complete and res.flown == N_FLIGHTS and res.assessed == N_FLIGHTS * N_MTS
    assert_same_results(res.table, serial.table)
    # a rerun finds everything and runs nothing
    again = run_campaign(load_campaign(campaign_file), tmp_path / "out", engine=cluster)
    assert (again.flown, again.assessed) == (0, 0)
    assert (again.reused_flights, again.reused_assessments) == (N_FLIGHTS, N_FLIGHTS * N_MTS)
    assert_same_results(again.table, serial.table)


def test_killed_worker_still_gives_the_complete_dataset(serial, campaign_file: Path,
                                                        cluster: Engine,
                                                        tmp_path: Path) -> None:
    """SIGKILL a worker while it flies a case: Dask reruns its cases on the others."""
    client = cluster.client
    killed: list[int] = []

    def kill_a_busy_worker(done: int, total: int) -> None:
        if killed or done < 1:
            return
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            busy = {w: keys for w, keys in client.processing().items() if keys}
            if busy:
                addr = next(iter(busy))
                pid = client.run(os.getpid, workers=[addr])[addr]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            time.sleep(0.05)

    res = run_campaign(load_campaign(campaign_file), tmp_path / "out", engine=cluster,
                       progress=kill_a_busy_worker)
    assert killed, "no worker was busy to kill"
    assert res.complete and not res.errors
    assert_same_results(res.table, serial.table)
    # the nanny restarted it: two workers again, the killed one gone
    deadline = time.monotonic() + 60.0
    while cluster.worker_count() < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert killed[0] not in cluster.worker_pids()


def test_stopped_run_then_rerun_runs_only_the_missing_cases(serial, campaign_file: Path,
                                                           cluster: Engine,
                                                           tmp_path: Path) -> None:
    out = tmp_path / "out"
    stop = threading.Event()

    def stop_after_first(done: int, total: int) -> None:
        if done >= 1:
            stop.set()

    first = run_campaign(load_campaign(campaign_file), out, engine=cluster,
                         progress=stop_after_first, stop=stop)
    assert first.interrupted and first.missing
    stored_f = len(list((out / "flights").glob("*.parquet")))
    stored_a = len(list((out / "assess").glob("*.parquet")))
    assert stored_f < N_FLIGHTS and stored_a == N_FLIGHTS * N_MTS - len(first.missing)
    assert not list(out.rglob("*.part")), "a half-written part was left"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["run"]["interrupted"] is True
    assert manifest["counts"]["assessments_done"] == stored_a
    second = run_campaign(load_campaign(campaign_file), out, engine=cluster)
    assert second.complete
    assert second.flown == N_FLIGHTS - stored_f
    assert second.assessed == N_FLIGHTS * N_MTS - stored_a
    assert_same_results(second.table, serial.table)


def test_changed_mts_reassesses_without_reflying(serial, campaign_file: Path,
                                                 cluster: Engine, tmp_path: Path) -> None:
    out = tmp_path / "out"
    run_campaign(load_campaign(campaign_file), out, engine=cluster)
    # a third MTS: the baseline with a softer surge gain, in a file beside the campaign
    mts = load_mts("heliflight-r-baseline").with_tuned({"surge.k": 0.3}, name="softer")
    mts.save(tmp_path / "softer.toml")
    changed = _write(tmp_path / "c2.toml", CAMPAIGN.replace(
        'mts = ["heliflight-r-baseline", "heliflight-r-phase1"]',
        'mts = ["heliflight-r-baseline", "heliflight-r-phase1", "softer.toml"]'))
    res = run_campaign(load_campaign(changed), out, engine=cluster)
    assert res.flown == 0 and res.reused_flights == N_FLIGHTS
    assert res.assessed == N_FLIGHTS and res.reused_assessments == N_FLIGHTS * N_MTS
    new = res.table[res.table["mts"] == "softer"]
    assert len(new) == N_FLIGHTS
    for row in new.itertuples():
        rec = load_record(out / "flights" / f"{row.flight_hash}.parquet")
        assert row.vmpe == pytest.approx(assess(rec, mts, signals=False).vmpe, rel=1e-12)
    assert_same_results(res.table[res.table["mts"] != "softer"], serial.table)


def test_fly_and_assess_cases_through_the_engine(cluster: Engine, tmp_path: Path) -> None:
    """The helpers robust tuning uses: records equal the scenario's, rows equal assess()."""
    cases = [FlightCase.make("hover", seed=s, wind_kt=20, duration_s=HOVER_S) for s in (4, 5)]
    recs = fly_cases(cases, engine=cluster, out_dir=tmp_path / "cache")
    assert [r.meta["campaign_flight"]["hash"] for r in recs] == [c.hash for c in cases]
    direct = hover(seed=5, wind_kt=20, duration_s=HOVER_S)
    np.testing.assert_allclose(recs[1].omega, direct.omega, rtol=0, atol=1e-12)
    assert len(list((tmp_path / "cache" / "flights").glob("*.parquet"))) == 2
    # cached: served from the folder, equal to what was flown
    again = fly_cases(cases, scheduler="serial", out_dir=tmp_path / "cache")
    np.testing.assert_allclose(again[0].f_cg, recs[0].f_cg, rtol=0, atol=1e-12)
    rows = assess_cases(recs, ["heliflight-r-baseline", "heliflight-r-phase1"],
                        engine=cluster)
    assert list(rows["mts"]) == ["heliflight-r-baseline", "heliflight-r-phase1"] * 2
    assert list(rows["seed"]) == [4, 4, 5, 5]
    for row, rec, mts in zip(rows.itertuples(), [recs[0], recs[0], recs[1], recs[1]],
                             ["heliflight-r-baseline", "heliflight-r-phase1"] * 2,
                             strict=True):
        assert row.vmpe == pytest.approx(assess(rec, mts, signals=False).vmpe, rel=1e-12)


# ---- a real scheduler and worker, as separate processes ---------------------------------------
def _start(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", *args], env=_env(),
                            stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)


def test_cli_on_a_running_scheduler_and_worker(serial, tmp_path: Path) -> None:
    """`dask scheduler` and `dask worker` as their own processes on 127.0.0.1; the CLI
    connects with --scheduler (half the campaign: one wind)."""
    campaign_file = _write(tmp_path / "c.toml", CAMPAIGN.replace("wind_kt = [15, 30]",
                                                                 "wind_kt = [30]"))
    sched_file = tmp_path / "scheduler.json"
    procs = [_start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                     "--scheduler-file", str(sched_file)], tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            assert procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(_start(["worker", "--scheduler-file", str(sched_file), "--nworkers", "1",
                             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host",
                             "127.0.0.1"],
                            tmp_path / "worker.log"))
        out = tmp_path / "out"
        run = subprocess.run(
            [sys.executable, "-m", "cuetune.cli", "campaign", str(campaign_file), "--out",
             str(out), "--scheduler", address, "--timeout", "30"],
            env=_env(), capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        assert f"on {address} (1 worker)" in run.stdout
        table = pd.read_parquet(out / "assess")
        ref = serial.table[serial.table["wind_kt"] == 30.0].drop(columns="group")
        assert len(table) == N_FLIGHTS * N_MTS // 2
        assert_same_results(table, ref)
    finally:
        for p in reversed(procs):
            _stop(p)


# ---- the CLI: interrupt and rerun, bad input ---------------------------------------------------
def _flown(stdout: str) -> int:
    return int(stdout.split(" flights flown")[0].rsplit(" ", 1)[-1])


def test_cli_sigterm_keeps_finished_cases_and_rerun_completes(serial, campaign_file: Path,
                                                            tmp_path: Path) -> None:
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cuetune.cli", "campaign", str(campaign_file), "--out",
           str(out), "--serial"]
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "assess").glob("*.parquet")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)  # as a batch system stops a job (Ctrl-C: same handler)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    done_f = len(list((out / "flights").glob("*.parquet")))
    assert 1 <= done_f < N_FLIGHTS, "the interrupt came too late to test anything"
    assert _flown(stdout) == done_f
    # the rerun in this process (the same command; no signal needed)
    rerun = CliRunner().invoke(app, cmd[3:])
    assert rerun.exit_code == 0, rerun.output
    assert _flown(rerun.stdout) == N_FLIGHTS - done_f
    assert_same_results(pd.read_parquet(out / "assess"), serial.table.drop(columns="group"))


GOOD_GROUP = {"wind_kt": "wind_kt = [20]", "seeds": "seeds = [1]",
              "mts": 'mts = ["heliflight-r-baseline"]'}
#: a change to a good group -> what the one error line must say
BAD = {
    "unknown key": ({"wind_kt": "wnd_kt = [20]"},
                    "group[1].wnd_kt: unknown key 'wnd_kt' (did you mean 'wind_kt'?)"),
    "empty grid": ({"wind_kt": "wind_kt = []"},
                   "group[1].wind_kt: empty list, the grid has no flights"),
    "duplicate seeds": ({"seeds": "seeds = [1, 2, 1]"}, "group[1].seeds: duplicated seed 1"),
    "no seeds": ({"seeds": ""}, "group[1].seeds: missing; give seeds = [...] or seed_count"),
    "azimuth on hover": ({"az": "azimuth_deg = [0]"},
                         "group[1].azimuth_deg: the hover scenario has no azimuth_deg axis"),
    "unknown MTS": ({"mts": 'mts = ["no-such-mts"]'}, "unknown MTS preset 'no-such-mts'"),
    "unknown option": ({"opt": "options = { duraton_s = 5 }"},
                       "group[1].options.duraton_s: unknown key 'duraton_s'"),
    "wind out of range": ({"wind_kt": "wind_kt = [5]"},
                          "group[1].wind_kt: 5 is outside the supported range 10-50"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_campaign_files_get_one_line_and_write_nothing(case: str, tmp_path: Path) -> None:
    change, expected = BAD[case]
    group = {**GOOD_GROUP, **change}
    body = "\n".join(['name = "bad"', "[[group]]", 'scenario = "hover"', *group.values()])
    path = _write(tmp_path / "bad.toml", body + "\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["campaign", str(path), "--out", str(out), "--serial"])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: "), res.output
    assert expected in lines[0]
    assert not out.exists()


def test_deck_landing_azimuth_other_than_headwind_is_refused() -> None:
    with pytest.raises(CampaignError, match=r"azimuth_deg: 30 deg is not modelled by "
                                            r"deck-landing \(only 0"):
        parse_campaign({"group": [{"scenario": "deck-landing", "azimuth_deg": [0, 30],
                                   "seeds": [0], "mts": ["heliflight-r-baseline"]}]})


def test_unreachable_scheduler_is_one_line_and_writes_nothing(campaign_file: Path,
                                                              tmp_path: Path) -> None:
    out = tmp_path / "out"
    t0 = time.monotonic()
    res = CliRunner().invoke(app, ["campaign", str(campaign_file), "--out", str(out),
                                   "--scheduler", "tcp://127.0.0.1:1", "--timeout", "2"])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(
        "error: --scheduler tcp://127.0.0.1:1: no Dask scheduler answered within 2 s"), lines
    assert time.monotonic() - t0 < 60  # bounded: the timeout was honoured, not a hang
    assert not out.exists()


# ---- hashes: a case is a function of its inputs ------------------------------------------------
def test_case_hashes_follow_the_inputs() -> None:
    base = FlightCase.make("hover", seed=1, wind_kt=20, duration_s=10)
    same = FlightCase.make("hover", seed=1, wind_kt=20.0, duration_s=10.0, severity=3)
    assert base.hash == same.hash  # defaults filled in: stated or not, the same flight
    others = [FlightCase.make("hover", seed=2, wind_kt=20, duration_s=10),
              FlightCase.make("hover", seed=1, wind_kt=21, duration_s=10),
              FlightCase.make("hover", seed=1, wind_kt=20, duration_s=11),
              FlightCase.make("hover", seed=1, wind_kt=20, duration_s=10, severity=4),
              FlightCase.make("deck-landing", seed=1, wind_kt=20)]
    assert len({base.hash, *(c.hash for c in others)}) == 1 + len(others)
    deck = FlightCase.make("deck-landing", seed=1, wind_kt=20)
    assert (deck.azimuth_deg, deck.sea_state) == (0.0, 4)
    assert deck.options["ship"] == "carrier"
    with pytest.raises(CampaignError, match="has no sea_state axis"):
        FlightCase.make("hover", seed=1, sea_state=4)


# ---- [group.optimise] --------------------------------------------------------------------------
def test_group_optimise_tunes_once_and_assesses_the_tuned_mts(tmp_path: Path,
                                                             monkeypatch) -> None:
    """The tuned MTS is cuetune.optimise's on the group's flights; a rerun reuses it."""
    from cuetune import optimise as optimise_mod
    from cuetune.campaign import execute as execute_mod

    path = _write(tmp_path / "opt.toml", CAMPAIGN.replace("wind_kt = [15, 30]",
                                                          "wind_kt = [20]")
                  + "[group.optimise]\nbudget = 40\nseed = 1\nmargin = 0.1\n")
    out = tmp_path / "out"
    res = run_campaign(load_campaign(path), out, scheduler="serial")
    assert res.complete and set(res.optimised) == {"hov"}
    opt = res.optimised["hov"]
    assert opt["mts"] == "hov-optimised" and not opt["reused"] and opt["evaluations"] <= 40
    tuned = res.table[res.table["mts"] == "hov-optimised"]
    assert len(tuned) == 2 and len(res.table) == 2 * (N_MTS + 1)
    # the same search run directly on the stored records finds the same MTS
    recs = [load_record(out / "flights" / f"{h}.parquet")
            for h in res.table[res.table["mts"] == "hov-optimised"]["flight_hash"]]
    direct = optimise_mod.optimise(recs, budget=40, seed=1, margin=0.1).best
    stored = load_mts(out / opt["file"])
    np.testing.assert_allclose(stored.tuned_vector(), direct.tuned_vector(), rtol=1e-12)
    for row, rec in zip(tuned.itertuples(), recs, strict=True):
        assert row.vmpe == pytest.approx(assess(rec, stored, signals=False).vmpe, rel=1e-12)
        assert row.within_limits

    def must_not_run(*_a, **_k):
        raise AssertionError("re-optimised")

    monkeypatch.setattr(execute_mod, "optimise_task", must_not_run)
    again = run_campaign(load_campaign(path), out, scheduler="serial")
    assert again.optimised["hov"]["reused"] and (again.flown, again.assessed) == (0, 0)
    assert again.reused_assessments == 2 * (N_MTS + 1)


def test_example_campaign_plans_the_cases_it_says() -> None:
    """examples/campaign.toml: 15 deck landings and 6 hovers, 36 assessments before tuning."""
    from cuetune.campaign import plan_campaign

    spec = load_campaign(Path(__file__).resolve().parents[1] / "examples" / "campaign.toml")
    plan = plan_campaign(spec)
    scen = [c.scenario for c in plan.flights.values()]
    assert (scen.count("deck-landing"), scen.count("hover")) == (15, 6)
    assert len(plan.assessments) == 15 * 2 + 6
    assert spec.groups[0].optimise is not None and spec.groups[0].optimise.budget == 400


def test_a_drive_whose_predictor_file_changes_hashes_anew(tmp_path) -> None:
    """An MPC's ``settings.predictor`` names a file: the same path with other contents is a
    changed drive (its cases must be assessed again), the same contents the same drive."""
    import numpy as np

    from cuetune.campaign.cases import mts_hash
    from cuetune.mda import load_drive
    from cuetune.mda.mpc_predict import Predictor, save_predictor

    def drive_with(coef: np.ndarray):
        save_predictor(Predictor((0.2, 1.0), 0.01, coef), tmp_path / "p.csv")
        (tmp_path / "mpc.toml").write_text(
            'family = "mpc"\n[settings]\nprediction = "fitted"\npredictor = "p.csv"\n')
        return mts_hash(load_drive(tmp_path / "mpc.toml"))

    first = drive_with(np.ones((11, 6, 3)))
    assert drive_with(np.ones((11, 6, 3))) == first
    assert drive_with(np.full((11, 6, 3), 0.5)) != first
