"""Throughput of the compiled chain against two references measured in the same run.

* **Plain Python**: the very same code (:mod:`cuetune.kernel`) interpreted by CPython with
  numba's JIT disabled (``NUMBA_DISABLE_JIT=1``, in a subprocess of this run): one block of
  ``LANES`` candidates (the batch's unit of work) one sample at a time, in plain Python. It is
  timed on a slice of the record and scaled per sample and candidate.
* **Fused linear loop** (:mod:`fused_linear`, defined precisely there): the same record and
  candidates through a compiled loop with the kernel's linear filter states only (the 8 washout
  channels and the 6 vestibular filters, with each candidate's Tustin coefficients), fed by one
  linear recurrence, with the kernel's workspace layout and its loads and stores per sample,
  the quadratic error sums, and no nonlinear part (no limiters, no asin, sin/cos or rate
  limits, no hexapod inverse kinematics, no envelope min/max): the roofline a compiled linear
  chain of this size could reach. ``ratio_vs_fused`` is the kernel's throughput over the fused
  loop's (issue 19 asks for at least 1/3), from wall-clock time; ``ratio_vs_fused_cpu`` the
  same from the process's CPU time, which other processes on a shared machine disturb less.
  ``*_score`` are the same for the scoring loop the optimiser runs
  (``evaluate_batch(..., counts=False)``: every sum, minimum and maximum, no counts of samples
  beyond a limit).

Usage::

    python benchmarks/bench_evaluate.py [--record FILE] [--candidates 2000] [--json]

Without ``--record`` it flies the JSBSim AH-1S hover for 60 s (100 Hz). Prints a table, or JSON
with ``evals_per_s``, ``ms_per_assess``, ``ratio_vs_plain_python``, ``fused_evals_per_s`` and
``ratio_vs_fused``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

_REFERENCE = r"""
import sys, time, json
import numpy as np
from cuetune.records import load_record
from cuetune.assess import prepare_record
from cuetune.platform import load_platform
from cuetune.tuning import load_mts
from cuetune import kernel as K
rec = load_record(sys.argv[1])
n = int(sys.argv[2])
rec = rec.slice(rec.t[0], rec.t[0] + (n - 1) * rec.dt)
prep = prepare_record(rec, load_platform("heliflight-r"))
p = np.tile(load_mts("heliflight-r-baseline").to_params(), (K.LANES, 1))
t0 = time.perf_counter()
# one block of LANES candidates, as the compiled batch runs it; the time is per candidate
K.evaluate_batch(p, prep)
el = time.perf_counter() - t0
print(json.dumps({"s_per_sample": el / prep.n / K.LANES, "samples": prep.n}))
"""


def _best(fn, repeat: int, clock=time.perf_counter) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--record", help="flight record (.csv/.parquet/.mat); default: JSBSim hover")
    ap.add_argument("--candidates", type=int, default=2000, help="MTSs per batch")
    ap.add_argument("--reference-samples", type=int, default=400,
                    help="samples run by the plain-Python reference")
    ap.add_argument("--json", action="store_true", help="print JSON only")
    args = ap.parse_args(argv)

    from fused_linear import fused_batch

    from cuetune import kernel as K
    from cuetune.assess import assess, prepare_record
    from cuetune.platform import load_platform
    from cuetune.records import load_record
    from cuetune.tuning import load_mts

    record_path = args.record
    tmp = None
    if record_path is None:
        import tempfile

        from cuetune.scenarios import hover

        tmp = tempfile.NamedTemporaryFile(suffix=".parquet", delete=False)
        tmp.close()
        hover(severity=3, seed=0, duration_s=60.0, wind_kt=20.0).save(tmp.name)
        record_path = tmp.name
    try:
        rec = load_record(record_path)
        plat = load_platform("heliflight-r")
        base = load_mts("heliflight-r-baseline")
        prep = prepare_record(rec, plat)
        lo, hi = base.tuned_bounds()
        rng = np.random.default_rng(0)
        params = np.tile(base.to_params(), (args.candidates, 1))
        from cuetune.tuning import TUNED_INDEX

        params[:, TUNED_INDEX] = rng.uniform(lo, hi, (args.candidates, len(lo)))
        t0 = time.perf_counter()
        K.evaluate_batch(params[:2], prep)
        K.run_single(params[0], prep)
        first_call_s = time.perf_counter() - t0
        fused_batch(params[:2], prep)
        # interleaved, so that a change in the machine's load affects both alike
        batch_s = fused_s = batch_cpu = fused_cpu = score_s = score_cpu = float("inf")
        K.evaluate_batch(params[:2], prep, counts=False)
        for _ in range(3):
            score_s = min(score_s, _best(
                lambda: K.evaluate_batch(params, prep, counts=False), 1))
            score_cpu = min(score_cpu, _best(
                lambda: K.evaluate_batch(params, prep, counts=False), 1, time.process_time))
            batch_s = min(batch_s, _best(lambda: K.evaluate_batch(params, prep), 1))
            fused_s = min(fused_s, _best(lambda: fused_batch(params, prep), 1))
            batch_cpu = min(batch_cpu, _best(lambda: K.evaluate_batch(params, prep), 1,
                                             time.process_time))
            fused_cpu = min(fused_cpu, _best(lambda: fused_batch(params, prep), 1,
                                             time.process_time))
        evals_per_s = args.candidates / batch_s
        single_s = _best(lambda: K.run_single(params[0], prep), 10)
        assess_s = _best(lambda: assess(rec, base, plat, prepared=prep), 10)
        env = dict(os.environ, NUMBA_DISABLE_JIT="1")
        out = subprocess.run([sys.executable, "-c", _REFERENCE, record_path,
                              str(args.reference_samples)],
                             env=env, capture_output=True, text=True, check=True)
        ref = json.loads(out.stdout.strip().splitlines()[-1])
        ref_evals_per_s = 1.0 / (ref["s_per_sample"] * prep.n)
    finally:
        if tmp is not None:
            os.unlink(tmp.name)

    res = {
        "record": str(args.record or "JSBSim AH-1S hover, 60 s"),
        "samples": prep.n,
        "rate_hz": rec.rate_hz,
        "candidates": args.candidates,
        "threads": K.THREADS,
        "evals_per_s": evals_per_s,
        "ns_per_sample_per_candidate": batch_s / args.candidates / prep.n * 1e9
        * K.THREADS,
        "ms_per_single_run": single_s * 1e3,
        "ms_per_assess": assess_s * 1e3,
        "first_call_s": first_call_s,
        "plain_python_evals_per_s": ref_evals_per_s,
        "plain_python_us_per_sample": ref["s_per_sample"] * 1e6,
        "ratio_vs_plain_python": evals_per_s / ref_evals_per_s,
        "fused_evals_per_s": args.candidates / fused_s,
        "fused_ns_per_sample_per_candidate": fused_s / args.candidates / prep.n * 1e9
        * K.THREADS,
        "ratio_vs_fused": fused_s / batch_s,
        "ratio_vs_fused_cpu": fused_cpu / batch_cpu,
        "score_evals_per_s": args.candidates / score_s,
        "ratio_vs_fused_score": fused_s / score_s,
        "ratio_vs_fused_cpu_score": fused_cpu / score_cpu,
    }
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            print(f"{k:32s} {v:.6g}" if isinstance(v, float) else f"{k:32s} {v}")
    return res


if __name__ == "__main__":
    main()
