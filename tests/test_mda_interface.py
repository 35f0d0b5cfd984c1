"""The MDA interface (issue 22 item 1): the CWA expressed through it, its platform trajectory
scored by the shared chain, gives the kernel's own metric sums and VMPE; family files load,
round-trip and refuse bad input."""

from __future__ import annotations

import numpy as np
import pytest
from physics_util import PLATFORM

from cuetune import kernel as K
from cuetune.assess import assess, prepare_record
from cuetune.errors import TuningError
from cuetune.mda import assess_drive, evaluate, load_drive, trajectory_sums
from cuetune.mda.cwa import CwaDrive
from cuetune.metrics import summarise_sums
from cuetune.ocp.chain import Trajectory
from cuetune.scenarios import hover
from cuetune.tuning import load_mts


@pytest.fixture(scope="module")
def rec():
    return hover(wind_kt=30.0, duration_s=10.0, rate_hz=50.0)


@pytest.fixture(scope="module")
def prep(rec):
    return prepare_record(rec, PLATFORM)


@pytest.mark.parametrize("preset", ["heliflight-r-baseline", "heliflight-r-phase1"])
def test_cwa_through_the_interface_equals_the_kernel(preset, rec, prep) -> None:
    """Every metric sum of the kernel (perceived error, correlations, envelope extremes, leg
    extremes, samples beyond limits and above thresholds) from the trajectory alone."""
    mts = load_mts(preset)
    sums_k = K.evaluate_batch(mts.to_params(), prep)[0]
    drive = load_drive(preset)
    assert isinstance(drive, CwaDrive)
    sums_i, _ = trajectory_sums(drive.trajectory(prep), prep)
    np.testing.assert_allclose(sums_i, sums_k, rtol=1e-9, atol=1e-9)
    a = assess(rec, mts, PLATFORM, signals=False)
    s = evaluate(drive, prep)
    assert s["vmpe_nrmse_percent"] == pytest.approx(a.vmpe_nrmse_percent, rel=1e-10)
    assert s["correlation_mean"] == pytest.approx(a.correlation_mean, rel=1e-9)
    np.testing.assert_allclose(s["leg_use"], a.summary["leg_use"], rtol=1e-9)
    np.testing.assert_allclose(s["env_use"], a.summary["env_use"], rtol=1e-9)


def test_the_chain_sees_a_different_trajectory(prep) -> None:
    """The sums depend on the trajectory (not on the kernel): doubling the motion changes them,
    and a motionless platform gives the error of a platform at rest (the sims' perceived
    signal constant, its variance sums zero)."""
    traj = CwaDrive(mts="heliflight-r-baseline").trajectory(prep)
    s1, _ = trajectory_sums(traj, prep)
    s2, _ = trajectory_sums(traj.scaled(2.0), prep)
    assert not np.allclose(s1[K.M_LEG_MAX:K.M_LEG_MAX + 6], s2[K.M_LEG_MAX:K.M_LEG_MAX + 6])
    z = np.zeros((prep.n, 6))
    s0, parts = trajectory_sums(Trajectory(z, z, z), prep)
    np.testing.assert_allclose(s0[K.M_SUM_SS:K.M_SUM_SS + 6], 0.0, atol=1e-18)
    # at rest the head feels (0, 0, -g), perceived by the otolith's DC gain 0.4
    np.testing.assert_allclose(parts["perceived"][:, 2], -0.4 * 9.80665, rtol=1e-12)
    summ = summarise_sums(s0[None], prep)
    np.testing.assert_allclose(summ["env_use"][0], 0.0, atol=0)


def test_assess_drive_of_a_cwa_is_assess(rec) -> None:
    a = assess(rec, "heliflight-r-baseline", PLATFORM, signals=False)
    b = assess_drive(rec, "heliflight-r-baseline", PLATFORM, signals=False)
    assert a.vmpe_nrmse_percent == b.vmpe_nrmse_percent


def test_cwa_file_with_family_key_round_trips(tmp_path) -> None:
    text = load_mts("heliflight-r-baseline").to_toml()
    p = tmp_path / "x.toml"
    p.write_text('family = "cwa"\n' + text)
    d = load_drive(p)
    assert isinstance(d, CwaDrive)
    np.testing.assert_array_equal(d.mts.to_params(), load_mts("heliflight-r-baseline")
                                  .to_params())
    d2 = d.with_values({"surge.k": 0.25})
    assert d2.value("surge.k") == 0.25 and d.value("surge.k") == 0.5


def test_bad_family_files_are_refused(tmp_path) -> None:
    p = tmp_path / "x.toml"
    p.write_text('family = "fuzzy"\n')
    with pytest.raises(TuningError, match="unknown MDA family 'fuzzy'"):
        load_drive(p)
    with pytest.raises(TuningError, match="unknown MTS or MDA preset"):
        load_drive("no-such-preset")


def test_family_presets_load_and_stay_inside_the_limits(rec, prep) -> None:
    """Every shipped family preset loads, and on a JSBSim hover keeps every limit (envelope
    and actuator stroke) below 1."""
    from cuetune.mda import list_drive_presets
    from cuetune.metrics import worst_margin

    names = list_drive_presets()
    assert {"heliflight-r-optimal", "heliflight-r-adaptive"} <= set(names)
    for name in names:
        d = load_drive(name)
        assert d.name == name and d.FAMILY != "cwa"
        s = evaluate(d, prep)
        use = worst_margin({k: v[None] for k, v in s.items()})[0]
        assert use < 1.0, (name, use)
        assert np.isfinite(s["vmpe_nrmse_percent"])
