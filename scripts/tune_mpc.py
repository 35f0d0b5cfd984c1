"""Make the tuned MPC preset: fit its aircraft-motion predictor on the demo's training flights,
optionally tune its weights there, and write the preset and the predictor's CSV.

    PYTHONPATH=src python scripts/tune_mpc.py --cache demo-out/campaign [--horizon 3] \
        [--start heliflight-r-mpc] [--budget 0] [--out-dir src/cuetune/data/mda]

The training flights are the demo's (``scripts/demo_training.py``: JSBSim AH-1S deck
landings at 25, 35 and 45 kt, seeds 0-6), flown on the campaign engine and cached in
``--cache`` (a rerun flies nothing). The predictor (:mod:`cuetune.mda.mpc_predict`) is fitted
on all of them; ``--budget N`` then runs :func:`cuetune.mda.tune.optimise_drive` (CMA-ES and
the compass polish, every limit at most 95 % used) for ``N`` evaluations on the first
``--flights`` of them (each evaluation flies the MPC over whole records: about 2-5 CPU-s per
flight). The demo's validation flights (seeds from 1000) are never used here.
"""

from __future__ import annotations

from demo_training import spread, training_records, tuning_note, tuning_parser

from cuetune.assess import prepare_record
from cuetune.mda.mpc_predict import fit_predictor, save_predictor
from cuetune.mda.registry import load_drive
from cuetune.platform import load_platform

NAME = "heliflight-r-mpc-tuned"


def main() -> None:
    ap = tuning_parser(__doc__, "/tmp/mpc-demo-cache/campaign", "heliflight-r-mpc", 0, 6)
    ap.add_argument("--horizon", type=float, default=3.0,
                    help="the MPC's horizon and the predictor's [s]")
    a = ap.parse_args()

    recs = training_records(a.cache, a.workers)
    plat = load_platform("heliflight-r")
    pred = fit_predictor([prepare_record(r, plat) for r in recs], horizon_s=a.horizon)
    pred_name = f"{NAME}-predictor.csv"
    save_predictor(pred, a.out_dir / pred_name)
    start = load_drive(a.start)
    settings = {**start.settings, "prediction": "fitted", "predictor": pred_name,
                "horizon_s": a.horizon}
    drive = type(start)(start.values, name=NAME, bounds=None, settings=settings)
    tuned = ""
    if a.budget > 0:
        from cuetune.mda.tune import optimise_drive

        picked = spread(recs, a.flights)
        res = optimise_drive(picked, drive, plat, budget=a.budget, name=NAME)
        drive = res.drive
        tuned = tuning_note(res, picked, 0.05)
    drive.description = (
        f"Model predictive cueing for the Heliflight-R with the fitted aircraft-motion "
        f"predictor ({pred_name}, cuetune.mda.mpc_predict: a causal direct multi-step linear "
        f"predictor per axis from the current stimulus and its 0.1/0.3/1/3-s low-passes, "
        f"least squares) fitted on the demo's {len(recs)} training flights (JSBSim AH-1S deck "
        f"landings, 25/35/45 kt, seeds 0-6); horizon {a.horizon:g} s in "
        f"{settings['n_blocks']} blocks; weights from {a.start}.{tuned} Made by "
        f"`PYTHONPATH=src python scripts/tune_mpc.py --horizon {a.horizon:g} --budget "
        f"{a.budget} --flights {a.flights}`; never saw the demo's validation flights "
        f"(seeds 1000-1003).")
    path = drive.save(a.out_dir / f"{NAME}.toml")
    print(f"wrote {path} and {a.out_dir / pred_name}")


if __name__ == "__main__":
    main()
