"""The shipped baseline MTS is flyable on the shipped scenarios (a trial's starting point)."""

from __future__ import annotations

import numpy as np
import pytest

from cuetune.assess import assess
from cuetune.metrics import AXES, DOFS
from cuetune.platform import load_platform
from cuetune.scenarios import hover
from cuetune.tuning import load_mts

BASE = load_mts("heliflight-r-baseline")
PLATFORM = load_platform("heliflight-r")


WINDS_KT = (25.0, 35.0, 45.0)
SEEDS = range(5)


@pytest.fixture
def landings(deck_landings) -> dict:
    """Five deck landings per wind (conftest: flown once on the campaign engine)."""
    assert set(deck_landings) == {(w, s) for w in WINDS_KT for s in SEEDS}
    return deck_landings


def test_the_campaign_flies_the_scenario_itself(landings, direct_landing_35kt_s0) -> None:
    # the engine's flight is the scenario's own: deck_landing()'s arrays here, to round-off
    # (a worker process's arithmetic may differ in the last bit)
    rec, direct = landings[(35.0, 0)], direct_landing_35kt_s0
    for name in ("t", "f_cg", "omega", "omega_dot"):
        np.testing.assert_allclose(getattr(rec, name), getattr(direct, name), rtol=1e-12,
                                   atol=1e-12, err_msg=name)


@pytest.mark.parametrize("wind", WINDS_KT)
def test_baseline_inside_every_limit_on_the_deck_landing(wind: float, landings) -> None:
    for seed in SEEDS:
        res = assess(landings[(wind, seed)], BASE, PLATFORM, signals=False)
        d = res.to_dict()
        assert res.within_limits, (wind, seed, d["envelope"], d["actuators"])


def test_baseline_inside_every_limit_in_the_hover_and_json_keys() -> None:
    res = assess(hover(), BASE, PLATFORM, signals=False)
    assert res.within_limits
    d = res.to_dict()
    # the documented JSON shape (issue: core pipeline)
    for key in ("vmpe_nrmse_percent", "correlation_mean"):
        assert isinstance(d[key], float)
    for a in AXES:
        assert set(d["axes"][a]) >= {"rmse", "nrmse_percent", "correlation"}
    for dof in DOFS:
        assert set(d["envelope"][dof]) >= {"displacement_use_percent", "velocity_use_percent",
                                           "acceleration_use_percent"}
    assert set(d["actuators"]) >= {"max_stroke_use_percent", "time_beyond_s", "within_limits"}
    assert d["axes"]["roll"]["rmse_unit"] == "deg/s"
    assert d["axes"]["surge"]["rmse_unit"] == "m/s^2"
