"""``cuetune study`` and ``demo``: the study report, and the main job on the embedded default."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from ..cli_options import RecordOptions, record_options
from ..errors import CuetuneError
from ._common import (
    _axes,
    _CountBar,
    _guard,
    _inside,
    _note,
    _SearchBar,
    app,
    console,
)


@app.command()
@_guard
@record_options
def study(
    study_file: Annotated[Path | None, typer.Argument(help="Study TOML (or use --record/--mts)")]
        = None,
    record: Annotated[list[str] | None, typer.Option(
        help="Record file, optionally LABEL=path (repeatable)")] = None,
    mts: Annotated[list[str] | None, typer.Option(
        help="MTS or motion drive of any family (preset or TOML), optionally LABEL=source "
             "(repeatable)")] = None,
    platform: Annotated[str, typer.Option(help="Platform preset or TOML")] = "heliflight-r",
    out: Annotated[Path, typer.Option(help="Output folder (report.html, figures, metrics)")] =
        Path("study-out"),
    ratings: Annotated[Path | None, typer.Option(
        help="Pilot ratings CSV: condition,mts,rating,scale")] = None,
    axes: Annotated[str | None, typer.Option(
        help="Comma-separated axes, or dominant (the records' dominant_axes); default all")]
        = None,
    bound: Annotated[bool, typer.Option(
        "--bound", help="Add each record's achievable optimum and certified lower bound of "
                        "the VMPE (cuetune bound) to the VMPE figure")] = False,
    *,
    ropts: RecordOptions,
) -> None:
    """Assess every MTS on every record and write one self-contained HTML report.

    An MTS may be a motion drive of any family (optimal, adaptive, mpc: a family file or
    preset); its OMCT and Sinacori points are then simulated (docs/mda.md).

    The record options apply to every record; a study file's [[record]] tables may set the
    same keys per record (columns, units, rate_hz, start_s, end_s, fmt, source, check,
    omega_dot, pilot_offset_m, aircraft), which win over the options.
    """
    from ..report.folder import run_study_cli

    with console.status("assessing the study and writing the report..."):
        result = run_study_cli(study_file, record or [], mts or [], platform, out, ratings,
                               _axes(axes), command_line=" ".join(["cuetune", *sys.argv[1:]]),
                               record_options=ropts, warn=_note, bound=bound)
    report = out / "report.html"
    _print_headline(result.vmpe_table(), result.correlation_table(), result.metrics)
    if result.vmpe_kind != "nrmse":
        from ..metrics import VMPE_KINDS

        _, unit, eqn = VMPE_KINDS[result.vmpe_kind]
        console.print(escape(f"VMPE over {', '.join(result.axes)} (one channel): mean RMSE "
                             f"({eqn}) in {unit} per MTS and condition"),
                      highlight=False)
        console.print(escape(result.pivot("vmpe").round(4).to_string()), highlight=False)
    console.print(f"report: {escape(str(report))}", highlight=False)


def _print_headline(vmpe: Any, rho: Any, metrics: Any) -> None:
    inside = metrics.groupby("mts")["within_limits"].all()
    use_cols = [c for c in metrics.columns
                if (c.startswith("envelope_") and c.endswith("_use_percent"))
                or c == "max_stroke_use_percent"]
    worst = metrics.groupby("mts")[use_cols].max().max(axis=1)
    for title, tab, fmt in (("VMPE_NRMSE [%] (Eqn 14)", vmpe, "{:.2f}"),
                            ("mean correlation ρ [-]", rho, "{:.3f}")):
        t = Table(title=escape(f"{title} per MTS and condition"), title_justify="left")
        t.add_column("MTS")
        for c in tab.columns:
            t.add_column(escape(str(c)), justify="right")
        t.add_column("mean", justify="right")
        t.add_column("inside limits")
        for m in tab.index:
            t.add_row(escape(str(m)), *(fmt.format(tab.loc[m, c]) for c in tab.columns),
                      fmt.format(tab.loc[m].mean()),
                      _inside(bool(inside.loc[m]), float(worst.loc[m])))
        console.print(t)


@app.command()
@_guard
def demo(
    out_dir: Annotated[Path, typer.Option(help="Folder for the demo's outputs")] =
        Path("demo-out"),
    seed: Annotated[int, typer.Option(help="Turbulence and optimiser seed")] = 0,
    budget: Annotated[int | None, typer.Option(
        help="MTS evaluations of the optimisation (default: the demo's)")] = None,
    phase: Annotated[str, typer.Option(
        help="2: deck landing (Phase II); 1: land-based ADS-33 tasks, dominant-axis ladders "
        "(Phase I); all: both")] = "2",
    ratings: Annotated[Path | None, typer.Option(
        help="Phase I OMFR ratings CSV: condition (task),mts (rung),rating,scale")] = None,
    workers: Annotated[int | None, typer.Option(
        help="Worker processes of the local Dask cluster that flies the flights (default: "
        "the cores)")] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="Fly on a running Dask scheduler instead (tcp://HOST:PORT)")] = None,
) -> None:
    """The main job: deck landings tuned on training flights, validated on held-out ones."""
    from ..demo import DEMO_BUDGET, run_demo

    if phase not in ("1", "2", "all"):
        raise CuetuneError(f"--phase {phase!r}: choose 1, 2 or all")
    if phase == "1":
        _demo_phase1(out_dir, seed, ratings, None)
        return
    if ratings is not None and phase == "2":
        raise CuetuneError("--ratings are Phase I's OMFR: give --phase 1 or all")

    bar = _SearchBar("optimising over the training flights", hint=False)
    fly = _CountBar("flying", transient=True)

    def say(msg: str) -> None:
        bar.close()
        fly.close()
        console.print(f"- {msg}", highlight=False)

    try:
        res = run_demo(out_dir, seed=seed, budget=budget or DEMO_BUDGET, say=say,
                       progress=bar.update, workers=workers, scheduler=scheduler,
                       fly_progress=fly.update)
    finally:
        bar.close()
        fly.close()
    _print_validation_headline(res)
    console.print(f"records: {escape(str(res.record_paths[0].parent.parent))} (train/, "
                  f"calibration/, validation/); MTS files: {escape(str(res.mts_paths[0].parent))}",
                  highlight=False)
    console.print(f"report: [bold]{escape(str(res.report))}[/]", highlight=False)
    if phase == "all":
        import os

        from ..phase1 import section_html
        from ..report.html import append_section

        p1 = _demo_phase1(out_dir, seed, ratings,
                          Path(os.path.relpath(res.report, out_dir / "phase1")).as_posix())
        append_section(res.report, section_html(p1.tasks, p1.figures), "phase1",
                       "Phase I: land-based tasks, dominant-axis ladders")
        console.print(f"both phases in one report: [bold]{escape(str(res.report))}[/]",
                      highlight=False)


def _print_validation_headline(res: Any) -> None:
    """The demo's table: validation VMPE and correlation per MTS and wind, flights inside."""
    head = res.headline()
    n_train, n_cal = len(res.training), len(res.calibration_records)
    t = Table(title=escape(f"VMPE_NRMSE [%] (Eqn 14) on the validation flights (mean per wind; "
                           f"tuned on {n_train} training flights, calibrated on {n_cal})"),
              title_justify="left")
    t.add_column("MTS")
    for c in head.columns:
        t.add_column(escape(str(c)), justify="right")
    for m, row in head.iterrows():
        cells = [("—" if v != v else f"{v:.2f}") if isinstance(v, float) else str(v)
                 for v in row]
        n_in, n_all = (int(x) for x in str(row["inside limits"]).split("/"))
        colour = "green" if n_in >= 0.95 * n_all else "red"
        cells[-1] = f"[{colour}]{cells[-1]}[/]"
        t.add_row(escape(str(m)), *cells)
    console.print(t)
    rho = res.correlation()
    t = Table(title="mean correlation ρ [-] on the validation flights", title_justify="left")
    t.add_column("MTS")
    for c in rho.columns:
        t.add_column(escape(str(c)), justify="right")
    for m, row in rho.iterrows():
        t.add_row(escape(str(m)), *(f"{v:.3f}" for v in row))
    console.print(t)
    if res.calibrations:
        scales = ", ".join(f"{c.mts.name} {c.gain_scale:.3f}" for c in res.calibrations)
        console.print(f"gain scales from the calibration flights: {scales}; a new flight goes "
                      f"beyond 95 % of a limit with probability at most 1/({n_cal}+1) = "
                      f"{res.calibrations[0].exceedance_bound:.3f}", highlight=False)
    if res.skipped:
        console.print(f"{len(res.skipped)} flight(s) left their task in JSBSim and are not "
                      "used", highlight=False)


def _demo_phase1(out_dir: Path, seed: int, ratings: Path | None, link: str | None) -> Any:
    from ..phase1 import run_phase1

    res = run_phase1(out_dir, seed=seed, ratings=ratings, phase2_link=link,
                     say=lambda m: console.print(f"- {m}", highlight=False))
    console.print("Phase I: VMPE per task and rung (mean RMSE of the dominant axes)",
                  highlight=False)
    console.print(escape(res.headline().round(4).to_string()), highlight=False)
    console.print(f"Phase I report: [bold]{escape(str(res.report))}[/]", highlight=False)
    return res
