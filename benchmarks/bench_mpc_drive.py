"""Step latency of the MPC family in the real-time drive at 100 Hz, beside the CWA's.

:class:`cuetune.drive.loop.Drive` runs on its own clock (``Drive.run``, ``SCHED_FIFO`` where
permitted, as ``cuetune drive`` does) with :class:`cuetune.drive.mda_engine.MdaEngine` around
:class:`cuetune.mda.mpc.MpcDrive` (hold prediction, 2 s horizon), fed one synthetic six-axis
sample per tick (the multisine flight of the tests, ``--scale`` 2 drives the platform into its
limits) and sending to a null sink. The step the loop times is the engine step and the safety
stage; p50/p99/max over every tick in RUN, the missed deadlines, and the same for the CWA's
engine in the same run. The machine's load is printed (``os.getloadavg``).

Usage::

    python benchmarks/bench_mpc_drive.py [--seconds 30] [--scale 2.0] [--no-fifo]
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import deque
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


class RecordSource:
    """One sample of a record per poll (then silence: the drive fades to park)."""

    def __init__(self, rec) -> None:
        from cuetune.drive.safety import Sample

        self._samples = [Sample(float(t), tuple(f), tuple(w), tuple(wd))
                         for t, f, w, wd in zip(rec.t, rec.f_cg, rec.omega, rec.omega_dot,
                                                strict=True)]
        self._k = 0

    def poll(self):
        if self._k >= len(self._samples):
            return [], False
        self._k += 1
        return [self._samples[self._k - 1]], False


def run_drive(engine, rec, seconds: float, fifo: bool) -> dict:
    from cuetune.drive.loop import Drive
    from cuetune.drive.safety import RUN
    from cuetune.drive.sinks import NullSink

    drive = Drive(RecordSource(rec), engine, NullSink(), realtime=fifo)
    drive.stats.steps = deque(maxlen=10 ** 7)
    modes = []
    orig = drive.tick

    def tick(*a, **k):
        out = orig(*a, **k)
        modes.append(out.mode)
        return out

    drive.tick = tick  # type: ignore[method-assign]
    drive.run(max_s=seconds)
    steps = np.asarray(drive.stats.steps)
    in_run = steps[np.asarray(modes[:steps.size]) == RUN] * 1e3
    return {"p50": np.percentile(in_run, 50), "p99": np.percentile(in_run, 99),
            "max": in_run.max(), "ticks": drive.stats.ticks, "run": in_run.size,
            "missed": drive.stats.missed, "sched": drive.stats.scheduling,
            "errors": drive.errors}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--scale", type=float, default=2.0)
    ap.add_argument("--no-fifo", action="store_true")
    ap.add_argument("--drive", default=None,
                    help="MPC file or preset (default: the family's defaults)")
    args = ap.parse_args(argv)
    from physics_util import PLATFORM, multisine_record

    from cuetune.drive.engine import Engine
    from cuetune.drive.mda_engine import MdaEngine
    from cuetune.mda.mpc import MpcDrive
    from cuetune.mda.registry import load_drive
    from cuetune.tuning import load_mts

    rec = multisine_record(args.seconds + 5.0, seed=3, scale=args.scale)
    r_p = [1.295, 0.0, -0.279]
    mpc = MdaEngine(load_drive(args.drive) if args.drive else MpcDrive(), PLATFORM, r_p, 100.0)
    for _ in range(3):  # compile outside the timed run
        mpc.step(rec.f_cg[0], rec.omega[0], rec.omega_dot[0])
    mpc.reset()
    cwa = Engine(load_mts("heliflight-r-baseline"), PLATFORM, r_p, 100.0)
    print(f"load average before: {os.getloadavg()}")
    for name, eng in (("mpc", mpc), ("cwa", cwa)):
        r = run_drive(eng, rec, args.seconds, not args.no_fifo)
        print(f"{name}: step p50 {r['p50']:.3f} ms, p99 {r['p99']:.3f} ms, max {r['max']:.3f} ms"
              f" over {r['run']} ticks in RUN ({r['ticks']} ticks); missed deadlines "
              f"{r['missed']}; {r['sched']}; errors {len(r['errors'])}")
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
