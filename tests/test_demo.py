"""The demo's pipeline: training and validation flights apart, validation numbers reported."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from cuetune.demo import (
    CALIBRATION_SEED_OFFSET,
    CALIBRATION_WINDS_KT,
    TRAIN_WINDS_KT,
    VALIDATION_SEED_OFFSET,
    VALIDATION_WINDS_KT,
    demo_cases,
)
from cuetune.errors import CuetuneError
from cuetune.mda.score import assess_drive
from cuetune.validation import flight_table


def test_demo_cases_keep_training_calibration_and_validation_apart() -> None:
    train, cal, val = demo_cases(seed=3, train_seeds=4, validation_seeds=4, calibration_seeds=3)
    assert len(train) == 4 * len(TRAIN_WINDS_KT) and len(val) == 4 * len(VALIDATION_WINDS_KT)
    assert len(cal) == 3 * len(CALIBRATION_WINDS_KT)
    hashes = [{c.hash for c in s} for s in (train, cal, val)]
    assert not hashes[0] & hashes[1] and not hashes[0] & hashes[2] and not hashes[1] & hashes[2]
    seeds_t, seeds_c, seeds_v = ({c.inputs["seed"] for c in s} for s in (train, cal, val))
    assert seeds_t == {3, 4, 5, 6} and min(seeds_v) == 3 + VALIDATION_SEED_OFFSET
    assert seeds_c == {3 + CALIBRATION_SEED_OFFSET + s for s in range(3)}
    assert not seeds_t & seeds_v and not seeds_c & (seeds_t | seeds_v)
    with pytest.raises(CuetuneError, match="training seeds"):
        demo_cases(train_seeds=CALIBRATION_SEED_OFFSET + 1)


def test_demo_reports_validation_flights(small_demo) -> None:
    res = small_demo
    out = res.report.parent.parent
    train_names = {r.name for r in res.training}
    val_names = {r.name for r in res.validation_records}
    assert len(res.training) == 3 and len(res.validation_records) == 5
    assert not train_names & val_names
    # the headline is the validation flights' numbers, recomputed here independently per wind
    head = res.headline()
    rungs = ["benign", "intermediate", "responsive", "optimised"]
    assert list(head.index) == [*rungs, "heliflight-r-optimal"]
    table = flight_table(res.study.mts, res.validation_records)
    for rec in res.validation_records:
        w = rec.meta["wind_kt"]
        row = table[(table["record"] == rec.name) & (table["mts"] == "optimised")]
        assert head.loc["optimised", f"{w:g} kt"] == row["vmpe_nrmse_percent"].iloc[0]
        # the family preset's cell, recomputed by the assessment of any family
        a = assess_drive(rec, "heliflight-r-optimal", signals=False)
        assert head.loc["heliflight-r-optimal", f"{w:g} kt"] == pytest.approx(
            a.summary["vmpe_nrmse_percent"], rel=1e-12)
    inside = table.groupby("mts")["within_limits"].sum()
    for m in rungs:
        assert head.loc[m, "inside limits"] == f"{inside[m]}/{len(res.validation_records)}"
    assert np.isnan(head.loc["heliflight-r-optimal", "training mean"])  # tuned elsewhere
    # the study's figures are of validation flights, not training ones
    assert {r.name for r in res.study.records} <= val_names
    # the report carries the validation section, the envelope figure and the bounds
    html = res.report.read_text()
    assert "Validation on held-out flights" in html and "Fidelity envelope" in html
    assert "search bounds" in html
    assert (res.report.parent / "figures" / "fidelity_envelope.png").is_file()
    saved = json.loads((res.report.parent / "validation.json").read_text())
    assert saved["mts"]["optimised"]["validation"]["flights"] == 5
    assert saved["mts"]["heliflight-r-optimal"]["training"] is None
    assert saved["mts"]["heliflight-r-optimal"]["validation"]["flights"] == 5
    assert [c["mts"] for c in saved["calibration"]] == rungs
    assert "numba" in saved["versions"]
    flights = pd.read_csv(res.report.parent / "validation_flights.csv")
    assert len(flights) == 5 * 5
    # the flights are cached in the campaign folder and copied under readable names
    assert len(list((out / "campaign" / "flights").glob("*.parquet"))) == 13
    assert sorted(p.stem for p in (out / "records" / "validation").glob("*.parquet")) == \
        sorted(val_names)


def test_demo_calibrates_every_rung_on_flights_apart(small_demo) -> None:
    res = small_demo
    cal_names = {r.name for r in res.calibration_records}
    assert len(cal_names) == 5
    assert not cal_names & {r.name for r in [*res.training, *res.validation_records]}
    # every rung (as written to mts/) recomputed on the calibration flights by the assessment
    # table, not by the calibration's own numbers: inside 95 % of every limit on each
    table = flight_table(res.study.mts, res.calibration_records)
    worst = table[["max_stroke_use_percent", "max_envelope_use_percent"]].max(axis=1)
    assert (worst <= 95.0 + 1e-9).all(), table
    for c in res.calibrations:
        assert 0.0 < c.gain_scale <= 1.0
        assert c.exceedance_bound == pytest.approx(1 / 6)
    html = res.report.read_text()
    assert "Calibration on 5 flights the optimiser never saw" in html
