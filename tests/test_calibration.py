"""The calibration split (cuetune.calibration): the scale search, its bound, and the real chain.

The search is checked on use functions whose answer is known in closed form, its split-
conformal bound by simulation against 1/(M + 1), and the calibrated MTS through
:func:`cuetune.assess.assess`, a path of its own (the MTS file's coefficients, not the scaled
parameter slots the search evaluates).
"""

from __future__ import annotations

import numpy as np
import pytest
from physics_util import multisine_record

from cuetune.assess import assess
from cuetune.calibration import (
    BISECT,
    GAIN_NAMES,
    GRID,
    calibrate,
    calibrated_scale,
    largest_inside_scale,
    prepare_calibration,
)
from cuetune.errors import CuetuneError
from cuetune.tuning import TUNED_NAMES, load_mts

RESOLUTION = 1.0 / (GRID * 2**BISECT)


def _worst_use(a) -> float:
    """An assessment's most-used limit, envelope or stroke [fraction]."""
    return max(float(np.max(a.summary["env_use"])), float(np.max(a.summary["leg_use"])))


def _linear(a: np.ndarray):
    """Flights whose use grows linearly with the scale: ``use_i(s) = a_i s``."""
    return lambda s: np.outer(a, s)


def test_scale_of_linear_uses_is_limit_over_the_largest_slope() -> None:
    a = np.array([0.7, 1.9, 1.2])
    s, tuned, at_s = calibrated_scale(_linear(a), 0.95)
    assert s == pytest.approx(0.95 / 1.9, abs=RESOLUTION)
    assert s <= 0.95 / 1.9  # never beyond: the bisection keeps the inside end
    np.testing.assert_allclose(tuned, a)
    np.testing.assert_allclose(at_s, a * s)


def test_flights_already_inside_keep_their_gains() -> None:
    s, _, at_s = calibrated_scale(_linear(np.array([0.3, 0.9])), 0.95)
    assert s == 1.0
    np.testing.assert_allclose(at_s, [0.3, 0.9])


def test_a_use_that_is_not_monotone_is_caught_below_its_bump() -> None:
    # inside at s = 1 but beyond between 0.40 and 0.45: the scale must stop below the bump
    def uses(s):
        return (0.5 * s + np.where((s > 0.40) & (s < 0.45), 0.8, 0.0))[None, :]

    s, _, _ = calibrated_scale(uses, 0.95)
    assert 0.40 - 1 / GRID <= s <= 0.40 + 1e-12
    grid = np.linspace(0, 1, GRID + 1)
    assert grid[largest_inside_scale(uses(grid), grid, 0.95)] <= 0.40


def test_the_neutral_pose_beyond_its_limits_is_refused() -> None:
    with pytest.raises(CuetuneError, match="neutral pose"):
        calibrated_scale(lambda s: np.ones((1, len(s))), 0.95)


def test_a_new_flight_exceeds_with_probability_one_over_m_plus_one() -> None:
    """Split-conformal bound by simulation: M calibration flights and one new flight drawn
    from the same distribution; the new one goes beyond the calibrated limit in 1/(M+1) of
    the trials (equality for continuous uses)."""
    rng = np.random.default_rng(7)
    m, trials, limit = 9, 4000, 0.95
    beyond = 0
    for _ in range(trials):
        a = rng.lognormal(0.3, 0.4, m + 1)  # slope of each flight's use against the scale
        s, _, _ = calibrated_scale(_linear(a[:m]), limit)
        beyond += a[m] * s > limit
    rate, expected = beyond / trials, 1.0 / (m + 1)
    sd = np.sqrt(expected * (1 - expected) / trials)
    assert abs(rate - expected) < 4 * sd, (rate, expected)


@pytest.fixture(scope="module")
def flights():
    """Three multisine flights of different strength; one MTS that overruns on them."""
    recs = [multisine_record(12.0, seed=s, scale=c, name=f"cal-{s}")
            for s, c in ((1, 2.0), (2, 3.0), (3, 2.5))]
    wide = load_mts("heliflight-r-baseline").with_tuned(
        {n: 1.0 for n in GAIN_NAMES} | {"surge.wn": 0.3, "sway.wn": 0.3, "heave.wn": 0.3,
                                        "roll.wn": 0.1, "pitch.wn": 0.1, "yaw.wn": 0.1},
        name="wide")
    return recs, wide


def test_calibrated_mts_is_inside_on_every_flight_and_the_largest_such(flights) -> None:
    recs, wide = flights
    before = [assess(r, wide, signals=False) for r in recs]
    assert not all(a.within_limits for a in before), "the test MTS must overrun somewhere"
    cal = calibrate(wide, recs, margin=0.05)
    assert 0.0 < cal.gain_scale < 1.0
    # the calibrated file's coefficients: every gain times the scale, every frequency as is
    got, tuned = cal.mts.tuned_vector(), wide.tuned_vector()
    for i, n in enumerate(TUNED_NAMES):
        want = tuned[i] * cal.gain_scale if n in GAIN_NAMES else tuned[i]
        assert got[i] == pytest.approx(want, rel=1e-15), n
    # judged by assess() on the MTS itself: inside 95 % on every calibration flight ...
    after = [assess(r, cal.mts, signals=False) for r in recs]
    worst = [_worst_use(a) for a in after]
    np.testing.assert_allclose(worst, cal.use, rtol=1e-9)
    assert max(worst) <= 0.95
    # ... and a step of the resolution more goes beyond on some flight
    more = wide.with_tuned({n: v * (cal.gain_scale + 2 * RESOLUTION)
                            for n, v in zip(TUNED_NAMES, tuned, strict=True)
                            if n in GAIN_NAMES})
    assert max(_worst_use(assess(r, more, signals=False)) for r in recs) > 0.95
    assert cal.exceedance_bound == pytest.approx(1 / 4)
    row = cal.to_dict()
    assert row["worst_use_percent"] <= 95.0 < row["worst_use_tuned_percent"]


def test_prepared_flights_give_the_same_calibration(flights) -> None:
    recs, wide = flights
    once = prepare_calibration(recs)
    assert calibrate(wide, once).gain_scale == calibrate(wide, recs).gain_scale


def test_bad_calibration_input_is_refused(flights) -> None:
    recs, wide = flights
    with pytest.raises(CuetuneError, match="at least one calibration flight"):
        calibrate(wide, [])
    with pytest.raises(CuetuneError, match="margin"):
        calibrate(wide, recs, margin=1.0)
