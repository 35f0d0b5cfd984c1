"""``cuetune drive`` and ``tune``: the real-time drive and the browser tuner."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ..cli_options import RecordOptions, record_options
from ..errors import CuetuneError
from ._common import (
    _axes,
    _guard,
    _load_records,
    app,
    console,
)


# ----- real-time drive (cuetune.drive, docs/drive.md) ------------------------------------------
@app.command()
@_guard
def drive(
    source: Annotated[str | None, typer.Option(
        help="jsbsim://127.0.0.1:PORT or flightgear://127.0.0.1:PORT (listened on)")] = None,
    sink: Annotated[str | None, typer.Option(
        help="udp://HOST:PORT (cuetune-v1 packets, or text with --text/--template) or "
             "serial:DEVICE (text, needs pyserial)")] = None,
    mts: Annotated[str, typer.Option(help="MTS preset name or TOML file")] =
        "heliflight-r-baseline",
    platform: Annotated[str, typer.Option(help="Platform preset name or TOML file")] =
        "heliflight-r",
    aircraft: Annotated[str | None, typer.Option(
        help="Aircraft preset for the pilot offset (ah1s, sh60b)")] = None,
    pilot_offset: Annotated[str | None, typer.Option(
        help="Pilot's head from the c.g. X,Y,Z [m], body axes (default 0: the c.g.)")] = None,
    log: Annotated[Path | None, typer.Option(
        help="Log folder (Parquet parts, flushed every second)")] = None,
    rate: Annotated[float, typer.Option(help="Command rate [Hz] (engine and output)")] = 100.0,
    dry_run: Annotated[bool, typer.Option(help="Compute and show, send nothing")] = False,
    bind: Annotated[str | None, typer.Option(
        help="Listen on this address instead of 127.0.0.1")] = None,
    text: Annotated[bool, typer.Option(help="Send text lines (default template)")] = False,
    template: Annotated[str | None, typer.Option(
        help="Text template, Python format fields, e.g. '{surge_mm:.1f};{roll_deg:.2f}\\n'")]
        = None,
    baud: Annotated[int, typer.Option(help="Serial baud rate")] = 115200,
    safety: Annotated[bool, typer.Option(
        help="Safety stage (--no-safety: bench tests only; commands unlimited)")] = True,
    engage: Annotated[float, typer.Option(help="Engage ramp from park [s]")] = 2.0,
    view: Annotated[bool, typer.Option(help="Live terminal view")] = True,
    duration: Annotated[float | None, typer.Option(
        help="Stop after this long [s] (fading to park first)")] = None,
    realtime: Annotated[bool, typer.Option(
        help="Real-time priority (SCHED_FIFO) for the loop where permitted (docs/drive.md)")]
        = True,
    jsbsim_directive: Annotated[bool, typer.Option(
        help="Print the JSBSim <output> block for --source (or port 5138) and exit")] = False,
    flightgear_protocol: Annotated[bool, typer.Option(
        help="Print the FlightGear generic-protocol XML and exit")] = False,
) -> None:
    """Drive a motion platform live from a simulator's flight data, through the safety stage."""
    from ..drive import app as drive_app
    from ..drive.sources import flightgear_protocol as fg_xml
    from ..drive.sources import jsbsim_directive as directive
    from ..drive.sources import parse_url

    if jsbsim_directive:
        host, port = "127.0.0.1", 5138
        if source:
            _, host, port = parse_url(source, ("jsbsim",))
        sys.stdout.write(directive(port, rate, host))
        return
    if flightgear_protocol:
        sys.stdout.write(fg_xml())
        return
    if source is None:
        raise CuetuneError("--source is required (or --jsbsim-directive)")
    if sink is None and not dry_run:
        raise CuetuneError("--sink is required (or --dry-run)")
    opts = drive_app.DriveOptions(
        source=source, sink=None if dry_run else sink, mts=mts, platform=platform,
        aircraft=aircraft, pilot_offset=pilot_offset, rate_hz=rate, log=log, bind=bind,
        text=text, template=template, baud=baud, safety=safety, engage_s=engage,
        view=view and console.is_terminal, duration_s=duration, realtime=realtime)
    raise typer.Exit(drive_app.run(opts, console))


# ----------------------------------------------------------------------------------------------
@app.command()
@_guard
@record_options
def tune(
    records: Annotated[list[Path], typer.Argument(help="Flight records: .csv, .parquet or .mat")],
    mts: Annotated[str, typer.Option(
        help="Start MTS: preset name or TOML file; or a motion drive family's file or preset "
             "(the sliders are then its parameters; docs/mda.md)")] =
        "heliflight-r-baseline",
    platform: Annotated[str, typer.Option(help="Platform preset name or TOML file")] =
        "heliflight-r",
    axes: Annotated[str | None, typer.Option(
        help="Comma-separated axes averaged in the VMPE (default all six)")] = None,
    port: Annotated[int, typer.Option(help="Port on 127.0.0.1 (0: any free port)")] = 8765,
    no_browser: Annotated[bool, typer.Option("--no-browser", help="Do not open a browser")] =
        False,
    *,
    ropts: RecordOptions,
) -> None:
    """Tune an MTS in the browser: move a coefficient, see VMPE, platform and Sinacori change."""
    from ..mda import load_mts_or_drive
    from ..platform import load_platform
    from ..tuner import TunerSession, serve

    start = load_mts_or_drive(mts)
    plat = load_platform(platform)
    recs = _load_records(records, ropts)
    console.print(f"preparing {len(recs)} record(s) on {plat.name}...", highlight=False)
    session = TunerSession(recs, start, plat, axes=_axes(axes))
    serve(session, port=port, open_browser=not no_browser,
          say=lambda m: console.print(escape(m), highlight=False))
