"""Time and memory of the achievable optimum U and the lower bound L on a 60 s, 100 Hz record.

Issue 21 asks for both in at most 60 s on the shared 2-core machine. The reference, from the
same run: one full ``cuetune.assess`` of the baseline MTS on the same record (the compiled
forward chain, signals included), so that each cost is also printed as a multiple of one
assessment, beside its wall-clock time, the solver effort per round and the process's peak
resident memory.

Usage::

    python benchmarks/bench_bound.py [--record FILE] [--knot-every 1] [--rounds 4]
        [--stall 0.001] [--subproblem quadratic|cone|both] [--json]

``--subproblem both`` runs ``U`` with the quadratic subproblem (the default) and with the
second-order-cone one (the method before) in the same run, and prints their ratio. CPU
seconds (``time.process_time``, the solver's threads included) are printed beside the wall
clock: the machine is shared.

Without ``--record`` it flies the JSBSim AH-1S hover (20 kt wind) for 60 s at 100 Hz.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", help="flight record (default: JSBSim hover, 60 s, 100 Hz)")
    ap.add_argument("--knot-every", type=int, default=1, help="samples between knots of U")
    ap.add_argument("--rounds", type=int, default=4, help="rounds of U at most")
    ap.add_argument("--stall", type=float, default=None,
                    help="stop rule of U's rounds (default cuetune.ocp.core.STALL; 0: never)")
    ap.add_argument("--threads", type=int, default=0, help="solver threads (0: default)")
    ap.add_argument("--subproblem", default="quadratic", choices=("quadratic", "cone", "both"),
                    help="U's subproblem per round (both: each, in this run)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args(argv)

    from cuetune.assess import assess
    from cuetune.ocp import bound
    from cuetune.ocp.core import STALL
    from cuetune.platform import load_platform
    from cuetune.records import load_record

    if args.record:
        rec = load_record(args.record)
    else:
        from cuetune.scenarios import hover

        rec = hover(wind_kt=20.0, duration_s=60.0, rate_hz=100.0)
    plat = load_platform("heliflight-r")
    assess(rec, "heliflight-r-baseline", plat)  # compile and warm the kernel
    t0 = time.perf_counter()
    ref = assess(rec, "heliflight-r-baseline", plat)
    t_ref = time.perf_counter() - t0
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    t0, c0 = time.perf_counter(), time.process_time()
    low = bound(rec, plat, compute_optimum=False, threads=args.threads)
    t_low, c_low = time.perf_counter() - t0, time.process_time() - c0
    print(f"lower bound {low.lower_bound_value:.4g} in {t_low:.1f} s", file=sys.stderr,
          flush=True)
    out = {
        "record": rec.name, "samples": rec.n, "rate_hz": rec.rate_hz,
        "lower_bound_vmpe_nrmse_percent": low.lower_bound_value,
        "lower_bound_duality_gap": low.lower.duality_gap,
        "baseline_vmpe_nrmse_percent": ref.vmpe_nrmse_percent,
        "lower_bound_seconds": t_low, "lower_bound_cpu_seconds": c_low,
        "assess_seconds": t_ref,
    }
    subs = ("quadratic", "cone") if args.subproblem == "both" else (args.subproblem,)
    for sub in subs:
        t0, c0 = time.perf_counter(), time.process_time()
        res = bound(rec, plat, knot_every=args.knot_every, max_rounds=args.rounds,
                    stall=STALL if args.stall is None else args.stall,
                    compute_lower=False, threads=args.threads, subproblem=sub,
                    progress=lambda i, rd, sub=sub: print(
                        f"{sub} round {i + 1}: {rd.solver_iterations} iterations, "
                        f"{rd.solver_seconds:.1f} s, best {rd.best_objective:.4g}",
                        file=sys.stderr, flush=True))
        t_opt, c_opt = time.perf_counter() - t0, time.process_time() - c0
        out[sub] = {
            "knot_every_samples": res.knot_every, **res.problem_size,
            "optimum_vmpe_nrmse_percent": res.optimum_vmpe_nrmse_percent,
            "optimum_within_limits": res.within_limits,
            "rounds": len(res.rounds),
            "solver_status": [r.solver_status for r in res.rounds],
            "solver_iterations": [r.solver_iterations for r in res.rounds],
            "solver_seconds": [round(r.solver_seconds, 2) for r in res.rounds],
            "best_per_round": [round(r.best_objective, 4) for r in res.rounds],
            "step_per_round": [r.step_taken for r in res.rounds],
            "full_step_per_round": [round(r.full_step_objective, 4) for r in res.rounds],
            "full_step_worst_limit_use": [round(r.full_step_worst_limit_use, 4)
                                          for r in res.rounds],
            "optimum_seconds": t_opt, "optimum_cpu_seconds": c_opt,
            "both_seconds": t_opt + t_low, "both_cpu_seconds": c_opt + c_low,
            "ratio_both_vs_one_assess": (t_opt + t_low) / t_ref,
        }
    if len(subs) == 2:
        out["cpu_ratio_quadratic_vs_cone"] = (out["quadratic"]["optimum_cpu_seconds"]
                                              / out["cone"]["optimum_cpu_seconds"])
        out["wall_ratio_quadratic_vs_cone"] = (out["quadratic"]["optimum_seconds"]
                                               / out["cone"]["optimum_seconds"])
    out["load_average_1min"] = os.getloadavg()[0]
    out["peak_rss_mb_before"] = rss0
    out["peak_rss_mb_after"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            for kk, vv in (v.items() if isinstance(v, dict) else [("", v)]):
                name = f"{k}.{kk}" if kk else k
                print(f"{name:40s} {vv:.4g}" if isinstance(vv, float) else f"{name:40s} {vv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
