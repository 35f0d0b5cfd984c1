"""Robust optimisation time against the number of records, with its references in the same run.

For each number of records k (default 1, 2, 3, 6) it times
``cuetune.optimise.optimise(records[:k], 'heliflight-r-baseline', 'heliflight-r', budget, seed=0)``
and prints the optimisation time, the evaluations per second (an evaluation is one candidate
MTS scored on all k records) and the record-evaluations per second (candidate x record, those
the loop ran: a candidate beyond the limits on one record is not run on the others,
``pruned_share`` of the pairs; :meth:`cuetune.optimise.Problem.evaluate`). The
references, measured in the same run on the same records and on a population-sized batch of
random candidates:

* ``kernel_s``: the time the compiled chain alone needs for the optimisation's record-
  evaluations (:func:`cuetune.kernel.evaluate_batch`'s throughput without counts, the loop the
  optimiser runs, times their number), so that
  ``optimise_s - kernel_s`` is what the optimiser, preparation and polish add;
* ``fused_s``: the same number of record-evaluations through the fused linear loop
  (:mod:`fused_linear`), what a kernel at a linear chain's roofline would take.

The records are deck landings flown with :func:`cuetune.scenarios.deck_landing` at 25, 35 and
45 kt, seed 0 (the demo's training set), then seed 1 for records 4 to 6; ``--records`` takes
files instead and ``--cache DIR`` keeps flown records for the next run.

Usage::

    python benchmarks/bench_optimise.py [--budget 20000] [--counts 1,2,3,6] [--cache DIR] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

_WINDS_KT = (25.0, 35.0, 45.0)


def _records(paths: list[str] | None, count: int, cache: str | None) -> list:
    from cuetune.records import load_record
    from cuetune.scenarios import deck_landing

    if paths:
        return [load_record(p) for p in paths]
    out = []
    for i in range(count):
        wind, seed = _WINDS_KT[i % 3], i // 3
        path = os.path.join(cache, f"deck{wind:.0f}-seed{seed}.parquet") if cache else None
        if path and os.path.exists(path):
            out.append(load_record(path))
            continue
        rec = deck_landing(wind, seed=seed)
        if path:
            os.makedirs(cache, exist_ok=True)
            rec.save(path)
        out.append(rec)
    return out


class _RecordEvalCounter:
    """Count the candidate-record pairs through ``kernel.evaluate_records`` (the search's
    only call of the loop) until ``K.evaluate_records = counter.real`` restores it."""

    def __init__(self, K) -> None:
        self.real, self.rows = K.evaluate_records, 0

        def counting(params, preps, *a, **kw):
            self.rows += len(params) * len(preps)
            return self.real(params, preps, *a, **kw)

        K.evaluate_records = counting


def _rate(fn, n_evals: int, repeat: int = 3) -> float:
    """Record-evaluations per second of ``fn`` (best of ``repeat``)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_evals / best


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--budget", type=int, default=20000, help="evaluations per optimisation")
    ap.add_argument("--counts", default="1,2,3,6", help="numbers of records, comma-separated")
    ap.add_argument("--records", nargs="*", help="record files (default: fly deck landings)")
    ap.add_argument("--cache", help="directory to keep flown records in")
    ap.add_argument("--json", action="store_true", help="print JSON only")
    args = ap.parse_args(argv)
    counts = [int(c) for c in args.counts.split(",")]

    from fused_linear import fused_batch

    from cuetune import kernel as K
    from cuetune.assess import prepare_record
    from cuetune.optimise import optimise
    from cuetune.platform import load_platform
    from cuetune.tuning import TUNED_INDEX, load_mts

    recs = _records(args.records, max(counts), args.cache)
    if max(counts) > len(recs):
        raise SystemExit(f"--counts needs {max(counts)} records, got {len(recs)}")
    plat = load_platform("heliflight-r")
    base = load_mts("heliflight-r-baseline")
    preps = [prepare_record(r, plat) for r in recs]
    lo, hi = base.tuned_bounds()
    batch = 64  # about a DE population over the tuned coefficients
    params = np.tile(base.to_params(), (batch, 1))
    params[:, TUNED_INDEX] = np.random.default_rng(0).uniform(lo, hi, (batch, len(lo)))
    K.evaluate_batch(params[:2], preps[0])
    fused_batch(params[:2], preps[0])
    optimise(recs[:1], base, plat, budget=200, seed=0, polish=False)  # compile everything

    rows = []
    for k in counts:
        sub = recs[:k]
        run = _RecordEvalCounter(K)
        t0 = time.perf_counter()
        res = optimise(sub, base, plat, budget=args.budget, seed=0)
        opt_s = time.perf_counter() - t0
        K.evaluate_records = run.real
        # the candidate-record pairs the compiled loop ran (a pruned candidate is not run on
        # every record); the before/after assessments are not among them
        n_rec_evals = run.rows
        samples = sum(p.n for p in preps[:k]) / k
        sub_preps = preps[:k]
        kern = _rate(lambda ps=sub_preps: [K.evaluate_batch(params, p, counts=False)
                                           for p in ps], batch * k)
        fused = _rate(lambda ps=sub_preps: [fused_batch(params, p) for p in ps], batch * k)
        rows.append({
            "records": k,
            "samples_per_record": samples,
            "budget": args.budget,
            "evaluations": res.evaluations,
            "optimise_s": opt_s,
            "evals_per_s": res.evaluations / opt_s,
            "record_evals_run": n_rec_evals,
            "pruned_share": 1.0 - n_rec_evals / (res.evaluations * k),
            "record_evals_per_s": n_rec_evals / opt_s,
            "kernel_s": n_rec_evals / kern,
            "fused_s": n_rec_evals / fused,
            "kernel_vs_fused": kern / fused,
            "threads": K.THREADS,
        })
        if not args.json:  # one line per count as it is done (6 records take minutes)
            r = rows[-1]
            if len(rows) == 1:
                print("  ".join(f"{k:>18s}" for k in r))
            print("  ".join(f"{v:18.4g}" if isinstance(v, float) else f"{v:18d}"
                            for v in r.values()), flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))
    return rows


if __name__ == "__main__":
    main()
