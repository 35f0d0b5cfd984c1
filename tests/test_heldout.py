"""A tuning must hold on the next flight: held-out seeds flown here, never seen by the optimiser.

Real JSBSim hovers of the AH-1S in turbulence (one task, different turbulence seeds), flown on
the campaign engine (a real Dask LocalCluster of 2 worker processes). The optimum of one flight
is tuned until some limit is used to 95 % on that flight; on other flights of the same task its
peaks fall elsewhere and it overruns. Tuned on 12 flights with the limit held on the worst of
them, it does better on 20 held-out flights (seeds 100-119, not chosen after seeing them), but
not well enough (measured: 14 of 20 inside, the stroke to 118 %): with 16 coefficients the
optimiser fits the training flights' peaks. Calibrated on 19 more flights it never saw (seeds
40-58; cuetune.calibration scales its gains until each of them keeps 95 % of every limit), a new
flight goes beyond 95 % with probability at most 1/20, and at least 95 % of the held-out
flights stay inside every limit (docs/robust.md).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cuetune.calibration import calibrate
from cuetune.campaign import FlightCase, fly_cases
from cuetune.optimise import optimise
from cuetune.validation import validate

TRAIN = 12
CALIBRATION = range(40, 59)  # 19 flights: the split-conformal bound 1/(19 + 1) = 5 %
HELD_OUT = 20
DURATION_S = 15.0
BUDGET = 1500


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("heldout")
    cases = [FlightCase.make("hover", seed=s, wind_kt=20.0, duration_s=DURATION_S)
             for s in [*range(TRAIN), *CALIBRATION, *range(100, 100 + HELD_OUT)]]
    recs = fly_cases(cases, workers=2, out_dir=Path(out) / "campaign")
    assert all(r is not None for r in recs)
    n_cal = len(CALIBRATION)
    train, cal_set = recs[:TRAIN], recs[TRAIN:TRAIN + n_cal]
    held_out = recs[TRAIN + n_cal:]
    single = optimise(train[:1], budget=BUDGET, seed=0, name="single")
    robust = optimise(train, budget=BUDGET, seed=0, name="robust")
    cal = calibrate(robust.best, cal_set, name="calibrated")
    val = validate([single.best, robust.best, cal.mts, "heliflight-r-baseline"], train,
                   held_out)
    return single, val.training.set_index("mts"), val.validation.set_index("mts"), cal


def test_single_flight_optimum_overruns_on_held_out_flights(tuned) -> None:
    single, _, ho, _ = tuned
    assert single.after[0].within_limits  # inside on the flight it was tuned on
    assert ho.loc["single", "flights"] == HELD_OUT
    # ... beyond the stroke on held-out flights of the same task
    assert ho.loc["single", "inside_share"] < 0.95, ho
    assert ho.loc["single", "worst_stroke_use_percent"] > 100.0, ho


def test_tuning_on_many_flights_does_better_on_held_out_ones(tuned) -> None:
    _, tr, ho, _ = tuned
    assert tr.loc["robust", "inside_count"] == TRAIN  # every training flight inside
    assert ho.loc["robust", "inside_share"] > ho.loc["single", "inside_share"], ho
    assert ho.loc["robust", "worst_stroke_use_percent"] < \
        ho.loc["single", "worst_stroke_use_percent"], ho
    # and the perception still improves on the baseline on the held-out flights
    assert ho.loc["robust", "vmpe_mean"] < ho.loc["heliflight-r-baseline", "vmpe_mean"]


def test_calibrated_on_flights_it_never_saw_keeps_95_percent_of_held_out_flights_inside(
        tuned) -> None:
    _, _, ho, cal = tuned
    # the uncalibrated tuning is not enough on these hovers (else calibration proves nothing)
    assert ho.loc["robust", "inside_share"] < 0.95, ho
    assert 0.0 < cal.gain_scale < 1.0 and cal.exceedance_bound == pytest.approx(0.05)
    assert cal.use.max() <= 0.95 < cal.use_tuned.max()
    assert ho.loc["calibrated", "inside_share"] >= 0.95, ho
    # the price is some perception, still far better than the baseline's
    assert ho.loc["robust", "vmpe_mean"] < ho.loc["calibrated", "vmpe_mean"] < \
        ho.loc["heliflight-r-baseline", "vmpe_mean"], ho
