"""Make the tuned LQ-optimal washout preset: tune the family's weights on the demo's training
flights and write the preset.

    PYTHONPATH=src python scripts/tune_optimal.py --cache demo-out/campaign [--budget 1200] \
        [--flights 7] [--margin 0.05] [--start heliflight-r-optimal] \
        [--out-dir src/cuetune/data/mda]

The training flights are the demo's (``scripts/demo_training.py``: JSBSim AH-1S deck landings
at 25, 35 and 45 kt, seeds 0-6), flown on the campaign engine and cached in ``--cache`` (a
rerun flies nothing). :func:`cuetune.mda.tune.optimise_drive` (CMA-ES and the compass polish,
every limit at most ``1 - margin`` used on every flight) then runs ``--budget`` evaluations on
``--flights`` of them spread over the winds (the LQ-optimal washout is linear filters in the
compiled loop: about 0.1-0.3 CPU-s per flight and evaluation). The demo's calibration and
validation flights (seeds from 500 and 1000) are never used here.
"""

from __future__ import annotations

from demo_training import spread, training_records, tuning_note, tuning_parser

from cuetune.mda.tune import optimise_drive
from cuetune.platform import load_platform

NAME = "heliflight-r-optimal-tuned"


def main() -> None:
    ap = tuning_parser(__doc__, "/tmp/opt-tune-cache/campaign", "heliflight-r-optimal", 1200, 7)
    ap.add_argument("--margin", type=float, default=0.05,
                    help="every limit at most 1 - margin used on every tuning flight")
    ap.add_argument("--seed", type=int, default=0, help="CMA-ES seed")
    a = ap.parse_args()

    recs = training_records(a.cache, a.workers)
    picked = spread(recs, a.flights)
    plat = load_platform("heliflight-r")

    def progress(n: int, best: float) -> None:
        print(f"  {n} evaluations, best feasible mean VMPE {best:.3f} %", flush=True)

    res = optimise_drive(picked, a.start, plat, budget=a.budget, margin=a.margin, seed=a.seed,
                         name=NAME, progress=progress)
    if not res.feasible:
        raise SystemExit(f"no weights inside the limits (worst use {100 * res.worst_use:.0f} %)"
                         f"; raise --budget or lower --margin")
    drive = res.drive
    drive.description = (
        f"LQ-optimal washout (Sivan et al. 1982; Telban & Cardullo 2005) for the Heliflight-R, "
        f"weights from {a.start}, tuned on the demo's training flights (JSBSim AH-1S deck "
        f"landings, 25/35/45 kt, seeds 0-6).{tuning_note(res, picked, a.margin)} Made by "
        f"`PYTHONPATH=src python scripts/tune_optimal.py --budget {a.budget} --flights "
        f"{a.flights} --margin {a.margin:g} --seed {a.seed}`; never saw the demo's calibration "
        f"or validation flights (seeds 500-503, 1000-1003).")
    path = drive.save(a.out_dir / f"{NAME}.toml")
    print(f"wrote {path}: mean VMPE {res.objective:.3f} %, worst use {100 * res.worst_use:.1f} %")


if __name__ == "__main__":
    main()
