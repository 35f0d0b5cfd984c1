"""Offline speed of the MPC family on one core, and its VMPE beside the baseline CWA's.

Runs :meth:`cuetune.mda.mpc.MpcDrive.run` on a record (``--record``, e.g. a JSBSim deck
landing from ``cuetune scenario deck-landing``; default a synthetic 60-s six-axis flight) with
BLAS limited to one thread (the loop is single-threaded: numba steps, one DAQP solve a sample),
and prints the wall-clock and the process's CPU time as multiples of real time (the CPU time is
what one core gives when the machine is shared), the load average, the VMPE (judged by
:func:`cuetune.ocp.chain.judge`) and the limit use; then the baseline CWA's VMPE.

Usage::

    python benchmarks/bench_mpc_offline.py [--record FILE] [--preset] [--relinearise-every 1]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", help="flight record (default: synthetic, 60 s at 100 Hz)")
    ap.add_argument("--preset", action="store_true", help="the heliflight-r-mpc preset")
    ap.add_argument("--relinearise-every", type=int, default=1)
    args = ap.parse_args(argv)
    from physics_util import PLATFORM, multisine_record

    from cuetune import load_record
    from cuetune.assess import assess, prepare_record
    from cuetune.mda.mpc import MpcDrive
    from cuetune.ocp.chain import judge
    from cuetune.tuning import load_mts

    rec = load_record(args.record) if args.record else multisine_record(60.0, seed=4)
    prep = prepare_record(rec, PLATFORM)
    values, settings = {}, {}
    if args.preset:
        path = Path(__file__).resolve().parents[1] / "src/cuetune/data/mda/heliflight-r-mpc.toml"
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        values, settings = data["parameters"], data["settings"]
    settings = {**settings, "relinearise_every": args.relinearise_every}
    drive = MpcDrive(values, settings=settings)
    drive.run(prepare_record(multisine_record(3.0), PLATFORM))  # compile
    duration = float(rec.t[-1] - rec.t[0])
    w0, c0 = time.perf_counter(), time.process_time()
    traj, run = drive.run(prep)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    j = judge(traj, prep, PLATFORM)
    cwa = assess(rec, load_mts("heliflight-r-baseline"), PLATFORM, signals=False)
    print(f"record {rec.name}: {duration:.1f} s, {prep.n} samples; load {os.getloadavg()}")
    print(f"mpc ({'preset' if args.preset else 'defaults'}, {settings}): wall {wall:.2f} s = "
          f"{duration / wall:.1f}x real time, CPU {cpu:.2f} s = {duration / cpu:.1f}x")
    print(f"  VMPE {j.vmpe_nrmse_percent:.2f} %, worst limit use {j.worst_use:.3f}, clamp "
          f"acted on {run.clamped} samples, soft rows needed on {run.soft_violated}, solver "
          f"failed on {run.failed}")
    print(f"cwa heliflight-r-baseline: VMPE {cwa.vmpe_nrmse_percent:.2f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
