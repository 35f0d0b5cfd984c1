"""Issue 12, the command-line half: what a new user ran into.

The README's study example run verbatim, limit margins and "near the limit" flags, the budget
that bounds every evaluation, Ctrl-C that keeps the best MTS, file modes under the umask, units
in ``--help``, messages that name the typo, and output that stays readable through a pipe.
"""

from __future__ import annotations

import dataclasses
import io
import os
import re
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import typer
from physics_util import PLATFORM, multisine_record
from rich.console import Console
from typer.testing import CliRunner

import cuetune
from cuetune import kernel as K
from cuetune.assess import assess
from cuetune.cli import app, print_assessment
from cuetune.errors import CuetuneError, TuningError
from cuetune.metrics import DOFS, KINDS, NEAR_LIMIT_PERCENT, limits_near
from cuetune.optimise import DEFAULT_MARGIN, ladder, optimise
from cuetune.platform import DofLimits
from cuetune.records import FlightRecord
from cuetune.study import load_study
from cuetune.tuning import load_mts

ROOT = Path(__file__).parents[1]
BASE = load_mts("heliflight-r-baseline")
runner = CliRunner()


def multisine(duration_s: float = 10.0, seed: int = 0, scale: float = 1.0,
              dt: float = 0.01) -> FlightRecord:
    """:func:`physics_util.multisine_record`, named ``multisine-SEED``."""
    return multisine_record(duration_s, seed, scale, dt, name=f"multisine-{seed}")


def multisine_csv(path: Path, duration_s: float = 10.0, seed: int = 0) -> Path:
    rec = multisine(duration_s, seed)
    cols = {"t": rec.t}
    for i, a in enumerate("xyz"):
        cols[f"f{a}"] = rec.f_cg[:, i]
    for i, a in enumerate("pqr"):
        cols[a] = rec.omega[:, i]
        cols[f"{a}dot"] = rec.omega_dot[:, i]
    pd.DataFrame(cols).to_csv(path, index=False)
    return path


# ----------------------------------------------------------------------------------------------
# 1. the README's study example, verbatim
def _readme_study_toml() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    # the example writes the study file with a heredoc (tests/test_readme_examples.py runs it)
    blocks = re.findall(r"<<'EOF'\n(.*?)^EOF$", text, flags=re.S | re.M)
    study = [b for b in blocks if "[[record]]" in b and "[[mts]]" in b]
    assert len(study) == 1, "the README has one study-file example"
    # its optional ratings line, switched on: the ratings belong to the study
    return re.sub(r"^#\s*(ratings\s*=)", r"\1", study[0], flags=re.M)


def test_readme_study_example_loads_verbatim(tmp_path: Path) -> None:
    toml = _readme_study_toml()
    (tmp_path / "study.toml").write_text(toml, encoding="utf-8")
    # build the files it names
    paths = re.findall(r'^(?:path|source|ratings)\s*=\s*"([^"]+)"', toml, flags=re.M)
    for p in paths:
        target = tmp_path / p
        if p.endswith(".parquet"):
            target.parent.mkdir(parents=True, exist_ok=True)
            multisine(5.0).save(target)
        elif p.endswith(".toml"):
            target.parent.mkdir(parents=True, exist_ok=True)
            BASE.with_tuned({"roll.k": 0.5}, name="optimised").save(target)
    conditions = re.findall(r'^\[\[record\]\]\n(?:.*\n)*?label\s*=\s*"([^"]+)"', toml,
                            flags=re.M)
    mts_labels = re.findall(r'^\[\[mts\]\]\n(?:.*\n)*?label\s*=\s*"([^"]+)"', toml, flags=re.M)
    assert any(p.endswith(".csv") for p in paths), "the example shows a ratings file"
    ratings = [p for p in paths if p.endswith(".csv")][0]
    # a ratings file for the whole study: one rating per condition and MTS
    rows = [f"{c},{m},{3 + i},HMFR" for c in conditions for i, m in enumerate(mts_labels)]
    (tmp_path / ratings).write_text("condition,mts,rating,scale\n" + "\n".join(rows) + "\n")
    spec = load_study(tmp_path / "study.toml")
    assert spec.record_labels == conditions and len(conditions) >= 1
    assert spec.mts_labels == mts_labels == ["Benign", "Optimised"]
    # the ratings belong to the study (every MTS), not to the last [[mts]] table
    assert spec.ratings is not None
    assert sorted(set(spec.ratings["mts"])) == sorted(mts_labels)
    assert list(spec.ratings["rating"]) == [3.0, 4.0] * len(conditions)


# ----------------------------------------------------------------------------------------------
# 2. margins and "near the limit"
def _tight_heave(limit_m: float):
    env = dataclasses.replace(PLATFORM.envelope, heave=DofLimits(
        displacement=(-limit_m, limit_m), velocity=PLATFORM.envelope.heave.velocity,
        acceleration=PLATFORM.envelope.heave.acceleration))
    return dataclasses.replace(PLATFORM, name="tight-heave", envelope=env)


def test_default_margin_keeps_five_percent_of_every_limit() -> None:
    assert DEFAULT_MARGIN == 0.05
    rec = multisine(10.0, scale=2.0)
    plat = _tight_heave(0.1)
    start = BASE.linear().with_tuned({"heave.k": 0.05})
    res = optimise([rec], start, plat, budget=200, seed=0, free="heave.k")
    use = res.after[0].summary["env_use"][2, 0]  # heave displacement: the active limit
    assert 0.92 <= use <= 0.95
    # the ladder (without and with a given optimum) keeps the same default
    _, table, _ = ladder([rec], start, plat, rungs=3, budget=200, seed=0, free="heave.k")
    assert table["worst_limit_use_percent"].max() <= 95.0 + 1e-9
    assert table["worst_limit_use_percent"].max() >= 92.0
    hot = start.with_tuned({"heave.k": 0.05 * 0.97 / max(
        assess(rec, start, plat, signals=False).summary["env_use"][2, 0], 1e-9)})
    with pytest.raises(CuetuneError, match="more than the 95 % allowed"):
        ladder([rec], start, plat, rungs=3, optimum=hot, free="heave.k")


def test_cli_margin_default_is_five_percent() -> None:
    for cmd in ("optimise", "ladder"):
        res = runner.invoke(app, [cmd, "--help"])
        assert res.exit_code == 0
        assert re.search(r"--margin <float>.*?\[default: 0\.05\]", res.output, re.S), res.output


def _platform_with_use(rec: FlightRecord, target: float):
    """The Heliflight-R with the limits of the record's most used envelope DOF/kind scaled so
    that its use becomes ``target`` (envelope use is the peak over the limit: exactly linear)."""
    s = assess(rec, BASE, PLATFORM, signals=False).summary
    env = s["env_use"]
    d, k = np.unravel_index(int(np.argmax(env)), env.shape)
    scale = env[d, k] / target
    lim = getattr(PLATFORM.envelope, DOFS[d])
    kind = KINDS[k]
    lo, hi = getattr(lim, kind)
    new = dataclasses.replace(lim, **{kind: (lo * scale, hi * scale)})
    plat = dataclasses.replace(PLATFORM, name="scaled",
                               envelope=dataclasses.replace(PLATFORM.envelope,
                                                            **{DOFS[d]: new}))
    return plat, f"{DOFS[d]} {KINDS[k]}", float(np.max(s["leg_use"]))


def _printed(result) -> str:
    buf = io.StringIO()
    print_assessment(result, Console(file=buf, width=200, color_system=None))
    return buf.getvalue()


def test_assess_output_flags_use_near_and_over_the_limit() -> None:
    assert NEAR_LIMIT_PERCENT == 90.0
    rec = multisine(8.0)
    plat, what, stroke = _platform_with_use(rec, 0.95)
    assert stroke < 0.9  # the scaled envelope limit is the only one near
    res = assess(rec, BASE, plat, signals=False)
    assert res.within_limits
    near = limits_near(res.summary["env_use"], res.summary["leg_use"])
    assert [n for n, _ in near] == [what]
    assert near[0][1] == pytest.approx(95.0, abs=1e-6)
    text = _printed(res)
    assert f"inside all limits (near the limit: {what} 95.0 %)" in text
    assert "95.0 near" in text
    # below the threshold: no flag
    plat, what, _ = _platform_with_use(rec, 0.85)
    text = _printed(assess(rec, BASE, plat, signals=False))
    assert "near the limit" not in text and " near" not in text.split("near =")[0]
    # beyond the limit: red, "over", and no "inside"
    plat, what, _ = _platform_with_use(rec, 1.05)
    text = _printed(assess(rec, BASE, plat, signals=False))
    assert "105.0 over" in text and "LIMITS EXCEEDED" in text and "inside all" not in text


def test_headline_flags_mts_near_and_beyond_the_limits(monkeypatch) -> None:
    from cuetune.cli import study as cli

    rows = []
    for mts, use, stroke, inside in (("calm", 50.0, 40.0, True), ("keen", 60.0, 93.0, True),
                                     ("wild", 101.0, 80.0, False)):
        for cond in ("25 kt", "35 kt"):
            rows.append({"condition": cond, "mts": mts, "vmpe_nrmse_percent": 5.0,
                         "envelope_surge_displacement_use_percent": use - (cond == "25 kt"),
                         "envelope_roll_velocity_use_percent": 10.0,
                         "max_stroke_use_percent": stroke, "within_limits": inside})
    metrics = pd.DataFrame(rows)
    vmpe = metrics.pivot(index="mts", columns="condition", values="vmpe_nrmse_percent")
    buf = io.StringIO()
    monkeypatch.setattr(cli, "console", Console(file=buf, width=200, color_system=None))
    cli._print_headline(vmpe, vmpe, metrics)
    lines = {ln.split()[1]: ln for ln in buf.getvalue().splitlines() if ln[:1] in "│|"
             and len(ln.split()) > 1 and ln.split()[1] in ("calm", "keen", "wild")}
    assert lines["calm"].rstrip(" │").endswith("yes")
    assert "yes, near (93.0 %)" in lines["keen"]
    assert "NO" in lines["wild"]


def test_an_interrupted_batch_leaves_no_pool_thread_busy(monkeypatch) -> None:
    """Ctrl-C while the main thread waits for the kernel's threads: the blocks not started are
    dropped, the running ones finish before KeyboardInterrupt goes on (nothing runs at exit)."""
    from concurrent.futures import Future

    from cuetune.assess import prepare_record

    prep = prepare_record(multisine(2.0), PLATFORM)
    params = np.tile(BASE.to_params(), (8 * K.LANES, 1))
    K.evaluate_batch(params[:1], prep)  # compiled before the test
    monkeypatch.setattr(K, "THREADS", 4)
    jobs_seen: list[list[Future]] = []
    real_wait = K.wait

    def spy_wait(jobs, *a, **kw):
        jobs_seen.append(list(jobs))
        return real_wait(jobs, *a, **kw)

    real_result = Future.result
    calls = {"n": 0}

    def interrupted_result(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 1:
            raise KeyboardInterrupt
        return real_result(self, *a, **kw)

    monkeypatch.setattr(K, "wait", spy_wait)
    monkeypatch.setattr(Future, "result", interrupted_result)
    with pytest.raises(KeyboardInterrupt):
        K.evaluate_batch(params, prep)
    assert len(jobs_seen) == 1 and len(jobs_seen[0]) == 4
    assert all(j.done() for j in jobs_seen[0])


# ----------------------------------------------------------------------------------------------
# 3. the budget bounds every evaluation
@pytest.mark.parametrize("method", ["de", "cmaes"])
def test_budget_is_never_exceeded_and_nearly_used(method: str, monkeypatch) -> None:
    rec = multisine(6.0, seed=3)
    rows = []
    real, real_records = K.evaluate_batch, K.evaluate_records

    def counting(params, prep, *a, **kw):  # an independent count: rows through the kernel
        rows.append(len(np.atleast_2d(params)))
        return real(params, prep, *a, **kw)

    def counting_records(params, preps, *a, **kw):  # the same MTSs on every record at once
        rows.append(len(np.atleast_2d(params)))
        return real_records(params, preps, *a, **kw)

    monkeypatch.setattr(K, "evaluate_batch", counting)
    monkeypatch.setattr(K, "evaluate_records", counting_records)
    for budget in (1, 40, 100, 333, 1000, 2500):
        rows.clear()
        seen: list[tuple[int, int]] = []
        res = optimise([rec], BASE, PLATFORM, method=method, budget=budget, seed=0,
                       progress=lambda d, t, f, ok, seen=seen: seen.append((d, t)))
        # the before/after assessments are one row each per record, after the search
        searched = sum(rows) - 2
        assert searched == res.evaluations <= budget
        if budget >= 100:
            assert res.evaluations >= 0.9 * budget, (budget, res.evaluations)
        assert all(t == budget and d <= t for d, t in seen)
        assert seen[-1][0] == res.evaluations == res.history["evaluations"].iloc[-1]


def test_a_feasible_start_with_an_absurd_objective_is_not_called_infeasible() -> None:
    # heave never moves: its NRMSE would be normalised by a range of round-off (VMPE ~1e13 %
    # before issue 20); the axis is now left out of the mean (metrics.excluded_axes)
    rec = multisine(4.0)
    rec = dataclasses.replace(rec, f_cg=np.column_stack([rec.f_cg[:, :2],
                                                         np.full(rec.n, rec.f_cg[0, 2])]))
    start = assess(rec, BASE, PLATFORM, signals=False)
    assert start.within_limits and list(start.axes_excluded) == ["heave"]
    assert start.vmpe_nrmse_percent < 100.0
    res = optimise([rec], BASE, PLATFORM, budget=60, seed=0)  # no "no MTS within the limits"
    assert res.after[0].within_limits


def test_cli_progress_and_closing_line_stay_within_budget(tmp_path: Path) -> None:
    rec = multisine_csv(tmp_path / "rec.csv", 6.0)
    res = runner.invoke(app, ["optimise", str(rec), "--budget", "150"])
    assert res.exit_code == 0, res.output
    m = re.search(r"^(\d+) evaluations in [0-9.]+ s", res.output, re.M)
    assert m and 0.9 * 150 <= int(m.group(1)) <= 150
    bar = re.findall(r"(\d+)/(\d+)", res.output.split("Before")[0])
    assert bar and all(int(a) <= int(b) == 150 for a, b in bar)


# ----------------------------------------------------------------------------------------------
# 4. Ctrl-C keeps the best MTS
def _cuetune(args: list[str], **kw) -> subprocess.Popen:
    code = "import sys; from cuetune.cli import main; sys.argv[0] = 'cuetune'; main()"
    return subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _interrupt_when_searching(proc: subprocess.Popen, after_s: float = 1.0,
                              sig: int = signal.SIGINT, started_by: str = "searching:"
                              ) -> tuple[str, str]:
    """Send ``sig`` once the command says it is searching (a stderr line starting with
    ``started_by``); return its stdout and stderr."""
    out: list[str] = []
    err: list[str] = []
    started = threading.Event()

    def read(stream, lines: list[str], flag: bool) -> None:
        for line in stream:
            lines.append(line)
            if flag and line.startswith(started_by):
                started.set()

    readers = [threading.Thread(target=read, args=(proc.stdout, out, False), daemon=True),
               threading.Thread(target=read, args=(proc.stderr, err, True), daemon=True)]
    for r in readers:
        r.start()
    try:
        assert started.wait(180), "the search did not start: " + "".join(err)
        time.sleep(after_s)  # let it search a little (no time is asserted)
        proc.send_signal(sig)
        proc.wait(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    for r in readers:
        r.join(10)
    return "".join(out), "".join(err)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_during_optimise_writes_the_best_so_far(tmp_path: Path, sig: int) -> None:
    rec = multisine_csv(tmp_path / "rec.csv", 20.0, seed=4)
    best, hist = tmp_path / "best.toml", tmp_path / "history.csv"
    proc = _cuetune(["optimise", str(rec), "--budget", "100000000", "--out", str(best),
                     "--history", str(hist)])
    out, err = _interrupt_when_searching(proc, sig=sig)
    assert proc.returncode == 130, (out, err)
    assert "Exception ignored" not in err and "Traceback" not in err, err
    said = [ln for ln in err.splitlines() if ln.startswith("interrupted")]
    assert len(said) == 1 and str(best) in said[0] and str(hist) in said[0], err
    n = int(re.search(r"interrupted after (\d+) evaluations", said[0]).group(1))
    mts = load_mts(best)  # a loadable MTS, within every limit with the default margin
    a = assess(multisine(20.0, seed=4), mts, PLATFORM, signals=False)
    assert a.within_limits
    assert float(np.max(a.summary["env_use"])) <= 0.95 + 1e-9
    assert float(np.max(a.summary["leg_use"])) <= 0.95 + 1e-9
    h = pd.read_csv(hist)
    assert len(h) >= 1 and h["evaluations"].iloc[-1] == n
    vmpe = float(re.search(r"\(vmpe ([0-9.eE+-]+)\)", said[0]).group(1))
    assert a.vmpe_nrmse_percent == pytest.approx(vmpe, rel=1e-3)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_during_ladder_builds_it_on_the_best_so_far(tmp_path: Path, sig: int) -> None:
    rec = multisine_csv(tmp_path / "rec.csv", 20.0, seed=5)
    out_dir = tmp_path / "ladder"
    proc = _cuetune(["ladder", str(rec), "--out-dir", str(out_dir), "--budget", "100000000"])
    out, err = _interrupt_when_searching(proc, sig=sig)
    assert proc.returncode == 130, (out, err)
    assert "Exception ignored" not in err and "Traceback" not in err, err
    said = [ln for ln in err.splitlines() if ln.startswith("interrupted")]
    assert len(said) == 1 and str(out_dir) in said[0], err
    names = ["benign", "intermediate", "responsive", "optimised"]
    for nm in names:
        m = load_mts(out_dir / f"{nm}.toml")
        assert assess(multisine(20.0, seed=5), m, PLATFORM, signals=False).within_limits


# ----------------------------------------------------------------------------------------------
# 5. file modes follow the umask
@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_written_files_respect_the_umask(tmp_path: Path, umask: int) -> None:
    rec_csv = multisine_csv(tmp_path / "rec.csv", 4.0)
    old = os.umask(umask)
    try:
        want = 0o666 & ~umask
        res = runner.invoke(app, ["assess", str(rec_csv), "--json", str(tmp_path / "m.json"),
                                  "--signals", str(tmp_path / "s.parquet")])
        assert res.exit_code == 0, res.output
        res = runner.invoke(app, ["assess", str(rec_csv), "--signals", str(tmp_path / "s.csv")])
        assert res.exit_code == 0, res.output
        res = runner.invoke(app, ["optimise", str(rec_csv), "--budget", "40", "--out",
                                  str(tmp_path / "best.toml"), "--history",
                                  str(tmp_path / "h.csv")])
        assert res.exit_code == 0, res.output
        BASE.save(tmp_path / "mts.toml")
        for name in ("m.json", "s.parquet", "s.csv", "best.toml", "h.csv", "mts.toml"):
            mode = stat.S_IMODE((tmp_path / name).stat().st_mode)
            assert mode == want, (name, oct(mode), oct(want))
        # a file that exists keeps its own mode, as with a plain write
        (tmp_path / "mts.toml").chmod(0o640)
        BASE.save(tmp_path / "mts.toml")
        assert stat.S_IMODE((tmp_path / "mts.toml").stat().st_mode) == 0o640
    finally:
        os.umask(old)
    assert not list(tmp_path.glob(".*.part")), "no temporary file is left behind"


def test_umask_is_read_with_and_without_proc(monkeypatch) -> None:
    from cuetune import fileio

    old = os.umask(0o027)
    try:
        assert fileio._umask() == 0o027

        def no_proc(*_a, **_k):
            raise OSError("no /proc")

        monkeypatch.setattr(fileio, "open", no_proc, raising=False)
        assert fileio._umask() == 0o027
        assert os.umask(0o027) == 0o027  # and the fallback put the mask back
    finally:
        os.umask(old)


# ----------------------------------------------------------------------------------------------
# 6. --help shows the units, --version
def _commands(group, path=()):
    for name, cmd in group.commands.items():
        if hasattr(cmd, "commands"):
            yield from _commands(cmd, (*path, name))
        else:
            yield (*path, name), cmd


def test_help_of_every_command_keeps_the_units_in_brackets() -> None:
    group = typer.main.get_command(app)
    checked = 0
    for path, cmd in _commands(group):
        res = runner.invoke(app, [*path, "--help"], env={"COLUMNS": "100"})
        assert res.exit_code == 0, (path, res.output)
        flat = " ".join(res.output.split())
        texts = [(p.name, getattr(p, "help", None) or "") for p in cmd.params]
        for name, text in [("(command)", cmd.help or ""), *texts]:
            for unit in re.findall(r"\[[^\]]+\]", text):
                assert unit in flat, (path, name, unit)
                checked += 1
        assert "<bool>" not in res.output, path
        assert re.search(r"--help\s+Show this message", res.output), path
    assert checked >= 5
    hover = " ".join(runner.invoke(app, ["scenario", "hover", "--help"]).output.split())
    assert "Recorded hover time [s]" in hover and "Mean headwind [kt]" in hover
    deck = runner.invoke(app, ["scenario", "deck-landing", "--help"]).output
    assert "[kt]" in deck
    for cmd in ("sinacori", "omct"):
        out = runner.invoke(app, [cmd, "--help"]).output
        assert re.search(r"--json <path>", out), out


def test_version() -> None:
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0
    assert res.output.strip() == f"cuetune {cuetune.__version__}"


# ----------------------------------------------------------------------------------------------
# 10. messages that name the mistake
def _mts_text(edit: tuple[str, str]) -> str:
    return BASE.to_toml().replace(*edit, 1)


@pytest.mark.parametrize(("edit", "names"), [
    (("surge = { k", "serge = { k"),
     ("translational.serge", "unknown key 'serge'", "did you mean 'surge'", "surge, sway, heave")),
    (("wn =", "wm ="), ("translational.surge.wm", "unknown key 'wm'", "did you mean 'wn'",
                        "allowed: k, wn, zeta, wb")),
])
def test_typo_in_an_mts_names_the_unknown_key(tmp_path: Path, edit, names) -> None:
    path = tmp_path / "typo.toml"
    path.write_text(_mts_text(edit))
    assert path.read_text() != BASE.to_toml()
    with pytest.raises(TuningError) as info:
        load_mts(path)
    msg = str(info.value)
    assert "missing" not in msg
    for n in names:
        assert n in msg, msg
    rec = multisine_csv(tmp_path / "rec.csv", 2.0)
    res = runner.invoke(app, ["assess", str(rec), "--mts", str(path)])
    assert res.exit_code == 2 and names[1] in res.output


def test_study_of_a_folder_says_it_is_a_folder(tmp_path: Path) -> None:
    res = runner.invoke(app, ["study", str(tmp_path), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "is a folder" in res.output and "not found" not in res.output


def test_unknown_start_mts_fails_before_any_progress_bar(tmp_path: Path) -> None:
    rec = multisine_csv(tmp_path / "rec.csv", 2.0)
    for cmd in (["optimise", str(rec)], ["ladder", str(rec), "--out-dir", str(tmp_path / "l")]):
        # the MTS to start from is --mts; --start (a time) says so
        for opt, msg in (("--mts", "unknown MTS preset 'baseline'"),
                         ("--start", "the MTS to start from is given with --mts")):
            res = runner.invoke(app, [*cmd, opt, "baseline", "--budget", "50"])
            assert res.exit_code == 2
            assert msg in res.output
            assert "record(s)" not in res.output and "searching" not in res.output
            assert not re.search(r"\d+/\d+", res.output)


def test_piped_output_shows_whole_paths(tmp_path: Path) -> None:
    rec = multisine_csv(tmp_path / "rec.csv", 6.0)
    deep = tmp_path / ("a-rather-long-folder-name-" * 4).rstrip("-") / "ladder-rungs"
    optimum = BASE.with_tuned({"roll.k": 0.3, "pitch.k": 0.3}, name="gentle")
    optimum.save(tmp_path / "gentle.toml")
    res = runner.invoke(app, ["ladder", str(rec), "--out-dir", str(deep), "--optimum",
                              str(tmp_path / "gentle.toml")], env={"COLUMNS": "80"})
    assert res.exit_code == 0, res.output
    assert len(str(deep)) > 80
    assert "…" not in res.output
    for nm in ("benign", "intermediate", "responsive", "optimised"):
        path = deep / f"{nm}.toml"
        assert path.is_file()
        assert any(str(path) in line for line in res.output.splitlines()), res.output
    # the same through a real pipe
    proc = _cuetune(["ladder", str(rec), "--out-dir", str(deep), "--optimum",
                     str(tmp_path / "gentle.toml")], env={**os.environ, "COLUMNS": "80"})
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    assert "…" not in out and str(deep / "optimised.toml") in out


def test_sigterm_during_bound_is_an_interruption_not_a_kill(tmp_path: Path) -> None:
    """Outside a search, SIGTERM takes Ctrl-C's path too: "interrupted", exit 130."""
    rec = multisine_csv(tmp_path / "rec.csv", 60.0, seed=6)
    js = tmp_path / "bound.json"
    proc = _cuetune(["bound", str(rec), "--json", str(js)])
    # the record loaded (its note printed): the bound itself takes far longer than a second
    out, err = _interrupt_when_searching(proc, sig=signal.SIGTERM, started_by="note:")
    assert proc.returncode == 130, (out, err)
    assert "interrupted" in err and "Traceback" not in err, err
    assert not js.exists()
