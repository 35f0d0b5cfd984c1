"""Coordinated adaptive washout (issue 22 item 3): with zero adaptation rates it is the CWA
(to 1e-12); its gains stay bounded under fuzzed input; the descent moves them the way its cost
says."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from physics_util import PLATFORM

from cuetune.assess import assess, prepare_record
from cuetune.errors import TuningError
from cuetune.frames import G0
from cuetune.mda import assess_drive, evaluate, load_drive
from cuetune.mda.adaptive import AdaptiveWashout
from cuetune.mda.cwa import CwaDrive
from cuetune.records import FlightRecord
from cuetune.tuning import load_mts

CH = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _record(amp: float = 1.0, duration_s: float = 20.0, rate_hz: float = 50.0,
            seed: int = 0) -> FlightRecord:
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * rate_hz) + 1) / rate_hz
    w = np.sin(np.pi * t / t[-1]) ** 2
    fr = rng.uniform(0.2, 2.5, size=6)
    ph = rng.uniform(0, 2 * np.pi, size=6)
    s = w[:, None] * np.sin(np.outer(t, fr) + ph)
    f = amp * np.array([2.0, 1.5, 2.0]) * s[:, :3] + np.array([0.0, 0.0, -G0])
    om = amp * np.array([0.15, 0.1, 0.12]) * s[:, 3:]
    return FlightRecord(t=t, f_cg=f, omega=om, omega_dot=np.gradient(om, t, axis=0),
                        name=f"synthetic-{seed}")


@pytest.mark.parametrize("preset", ["heliflight-r-baseline", "heliflight-r-phase1"])
def test_zero_adaptation_rates_is_the_cwa(preset, tmp_path) -> None:
    """Rates 0 (whatever the weights): the trajectory of the base MTS's CWA to 1e-12, and its
    VMPE (also with an input limiter and a tilt acceleration limit on)."""
    rec = _record(amp=2.0)
    prep = prepare_record(rec, PLATFORM)
    mts = load_mts(preset)
    lim = mts.model_copy(update={
        "limits": mts.limits.model_copy(update={
            "surge": mts.limits.surge or type(mts.limits).model_fields["surge"].annotation
            .__args__[0](kind="smooth", level_m_s2=1.5)}),
        "tilt": mts.tilt.model_copy(update={"accel_limit_deg_s2": 5.0})})
    for m in (mts, lim):
        path = m.save(tmp_path / f"{m.name}.toml")
        a = AdaptiveWashout({"wp_surge": 50.0, "w_delta": 3.0}, settings={"mts": str(path)})
        ta, tc = a.trajectory(prep), CwaDrive(mts=m).trajectory(prep)
        for k in ("pose", "rate", "accel"):
            np.testing.assert_allclose(getattr(ta, k), getattr(tc, k), rtol=0, atol=1e-12)
        assert evaluate(a, prep)["vmpe_nrmse_percent"] == pytest.approx(
            assess(rec, m, PLATFORM, signals=False).vmpe_nrmse_percent, abs=1e-10)


_FAST = dict(max_examples=15, deadline=None,
             suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@settings(**_FAST)
@given(amp=st.floats(0.01, 8.0), seed=st.integers(0, 10_000),
       rate_t=st.floats(0.0, 1e3), rate_r=st.floats(0.0, 1e5),
       wp=st.floats(0.0, 1e4), wd=st.floats(0.0, 100.0), dmax=st.floats(1.0, 5.0))
def test_gains_stay_bounded_under_fuzzed_input(amp, seed, rate_t, rate_r, wp, wd, dmax) -> None:
    """Any input amplitude (up to 8 times a hard manoeuvre), any rates up to far beyond the
    search bounds: every gain multiplier stays in [0, δ_max] and every output is finite."""
    rec = _record(amp=amp, duration_s=6.0, seed=seed)
    prep = prepare_record(rec, PLATFORM)
    vals = {**{f"rate_{c}": rate_t for c in CH[:3]}, **{f"rate_{c}": rate_r for c in CH[3:]},
            **{f"wp_{c}": wp for c in CH}, "w_delta": wd}
    o = AdaptiveWashout(vals, settings={"delta_max": dmax}).run(prep)
    assert np.all(np.isfinite(o))
    gains = o[:, 22:]
    assert gains.min() >= 0.0 and gains.max() <= dmax


def test_descent_lowers_a_gain_whose_excursion_is_costly() -> None:
    """A heavy surge displacement weight makes the surge gain fall below the base MTS's and
    the peak surge displacement shrink; with only the error term the gain rises (a larger
    gain reproduces more of the force the high-pass passes)."""
    prep = prepare_record(_record(amp=1.0), PLATFORM)
    base = CwaDrive(mts="heliflight-r-baseline").trajectory(prep)
    costly = AdaptiveWashout({"rate_surge": 0.1, "wp_surge": 100.0, "wv_surge": 0.0,
                              "w_delta": 0.0})
    o = costly.run(prep)
    assert o[:, 22].min() < 0.9
    assert np.abs(o[:, 0]).max() < 0.9 * np.abs(base.pose[:, 0]).max()
    greedy = AdaptiveWashout({"rate_surge": 1.0, "wp_surge": 0.0, "wv_surge": 0.0,
                              "w_delta": 0.0})
    assert greedy.run(prep)[:, 22].max() > 1.1


def test_adaptive_file_and_assess(tmp_path) -> None:
    p = tmp_path / "a.toml"
    p.write_text('family = "adaptive"\nname = "a"\n[parameters]\nrate_surge = 0.5\n'
                 '[settings]\nmts = "heliflight-r-baseline"\n')
    d = load_drive(p)
    assert isinstance(d, AdaptiveWashout) and d.value("rate_surge") == 0.5
    res = assess_drive(_record(), d, PLATFORM)
    assert res.to_dict()["mts"] == "a" and res.signals is not None
    assert np.isfinite(res.vmpe_nrmse_percent)
    p.write_text('family = "adaptive"\n[settings]\nmts = "no-such-mts"\n')
    with pytest.raises(TuningError, match="settings.mts"):
        load_drive(p)
    p.write_text('family = "adaptive"\n[settings]\ndelta_max = "big"\n')
    with pytest.raises(TuningError, match="settings.delta_max"):
        load_drive(p)
    p.write_text('family = "adaptive"\n[settings]\ndelta_max = 0.5\n')
    with pytest.raises(TuningError, match=r"delta_max = 0.5: give a number in \[1, 10\]"):
        load_drive(p)
