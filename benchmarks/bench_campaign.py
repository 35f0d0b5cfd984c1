"""Flights per second through the campaign engine with 1 and 2 Dask workers, and per-case costs.

The same campaign (``--flights`` hovers of ``--duration`` s, one MTS each) runs
``serial`` (this process, no Dask: the plain reference), then on a ``LocalCluster`` of 1 and of
2 worker processes, each into a fresh folder so that nothing is reused. Cluster start-up and
the workers' warm-up (JSBSim import, numba's cached kernel) are timed apart and not counted in
the flights/s. The issue's target: 2 workers at least 1.7x one worker on this 2-core machine.
The load average is printed before and after, and the CPU seconds the flying processes used:
on a shared machine the CPU cost per flight holds, the wall-clock numbers and the ratio do
not (``CPU s/wall s`` says how many cores the run really got).

``--deck`` also flies one deck landing in this process and assesses it, the per-case costs a
10,000-case estimate needs (docs/campaign.md).

Two costs bound the ratio and are printed: the client's CPU per flight (``client CPU
s/flight``: receiving the results, writing the parts, and the Dask scheduler, which a
LocalCluster runs in the client; it shares the 2 cores with the workers), and the extra CPU of
a process's first flight (``first flight extra``, measured in a fresh process: the
rate-derivative identification and the turbulence spectra that a process computes once per
condition). With ``n`` flights of ``T`` CPU s each and a first-flight extra ``W``, 2 workers
can reach at most ``(W + n T) / (W + n T / 2)`` of one worker. Those two are kept in the disk
cache (:mod:`cuetune.diskcache`), which the benchmark points at a fresh folder of its own and
fills first with one flight in another process (``--cold``: it does not, and every process,
the serial one too, computes them); the first flight's extra is printed without the cache and
with it.

``--repeat N`` runs the 1- and 2-worker clusters N times each, alternately, and prints the
ratio of the best and of the median flights/s: on a shared machine the best is the least
disturbed.

Usage::

    python benchmarks/bench_campaign.py [--flights 8] [--duration 30] [--repeat 1] [--cold]
                                        [--deck] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from cuetune.campaign import Engine, parse_campaign, run_campaign


def _spec(flights: int, duration_s: float):
    return parse_campaign({"name": "bench", "group": [{
        "scenario": "hover", "wind_kt": [20], "seed_count": flights,
        "mts": ["heliflight-r-baseline"], "options": {"duration_s": duration_s}}]})


def _rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _run(spec, workers: int | None, tmp: Path) -> dict:
    t0 = time.perf_counter()
    with Engine("serial" if workers is None else None, workers) as eng:
        start_s = time.perf_counter() - t0
        warm = ({} if workers is None else
                eng.client.run(lambda dask_worker: getattr(dask_worker,
                                                           "cuetune_warm_up_s", None)))
        cpu0, client0 = _cpu(eng), time.process_time()
        res = run_campaign(spec, tmp / f"w{workers}-{len(list(tmp.iterdir()))}", engine=eng)
        cpu_s = _cpu(eng) - cpu0
        client_s = time.process_time() - client0
        rss = ([_rss_mb()] if workers is None else list(eng.client.run(_rss_mb).values()))
    assert res.complete and res.flown == len(spec.groups[0].seed_list)
    return {"workers": workers or 0, "flights": res.flown, "seconds": res.seconds,
            "load_average": os.getloadavg()[0],
            "flights_per_s": res.flown / res.seconds, "start_s": start_s,
            "warm_up_s": sorted(v for v in warm.values() if v is not None),
            "peak_rss_mb": max(rss), "cpu_s": cpu_s,
            "cpu_s_per_flight": cpu_s / res.flown, "parallelism": cpu_s / res.seconds,
            "client_cpu_s_per_flight": (0.0 if workers is None else client_s / res.flown)}


_FIRST_FLIGHT = r"""
import json, sys, time
from cuetune.campaign.engine import warm_up
from cuetune.campaign import FlightCase
warm_up()
cpu = []
for seed in (0, 1, 2):
    case = FlightCase.make("hover", seed=seed, wind_kt=20, duration_s=float(sys.argv[1]))
    c0 = time.process_time()
    case.fly()
    cpu.append(time.process_time() - c0)
print(json.dumps(cpu))
"""


def _first_flight(duration_s: float, cache: str) -> dict:
    """CPU s of a fresh process's first three hovers (after the warm-up), with the disk cache
    ``cache`` (``off``: none): the first one's extra over the later ones is what every worker
    pays once."""
    import subprocess
    import sys

    env = {**os.environ, "CUETUNE_CACHE_DIR": cache, "CUETUNE_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", _FIRST_FLIGHT, str(duration_s)],
                         capture_output=True, text=True, check=True, env=env)
    cpu = json.loads(out.stdout.strip().splitlines()[-1])
    later = min(cpu[1:])
    return {"first_flight_cpu_s": cpu[0], "later_flight_cpu_s": later,
            "first_flight_extra_cpu_s": cpu[0] - later}


def _autogroup() -> bool:
    """Whether the kernel shares the CPU between sessions rather than processes (Linux's
    ``sched_autogroup``): then this benchmark's workers, all in one session, together get one
    session's share while other sessions are busy, however many cores the machine has."""
    try:
        return Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return False


def _cpu(eng: Engine) -> float:
    """CPU seconds used so far by the processes that fly: this one, or every worker."""
    if eng.serial:
        return time.process_time()
    return float(sum(eng.client.run(time.process_time).values()))


def _deck_costs() -> dict:
    from cuetune.assess import assess
    from cuetune.campaign import FlightCase

    case = FlightCase.make("deck-landing", seed=0, wind_kt=35)
    case.fly()  # JSBSim loaded, then timed
    t0, c0 = time.perf_counter(), time.process_time()
    rec = case.fly()
    fly_s, fly_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    assess(rec, signals=False)
    n = 20
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        assess(rec, signals=False)
    assess_s = (time.perf_counter() - t0) / n
    assess_cpu_s = (time.process_time() - c0) / n
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "r.parquet"
        rec.save(p)
        size_mb = p.stat().st_size / 1e6
    return {"deck_landing_fly_s": fly_s, "deck_landing_assess_s": assess_s,
            "deck_landing_fly_cpu_s": fly_cpu_s, "deck_landing_assess_cpu_s": assess_cpu_s,
            "deck_landing_record_s": rec.duration, "deck_landing_parquet_mb": size_mb,
            "deck_landing_memory_mb": rec.to_frame().memory_usage(deep=True).sum() / 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=8)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--deck", action="store_true")
    ap.add_argument("--deck-only", action="store_true", help="only the deck-landing costs")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs of the 1- and 2-worker clusters each (alternately)")
    ap.add_argument("--cold", action="store_true",
                    help="do not fill the disk cache first (every process computes the "
                    "per-condition identification and spectra)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.deck_only:
        d = _deck_costs()
        print(json.dumps(d, indent=2) if args.json else
              f"deck landing ({d['deck_landing_record_s']:.0f} s record): flown in "
              f"{d['deck_landing_fly_s']:.2f} s ({d['deck_landing_fly_cpu_s']:.2f} CPU s), "
              f"assessed in {1000 * d['deck_landing_assess_s']:.1f} ms per MTS "
              f"({1000 * d['deck_landing_assess_cpu_s']:.1f} CPU ms); "
              f"load average {os.getloadavg()[0]:.1f}")
        return
    spec = _spec(args.flights, args.duration)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as d:
        cache = Path(d) / "cache"
        os.environ["CUETUNE_CACHE_DIR"] = str(cache)  # the workers inherit it
        if not args.cold:
            _first_flight(args.duration, str(cache))  # fills the cache in another process
        runs = Path(d) / "runs"
        runs.mkdir()
        rows = [_run(spec, None, runs)]
        for _ in range(args.repeat):
            rows += [_run(spec, 1, runs), _run(spec, 2, runs)]
        first = _first_flight(args.duration, "off")
        warm = _first_flight(args.duration, str(cache))
    load_after = os.getloadavg()
    fps = {w: [r["flights_per_s"] for r in rows if r["workers"] == w] for w in (0, 1, 2)}
    n, t, w = args.flights, first["later_flight_cpu_s"], first["first_flight_extra_cpu_s"]
    w_warm = 0.0 if args.cold else max(0.0, warm["first_flight_extra_cpu_s"])
    out = {"flights": args.flights, "duration_s": args.duration, "runs": rows,
           "cold_cache": args.cold, "repeat": args.repeat,
           "ratio_2_vs_1": max(fps[2]) / max(fps[1]),
           "ratio_2_vs_1_median": statistics.median(fps[2]) / statistics.median(fps[1]),
           "ratio_1_vs_serial": max(fps[1]) / fps[0][0],
           "cores": os.cpu_count(), "load_before": load_before, "load_after": load_after,
           "autogroup": _autogroup(), **first,
           "first_flight_extra_cached_cpu_s": warm["first_flight_extra_cpu_s"],
           "ratio_bound_first_flight": (w + n * t) / (w + n * t / 2),
           "ratio_bound_first_flight_cached": (w_warm + n * t) / (w_warm + n * t / 2)}
    if args.deck:
        out.update(_deck_costs())
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{args.flights} hovers of {args.duration:g} s, one MTS each; {os.cpu_count()} cores; "
          f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after")
    print(f"{'engine':>10s} {'flights/s':>10s} {'s/flight':>9s} {'start s':>8s} "
          f"{'warm-up s':>14s} {'peak RSS MB':>12s} {'CPU s/flight':>13s} "
          f"{'CPU s/wall s':>13s} {'client CPU s/flight':>20s} {'load':>6s}")
    for r in rows:
        name = "serial" if r["workers"] == 0 else f"{r['workers']} worker" + "s" * (
            r["workers"] > 1)
        warm = ", ".join(f"{w:.1f}" for w in r["warm_up_s"]) or "-"
        print(f"{name:>10s} {r['flights_per_s']:10.3f} {1 / r['flights_per_s']:9.2f} "
              f"{r['start_s']:8.1f} {warm:>14s} {r['peak_rss_mb']:12.0f} "
              f"{r['cpu_s_per_flight']:13.2f} {r['parallelism']:13.2f} "
              f"{r['client_cpu_s_per_flight']:20.3f} {r['load_average']:6.1f}")
    best = " (best of each)" if args.repeat > 1 else ""
    print(f"2 workers / 1 worker: {out['ratio_2_vs_1']:.2f}{best} (target >= 1.7)"
          + (f", {out['ratio_2_vs_1_median']:.2f} (medians)" if args.repeat > 1 else "")
          + f"; 1 worker / serial: {out['ratio_1_vs_serial']:.2f}")
    print(f"first flight of a process: {out['first_flight_cpu_s']:.2f} CPU s without the disk "
          f"cache, later ones {out['later_flight_cpu_s']:.2f} (extra "
          f"{out['first_flight_extra_cpu_s']:.2f} per worker: 2 workers at most "
          f"{out['ratio_bound_first_flight']:.2f}x one worker for {args.flights} flights); "
          f"with the cache filled the extra is {out['first_flight_extra_cached_cpu_s']:.2f} "
          f"(at most {out['ratio_bound_first_flight_cached']:.2f}x)"
          + (" [--cold: these runs computed it]" if args.cold else ""))
    if out["autogroup"]:
        print("the kernel shares the CPU between sessions (sched_autogroup): while another "
              "session is busy, 2 workers get one session's share, and the ratio shows that; "
              "CPU s/flight does not")
    if args.deck:
        print(f"deck landing ({out['deck_landing_record_s']:.0f} s record): flown in "
              f"{out['deck_landing_fly_s']:.2f} s ({out['deck_landing_fly_cpu_s']:.2f} CPU s), "
              f"assessed in {1000 * out['deck_landing_assess_s']:.1f} ms per MTS "
              f"({1000 * out['deck_landing_assess_cpu_s']:.1f} CPU ms); "
              f"{out['deck_landing_parquet_mb']:.1f} MB as Parquet, "
              f"{out['deck_landing_memory_mb']:.1f} MB in memory")


if __name__ == "__main__":
    main()
