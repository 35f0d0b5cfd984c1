"""``cuetune assess``, ``presets``, ``sinacori`` and ``omct``: one MTS on records, its charts."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..cli_options import RecordOptions, record_options
from ._common import (
    _LIMIT_NOTE,
    _axes,
    _check_out,
    _f,
    _guard,
    _load_records,
    _pct,
    app,
    console,
)


# ----------------------------------------------------------------------------------------------
def print_assessment(result: Any, out: Console | None = None) -> None:
    """Print the per-axis table, the totals and the limit use of an :class:`Assessment`."""
    c = out or console
    d = result.to_dict()
    rec = d["record"]
    c.print(f"[bold]{escape(rec['name'])}[/]: {rec['samples']} samples at {rec['rate_hz']:.6g} Hz "
            f"({rec['duration_s']:.1f} s); MTS [bold]{d['mts']}[/] on platform "
            f"[bold]{d['platform']}[/]", highlight=False)
    meta = rec["meta"]
    shown = {k: meta[k] for k in ("scenario", "aircraft", "wind_kt", "severity", "seed",
                                  "jsbsim_version", "source_file") if k in meta}
    if shown:
        c.print("  " + escape(", ".join(f"{k}={v}" for k, v in shown.items())), highlight=False)
    c.print(f"  {escape(result.record.pilot_offset.describe())}", highlight=False)
    for note in [*meta.get("loader_notes", []), *d.get("notes", [])]:
        c.print(f"  note: {escape(str(note))}", highlight=False)
    for ex in d["axes_excluded"]:
        c.print(f"  axes_excluded: {ex['axis']}: {escape(ex['reason'])}", highlight=False)
    t = Table(title="Perceived motion, aircraft vs simulator", title_justify="left")
    for col in ("axis", "RMSE", "unit", "NRMSE %", "ρ", "above thr. [s]", "in VMPE"):
        t.add_column(escape(col), justify="left" if col in ("axis", "unit") else "right")
    for a, v in d["axes"].items():
        t.add_row(a, _f(v["rmse"], 4), v["rmse_unit"], _f(v["nrmse_percent"], 2),
                  _f(v["correlation"], 3), f"{v['time_above_threshold_s']:.1f}",
                  "yes" if v["in_vmpe"] else
                  "excluded" if a in d["axes_in_vmpe"] else "no")
    c.print(t)
    if d["vmpe_kind"] != "nrmse":
        chan = d["vmpe_kind"].split("_")[1]
        c.print(f"VMPE over {', '.join(d['axes_in_vmpe'])} (one channel, {chan}): mean RMSE "
                f"({d['vmpe_equation']}) [bold]{_f(d['vmpe'], 4)} {d['vmpe_unit']}[/]",
                highlight=False)
    c.print(f"VMPE_NRMSE (Eqn 14): [bold]{_f(d['vmpe_nrmse_percent'], 2)} %[/]   "
            f"mean ρ: [bold]{_f(d['correlation_mean'], 3)}[/]   "
            f"VMPE_RMSE translational: {_f(d['vmpe_rmse_translational_m_s2'], 4)} m/s²   "
            f"rotational: {_f(d['vmpe_rmse_rotational_deg_s'], 4)} deg/s", highlight=False)
    e = Table(title="Platform use (100 % = at the limit)", title_justify="left")
    for col in ("DOF", "displacement %", "velocity %", "acceleration %"):
        e.add_column(col, justify="left" if col == "DOF" else "right")
    for dof in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        v = d["envelope"][dof]
        e.add_row(dof, *(_pct(v[f"{k}_use_percent"]) for k in
                         ("displacement", "velocity", "acceleration")))
    c.print(e)
    c.print(_LIMIT_NOTE, highlight=False)
    act = d["actuators"]
    if d["within_limits"]:
        from ..metrics import limits_near

        near = limits_near(result.summary["env_use"], result.summary["leg_use"])
        ok = "[green]inside all limits[/]"
        if near:
            ok += (" [dark_orange](near the limit: "
                   + ", ".join(f"{n} {u:.1f} %" for n, u in near) + ")[/]")
    else:
        ok = "[red]LIMITS EXCEEDED[/]"
    c.print(f"actuators: max stroke use {_f(act['max_stroke_use_percent'], 1)} %, "
            f"{act['time_beyond_s']:.2f} s beyond stroke; envelope "
            f"{d['envelope']['time_beyond_s']:.2f} s beyond; {ok}", highlight=False)




# ----------------------------------------------------------------------------------------------
@app.command()
@_guard
@record_options
def assess(
    record: Annotated[Path, typer.Argument(help="Flight record: .csv, .parquet or .mat")],
    mts: Annotated[str, typer.Option(
        help="MTS preset name or TOML file; or a motion drive of any family (a file with "
        "family = \"optimal\" | \"adaptive\" | \"mpc\", or a family preset: docs/mda.md)")] =
        "heliflight-r-baseline",
    platform: Annotated[str, typer.Option(help="Platform preset name or TOML file")] =
        "heliflight-r",
    axes: Annotated[str | None, typer.Option(
        help="Comma-separated axes averaged in the VMPE (default all six), or dominant (the "
        "record's dominant_axes); one channel's axes give the mean RMSE (Eqn 10/11)")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write metrics JSON")] = None,
    signals: Annotated[Path | None, typer.Option(
        help="Write every signal (.parquet or .csv)")] = None,
    *,
    ropts: RecordOptions,
) -> None:
    """Assess an MTS on a flight record: per-axis perceived error, VMPE, platform use."""
    from ..mda import assess_drive, load_drive
    from ..platform import load_platform

    _check_out(json_out, (".json",), "--json")
    _check_out(signals, (".parquet", ".pq", ".csv"), "--signals")
    the_mts = load_drive(mts)  # a CWA runs through cuetune.assess.assess, as before
    plat = load_platform(platform)
    rec = _load_records([record], ropts, say_offset=False)[0]
    result = assess_drive(rec, the_mts, plat, axes=_axes(axes), signals=signals is not None)
    print_assessment(result)
    if json_out:
        result.save_json(json_out)
        console.print(f"metrics written to {escape(str(json_out))}", highlight=False)
    if signals:
        result.save_signals(signals)
        console.print(f"signals written to {escape(str(signals))}", highlight=False)


@app.command()
@_guard
def presets(
    name: Annotated[str | None, typer.Argument(
        help="Show this preset's TOML (save it with > FILE to start one's own)")] = None,
) -> None:
    """List the MTS, motion drive, platform and aircraft presets shipped with cuetune, or show
    one."""
    from ..aircraft import list_aircraft_presets, load_aircraft
    from ..platform import list_platform_presets
    from ..presets import preset_text
    from ..tuning import list_mts_presets, load_mts

    if name is not None:
        _, text = preset_text(name)
        typer.echo(text, nl=not text.endswith("\n"))  # the file as shipped, no markup
        return

    t = Table(title="Presets", title_justify="left")
    t.add_column("kind")
    t.add_column("name")
    t.add_column("description")
    for name in list_mts_presets():
        desc = load_mts(name).description
        t.add_row("mts", name, (desc[:90] + "...") if len(desc) > 90 else desc)
    from ..mda import list_drive_presets, load_drive

    for name in list_drive_presets():  # motion drives of the other families (docs/mda.md)
        drv = load_drive(name)
        desc = drv.description
        t.add_row(f"mda ({drv.FAMILY})", name, (desc[:90] + "...") if len(desc) > 90 else desc)
    for name in list_platform_presets():
        t.add_row("platform", name, "")
    for name in list_aircraft_presets():
        air = load_aircraft(name)
        offset = ", ".join(f"{x:.4g}" for x in air.pilot_offset_m)
        t.add_row("aircraft", name, escape(f"{air.description}; pilot offset ({offset}) m"))
    console.print(t)


_FAMILY_SOURCES = ("MTS preset names or TOML files, or motion drives of any family (a file with "
                   "family = \"optimal\" | \"adaptive\" | \"mpc\", or a family preset: "
                   "docs/mda.md)")


def _point_row(v: dict) -> tuple[str, str, str]:
    """Gain, phase and region cells of one Sinacori JSON entry (a drive's axis without a
    steady sinusoidal response has no numbers)."""
    if v["gain"] is None:
        return "-", "-", "no steady sinusoid"
    return f"{v['gain']:.3f}", f"{v['phase_deg']:.1f}", v["region"] or "-"


@app.command()
@_guard
def sinacori(
    mts: Annotated[list[str], typer.Argument(help=_FAMILY_SOURCES)],
    out: Annotated[Path | None, typer.Option(help="Chart (.png, .svg or .pdf)")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write JSON")] = None,
    criterion: Annotated[str, typer.Option(help="sinacori1973 or schroeder1999")] =
        "schroeder1999",
    regions: Annotated[Path | None, typer.Option(help="Own region polygons (TOML)")] = None,
    platform: Annotated[str, typer.Option(
        help="Platform preset name or TOML file a drive of another family than the CWA is "
        "simulated on (a CWA's points are its filters')")] = "heliflight-r",
) -> None:
    """Gain and phase at 1 rad/s of every channel, classified on the Sinacori chart.

    A classical washout (CWA) MTS: analytic, from its filters (tilt channels too). A motion
    drive of another family: simulated, a 1-rad/s sine in one DOF run through the drive to
    steady state (labelled "simulated"; no tilt channels; an axis whose response is not a
    steady sinusoid has no numbers and says so).
    """
    from ..report.sinacori_chart import run_sinacori_cli

    res = run_sinacori_cli(mts, out, json_out, criterion=criterion, regions_file=regions,
                           platform_source=platform)
    t = Table(title=escape(f"Sinacori coordinates at 1 rad/s ({criterion})"),
              title_justify="left")
    t.add_column("MTS")
    t.add_column("channel")
    t.add_column("gain", justify="right")
    t.add_column(escape("phase [deg]"), justify="right")
    t.add_column("region")
    for name, chans in res.items():
        simulated = any(v.get("method") == "simulated" for v in chans.values())
        shown = f"{name} (simulated)" if simulated else name
        for ch, v in chans.items():
            t.add_row(escape(shown), ch, *_point_row(v))
    console.print(t)
    for p in (out, json_out):
        if p:
            console.print(f"written to {escape(str(p))}", highlight=False)


def _flag_cell(v: dict) -> str:
    """The "limited" cell of one OMCT test: "yes" where a CWA's limiter acted, why for a
    drive's response flagged at some frequency (not steady, not sinusoidal)."""
    if not any(v["limited"]):
        return ""
    words = {"not steady": "not steady", "distorted": "not sinusoidal"}
    return ", ".join(words[x] for x in v["limiters"] if x in words) or "yes"


@app.command()
@_guard
def omct(
    mts: Annotated[list[str], typer.Argument(help=_FAMILY_SOURCES)],
    platform: Annotated[str, typer.Option(help="Platform preset name or TOML file")] =
        "heliflight-r",
    amplitude: Annotated[float | None, typer.Option(
        help="Input amplitude: deg for rotational tests, m/s² for translational ones")] = None,
    method: Annotated[str, typer.Option(
        help="analytic or simulated (a CWA's; a drive of another family is always simulated, "
        "as said above)")] = "analytic",
    test: Annotated[list[str] | None, typer.Option(
        help="Test to run, e.g. pitch->pitch (repeatable; default all ten)")] = None,
    boundaries: Annotated[Path | None, typer.Option(
        help="Own OMCT boundary file (TOML or CSV); none are shipped")] = None,
    out: Annotated[Path | None, typer.Option(help="Bode plots (.png, .svg or .pdf)")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write JSON")] = None,
) -> None:
    """Objective Motion Cueing Test (ICAO 9625 Attachment F): frequency response of the chain.

    A classical washout (CWA) MTS: analytic (the linearised chain) or simulated (its compiled
    loop). A motion drive of another family: simulated through its trajectory, each test's sine
    run to steady state (with --method analytic the MPC by one multisine run per test, as the
    study's report does; --method simulated runs it sine by sine, about half an hour); a
    frequency whose response was not steady or not sinusoidal is flagged and ringed.
    """
    from ..report.omct_plot import run_omct_cli

    res = run_omct_cli(mts, platform, amplitude, method, out, json_out, test, boundaries)
    picks = (0.1, 1.0, 10.0)
    for name, tests in res.items():
        how = next(iter(tests.values()))["method"]
        t = Table(title=escape(f"OMCT {name} ({how}); gain [-] / phase [deg] at w [rad/s]"),
                  title_justify="left")
        t.add_column("test")
        freqs = next(iter(tests.values()))["frequency_rad_s"]
        cols = [min(range(len(freqs)), key=lambda i, w=w: abs(freqs[i] - w)) for w in picks]
        for i in cols:
            t.add_column(f"w={freqs[i]:.3g}", justify="right")
        t.add_column("limited")
        for tname, v in tests.items():
            t.add_row(tname, *(f"{v['gain'][i]:.3g} / {v['phase_deg'][i]:.0f}" for i in cols),
                      _flag_cell(v))
        console.print(t)
    console.print("all 12 frequencies are in the JSON and the plot", highlight=False)
    for p in (out, json_out):
        if p:
            console.print(f"written to {escape(str(p))}", highlight=False)
