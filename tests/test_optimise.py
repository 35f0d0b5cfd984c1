"""The optimiser and the ladder: limiting cases with known answers, constraints, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from physics_util import PLATFORM, multisine_record

from cuetune.assess import assess
from cuetune.errors import CuetuneError
from cuetune.optimise import free_names, ladder, make_problem, optimise
from cuetune.platform import DofLimits, Envelope
from cuetune.records import FlightRecord
from cuetune.tuning import DEFAULT_BOUNDS, load_mts

BASE = load_mts("heliflight-r-baseline")


def _record(duration_s: float = 20.0, seed: int = 0, scale: float = 1.0,
            dt: float = 0.01) -> FlightRecord:
    """:func:`physics_util.multisine_record`, named ``synthetic-SEED``."""
    return multisine_record(duration_s, seed, scale, dt, name=f"synthetic-{seed}")


def _limits(big: float) -> DofLimits:
    return DofLimits(displacement=(-big, big), velocity=(-big, big), acceleration=(-big, big))


def _unlimited_platform():
    env = Envelope(**{d: _limits(1e6) for d in ("surge", "sway", "heave", "roll", "pitch",
                                                 "yaw")})
    hexa = dataclasses.replace(PLATFORM.hexapod, leg_min_m=np.full(6, 1e-6),
                               leg_max_m=np.full(6, 1e6), stroke_m=1e6 - 1e-6)
    return dataclasses.replace(PLATFORM, name="unlimited", envelope=env, hexapod=hexa)


def _tight_heave_platform(limit_m: float):
    env = dataclasses.replace(PLATFORM.envelope, heave=DofLimits(
        displacement=(-limit_m, limit_m), velocity=PLATFORM.envelope.heave.velocity,
        acceleration=PLATFORM.envelope.heave.acceleration))
    return dataclasses.replace(PLATFORM, name="tight-heave", envelope=env)


def test_unlimited_platform_drives_gains_to_one_and_frequencies_down() -> None:
    rec = _record()
    free = ["translational", "rotational", "tilt"]
    res = optimise([rec], BASE.linear(), _unlimited_platform(), budget=3000, seed=1, free=free)
    best = res.best
    for ch in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        c = best.channel(ch)
        assert c.k > 0.95, (ch, c.k)
        assert c.wn < 1.3 * DEFAULT_BOUNDS[f"{ch}.wn"][0], (ch, c.wn)
    # tilt can only add a false cue when the translation is reproduced
    assert best.tilt.pitch.k < 0.1 and best.tilt.roll.k < 0.1
    # the known answer is the corner of the box: unit gains, lowest frequencies, no tilt
    corner = {f"{c}.k": 1.0 for c in ("surge", "sway", "heave", "roll", "pitch", "yaw")}
    corner.update({f"{c}.wn": DEFAULT_BOUNDS[f"{c}.wn"][0]
                   for c in ("surge", "sway", "heave", "roll", "pitch", "yaw")})
    corner.update({"tilt_pitch.k": 0.0, "tilt_roll.k": 0.0})
    ref = assess(rec, BASE.linear().with_tuned(corner), _unlimited_platform(), signals=False)
    vmpe = res.after[0].vmpe_nrmse_percent
    assert vmpe <= 1.02 * ref.vmpe_nrmse_percent
    # towards 0: what is left is the fixed 3rd-order pole wb (0.1 rad/s in all six channels)
    # and the lowest break frequency
    assert vmpe < 0.25 * res.before[0].vmpe_nrmse_percent


def test_tight_envelope_puts_the_optimum_on_the_active_limit() -> None:
    rec = _record(scale=2.0)
    plat = _tight_heave_platform(0.1)
    res = optimise([rec], BASE.linear().with_tuned({"heave.k": 0.05}), plat, budget=200,
                   seed=0, free="heave.k", margin=0.0)
    use = res.after[0].summary["env_use"][2, 0]  # heave displacement
    assert 0.97 <= use <= 1.0
    assert res.after[0].within_limits
    # and with a margin the optimum sits on the reduced limit
    res = optimise([rec], BASE.linear().with_tuned({"heave.k": 0.05}), plat, budget=200,
                   seed=0, free="heave.k", margin=0.2)
    use = res.after[0].summary["env_use"][2, 0]
    assert 0.77 <= use <= 0.8


def test_same_seed_same_result_and_seeds_agree() -> None:
    rec = _record(12.0, seed=2)
    kw = dict(budget=1500, free=["gains"])
    a = optimise([rec], BASE, PLATFORM, seed=3, **kw)
    b = optimise([rec], BASE, PLATFORM, seed=3, **kw)
    assert np.array_equal(a.best.tuned_vector(), b.best.tuned_vector())
    c = optimise([rec], BASE, PLATFORM, seed=4, **kw)
    va, vc = a.after[0].vmpe_nrmse_percent, c.after[0].vmpe_nrmse_percent
    assert abs(va - vc) / va < 0.02
    # the start is always in the search: the result is never worse than the start
    assert va <= a.before[0].vmpe_nrmse_percent + 1e-9


def test_cmaes_also_improves_and_stays_feasible() -> None:
    rec = _record(12.0, seed=5)
    res = optimise([rec], BASE, PLATFORM, method="cmaes", budget=1200, seed=0)
    assert res.after[0].within_limits
    assert res.after[0].vmpe_nrmse_percent < res.before[0].vmpe_nrmse_percent
    assert list(res.history.columns)[:3] == ["evaluations", "seconds", "best_score"]
    assert res.history["best_score"].is_monotonic_decreasing


def test_robust_max_bounds_every_record() -> None:
    recs = [_record(10.0, seed=s) for s in (6, 7)]
    res = optimise(recs, BASE, PLATFORM, budget=800, seed=0, robust="max", free="gains")
    worst = max(a.vmpe_nrmse_percent for a in res.after)
    mean_res = optimise(recs, BASE, PLATFORM, budget=800, seed=0, robust="mean",
                        free="gains")
    assert worst <= max(a.vmpe_nrmse_percent for a in mean_res.after) + 1e-6


def test_infeasible_problem_names_the_limit() -> None:
    rec = _record(10.0, scale=3.0)
    plat = _tight_heave_platform(1e-5)
    with pytest.raises(CuetuneError, match="heave displacement"):
        optimise([rec], BASE, plat, budget=100, free="surge.k", polish=False)


def test_bad_input() -> None:
    rec = _record(5.0)
    with pytest.raises(CuetuneError, match="no records"):
        optimise([], BASE, PLATFORM, budget=10)
    with pytest.raises(CuetuneError, match="budget"):
        optimise([rec], BASE, PLATFORM, budget=0)
    with pytest.raises(CuetuneError, match="outside its bounds"):
        optimise([rec], BASE.with_tuned({"surge.wn": 9.0}), PLATFORM, budget=10)
    with pytest.raises(CuetuneError, match="min 0.9 > max 0.2"):
        optimise([rec], BASE, PLATFORM, budget=10, bounds={"surge.k": (0.9, 0.2)})
    with pytest.raises(CuetuneError, match="unknown method"):
        optimise([rec], BASE, PLATFORM, method="annealing", budget=10)
    with pytest.raises(CuetuneError, match="unknown objective"):
        optimise([rec], BASE, PLATFORM, objective="fun", budget=10)
    with pytest.raises(CuetuneError, match="--free"):
        free_names("wings")
    with pytest.raises(CuetuneError, match="rmse-rotational needs"):
        optimise([rec], BASE, PLATFORM, objective="rmse-rotational", axes=["surge"], budget=10)


def test_records_at_different_rates_are_resampled_and_said() -> None:
    said: list[str] = []
    a = _record(5.0, dt=0.01)
    b = _record(5.0, seed=1, dt=0.02)
    prob = make_problem([a, b], BASE, PLATFORM, warn=said.append)
    assert [p.dt for p in prob.preps] == pytest.approx([0.01, 0.01])
    assert len(said) == 1 and "resampled from 50 Hz to 100 Hz" in said[0]


def test_free_names_groups() -> None:
    assert len(free_names("all")) == 16
    assert free_names("gains") == [n for n in free_names("all") if n.endswith(".k")]
    assert free_names(["surge", "tilt_roll.wn"]) == ["surge.k", "surge.wn", "tilt_roll.wn"]


def test_ladder_is_evenly_spaced_feasible_and_monotone() -> None:
    recs = [_record(10.0, seed=s, scale=1.5) for s in (8, 9)]
    sets, table, res = ladder(recs, BASE, PLATFORM, rungs=4, budget=800, seed=0)
    assert [m.name for m in sets] == ["benign", "intermediate", "responsive", "optimised"]
    assert np.allclose(sets[0].tuned_vector(), BASE.tuned_vector())
    assert np.allclose(sets[-1].tuned_vector(), res.best.tuned_vector())
    v = table["objective"].to_numpy()
    assert np.all(np.diff(v) < 0)
    step = (v[-1] - v[0]) / 3
    # every rung within 2 % of a step of its evenly spaced target (the promise, typed here)
    assert np.abs(v - (v[0] + step * np.arange(4))).max() <= 0.02 * abs(step)
    assert (table["worst_limit_use_percent"] <= 100.0 + 1e-9).all()


def test_pruned_scoring_equals_the_full_one_where_it_runs_and_only_drops_infeasible() -> None:
    """The search's pruned scoring (``evaluate(z, prune=True)``): a candidate beyond the limits
    on the first record is not run on the others. Checked against the full evaluation of the
    same candidates: every candidate run everywhere has the same score bit for bit; every
    pruned one is infeasible in the full evaluation too, with a penalty no larger."""
    recs = [_record(10.0, seed=s, scale=sc) for s, sc in ((0, 1.0), (1, 3.0), (2, 0.5))]
    prob = make_problem(recs, BASE, PLATFORM)
    z = np.random.default_rng(3).random((48, prob.dim))
    full = prob.evaluate(z)
    for _ in range(2):  # the second call runs on the record found most often beyond first
        part = prob.evaluate(z, prune=True)
    pruned = part["pruned"]
    assert 0 < pruned.sum() < len(z)  # the case tests something both ways
    assert prob._prune_order()[0] == 1  # the 3x record: the most candidates go beyond on it
    kept = ~pruned
    for key in ("score", "objective", "use", "feasible"):
        np.testing.assert_array_equal(part[key][kept], full[key][kept], err_msg=key)
    assert not full["feasible"][pruned].any()
    assert np.all(part["score"][pruned] <= full["score"][pruned])
    assert np.all(part["score"][pruned] > full["score"][full["feasible"]].max())
    # a limit quantile decides on more than the worst record: nothing is pruned then
    probq = make_problem(recs, BASE, PLATFORM, limit_quantile=0.5)
    assert not probq.evaluate(z, prune=True)["pruned"].any()
