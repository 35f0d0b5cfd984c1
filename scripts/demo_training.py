"""Shared by the tuning scripts (``tune_mpc.py``, ``tune_optimal.py``): the demo's training
flights, flown on the campaign engine and cached, and the tuning note a preset's description
carries.

The training flights are the demo's (:func:`cuetune.demo.demo_cases`: JSBSim AH-1S deck
landings at 25, 35 and 45 kt, seeds 0-6); the demo's calibration (seeds from 500) and
validation flights (seeds from 1000) are never flown or used here.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cuetune.campaign import fly_cases
from cuetune.demo import demo_cases
from cuetune.records import FlightRecord


def tuning_parser(doc: str, cache: str, start: str, budget: int, flights: int
                  ) -> argparse.ArgumentParser:
    """The options both tuning scripts take (``--cache``, ``--start``, ``--budget``,
    ``--flights``, ``--out-dir``, ``--workers``), with each script's defaults."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--cache", type=Path, default=Path(cache),
                    help="campaign folder caching the flown training flights")
    ap.add_argument("--start", default=start, help="drive whose weights start")
    ap.add_argument("--budget", type=int, default=budget,
                    help="optimise_drive evaluations" + (" (0: none)" if budget == 0 else ""))
    ap.add_argument("--flights", type=int, default=flights,
                    help="training flights the weights are tuned on (spread over the winds)")
    ap.add_argument("--out-dir", type=Path, default=Path("src/cuetune/data/mda"))
    ap.add_argument("--workers", type=int, default=None)
    return ap


def training_records(cache: Path, workers: int | None = None) -> list[FlightRecord]:
    """The demo's 21 training flights (flown into the campaign folder ``cache`` unless there;
    a flight that fails is left out)."""
    train, _, _ = demo_cases(0)
    recs = fly_cases(train, out_dir=cache, workers=workers, on_failure="skip")
    return [r for r in recs if r is not None]


def spread(records: list[FlightRecord], n: int) -> list[FlightRecord]:
    """``n`` of ``records`` evenly spaced through them (the demo's flights are ordered by wind
    then seed, so the picks cover every wind)."""
    return records[::max(1, len(records) // n)][:n]


def tuning_note(res, picked: list[FlightRecord], margin: float) -> str:
    """The sentence a preset's description gives for an :func:`optimise_drive` result ``res``
    on ``picked`` with limit margin ``margin``."""
    return (f" Weights tuned by optimise_drive ({res.evaluations} evaluations, CMA-ES and the "
            f"compass polish, every limit at most {100 * (1 - margin):.0f} % used) on "
            f"{len(picked)} of them ({', '.join(r.name for r in picked)}): mean VMPE "
            f"{res.start_objective:.2f} -> {res.objective:.2f} %, worst limit use "
            f"{100 * res.start_use:.0f} -> {100 * res.worst_use:.0f} %.")
