"""``cuetune drive``: builds the stages from the command's options, runs the loop, reports.

Kept apart from the CLI so that the command stays thin and tests can drive it in-process.
"""

from __future__ import annotations

import contextlib
import math
import signal
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..aircraft import PilotOffset, check_pilot_offset, load_aircraft
from ..errors import CuetuneError
from ..platform import load_platform
from ..tuning import load_mts
from .engine import Engine
from .log import DriveLog
from .loop import Drive
from .safety import InputLimits, SafetyConfig
from .sinks import open_sink
from .sources import open_source


@dataclass
class DriveOptions:
    """Everything ``cuetune drive`` takes (see the command's help)."""

    source: str
    sink: str | None
    mts: str = "heliflight-r-baseline"
    platform: str = "heliflight-r"
    aircraft: str | None = None
    pilot_offset: str | None = None
    rate_hz: float = 100.0
    log: Path | None = None
    bind: str | None = None
    text: bool = False
    template: str | None = None
    baud: int = 115200
    safety: bool = True
    engage_s: float = 2.0
    view: bool = True
    duration_s: float | None = None
    realtime: bool = True


def pilot_offset_m(aircraft: str | None, pilot_offset: str | None) -> PilotOffset:
    """The pilot's head from the c.g. [m], body axes: the option, else the aircraft preset,
    else the c.g. itself (as records resolve it, :mod:`cuetune.aircraft`)."""
    if aircraft and pilot_offset:
        raise CuetuneError("give --aircraft or --pilot-offset, not both")
    if pilot_offset:
        return PilotOffset(check_pilot_offset(pilot_offset, "--pilot-offset"), "option", "")
    if aircraft:
        ac = load_aircraft(aircraft)
        return PilotOffset(np.asarray(ac.pilot_offset_m, dtype=float), "aircraft",
                           f"aircraft {ac.name}")
    return PilotOffset(np.zeros(3), "cg", "")


@contextlib.contextmanager
def _stop_on_signals(drive: Drive) -> Iterator[None]:
    """SIGINT and SIGTERM ask the drive to fade to park (they never kill it mid-command)."""
    old = {}

    def handler(signum: int, frame: Any) -> None:
        drive.request_stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def family_of(source: str) -> str:
    """The ``family`` of an MTS/MDA source: ``"cwa"`` for an MTS preset or a file without the
    key, else the key of the file or of the family preset (``data/mda``)."""
    import tomllib

    from ..presets import list_presets

    path = Path(source)
    if path.is_file() and path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            return "cwa"  # load_mts names the problem
        fam = data.get("family", "cwa")
        return fam if isinstance(fam, str) else "cwa"
    if not path.is_file() and str(source) in list_presets("mda"):
        from importlib import resources

        text = resources.files("cuetune").joinpath("data", "mda", f"{source}.toml")
        return str(tomllib.loads(text.read_text(encoding="utf-8")).get("family", "cwa"))
    return "cwa"


def make_engine(source: str, platform: Any, r_p: np.ndarray, rate_hz: float) -> Any:
    """The engine of ``--mts``: the CWA's compiled step for an MTS; for a family file or
    preset (``family = "mpc"``, ...), the family's streamer behind the same interface
    (:class:`cuetune.drive.mda_engine.MdaEngine`)."""
    if family_of(source) == "cwa":
        return Engine(load_mts(source), platform, r_p, rate_hz)
    from ..mda.registry import load_drive
    from .mda_engine import MdaEngine

    return MdaEngine(load_drive(source), platform, r_p, rate_hz)


def build(opts: DriveOptions) -> Drive:
    """The drive's stages from the options (nothing runs yet)."""
    if not (math.isfinite(opts.rate_hz) and 10.0 <= opts.rate_hz <= 2000.0):
        raise CuetuneError(f"--rate {opts.rate_hz!r}: expected 10-2000 Hz")
    platform = load_platform(opts.platform)
    offset = pilot_offset_m(opts.aircraft, opts.pilot_offset)
    engine = make_engine(opts.mts, platform, offset.vector_m, opts.rate_hz)
    cfg = SafetyConfig(engage_s=opts.engage_s, enabled=opts.safety)
    sink = open_sink(opts.sink, opts.template, opts.text, opts.baud)
    log = DriveLog(opts.log) if opts.log is not None else None
    try:
        source = open_source(opts.source, opts.bind)
    except BaseException:
        sink.close()
        if log is not None:
            log.close()
        raise
    return Drive(source, engine, sink, cfg, InputLimits(), log, realtime=opts.realtime)


def run(opts: DriveOptions, console: Any = None) -> int:
    """Build, run until stopped, close everything; print a summary. Returns the exit code."""
    drive = build(opts)
    if console is not None:
        po = pilot_offset_m(opts.aircraft, opts.pilot_offset)
        console.print(f"drive: {opts.source} → {opts.sink or 'dry run'} at {opts.rate_hz:g} Hz; "
                      f"{po.describe()}; safety {'on' if opts.safety else 'OFF'}",
                      highlight=False, soft_wrap=True)
    try:
        with _stop_on_signals(drive):
            if opts.view and console is not None:
                from .view import live

                with live(drive.stats, opts.source, opts.sink or "dry run"):
                    code = drive.run(opts.duration_s)
            else:
                code = drive.run(opts.duration_s)
    finally:
        drive.source.close()
        drive.sink.close()
        if drive.log is not None:
            drive.log.close()
    st = drive.stats
    p50, p99 = st.step_percentiles_s()
    rej = ", ".join(f"{k} {v}" for k, v in st.rejected.items() if v) or "none"
    if console is not None:
        console.print(f"drive stopped: {st.ticks} commands at {opts.rate_hz:g} Hz, "
                      f"{st.missed} missed deadlines; {st.samples} samples received, "
                      f"{st.accepted} accepted, rejected: {rej}; step p50 {1e6 * p50:.0f} µs, "
                      f"p99 {1e6 * p99:.0f} µs; {st.emergencies} emergency stroke fallbacks; "
                      f"scheduling {st.scheduling}",
                      highlight=False, soft_wrap=True)
        for e in drive.errors[:5]:
            console.print(f"warning: {e}", highlight=False, soft_wrap=True)
        if drive.log is not None and drive.log.error is not None:
            console.print(f"warning: the log could not be written: {drive.log.error}")
    return code
