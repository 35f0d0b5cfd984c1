"""One step function, three callers: batch, single and streaming agree (to 1e-12)."""

from __future__ import annotations

import numpy as np
import pytest
from physics_util import PLATFORM, level_record, run

from cuetune import kernel as K
from cuetune import metrics as M
from cuetune.tuning import TUNED_NAMES, load_mts

BASE = load_mts("heliflight-r-baseline")


def _flight(n: int = 3000, seed: int = 7) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    arr = level_record(n)
    t = arr["t"]
    for j in range(3):
        for w in rng.uniform(0.2, 4.0, 3):
            arr["f_cg"][:, j] += rng.uniform(0.1, 0.8) * np.sin(w * t + rng.uniform(0, 6))
            amp = rng.uniform(0.01, 0.08)
            ph = rng.uniform(0, 6)
            arr["omega"][:, j] += amp * np.sin(w * t + ph)
            arr["omega_dot"][:, j] += amp * w * np.cos(w * t + ph)
    return arr


def _candidates(p: int, seed: int = 0) -> list:
    rng = np.random.default_rng(seed)
    lo, hi = BASE.tuned_bounds()
    out = [BASE]
    for i in range(p - 1):
        mts = BASE.with_tuned(rng.uniform(lo, hi), name=f"c{i}")
        out.append(mts)
    # one with input limiters and a tilt acceleration limit on
    nl = out[-1].model_copy(update={
        "limits": out[-1].limits.model_validate(
            {"surge": {"kind": "smooth", "level_m_s2": 0.5},
             "roll": {"kind": "hard", "level_deg_s": 2.0}}),
        "tilt": out[-1].tilt.model_copy(update={"accel_limit_deg_s2": 5.0})})
    out.append(nl)
    return out


def test_batch_equals_single_equals_streaming() -> None:
    arr = _flight()
    prep, _ = run(arr, BASE)
    cands = _candidates(6)
    params = np.array([m.to_params() for m in cands])
    sums = K.evaluate_batch(params, prep)
    batch = M.summarise_sums(sums, prep)
    for i, mts in enumerate(cands):
        sig = K.run_single(mts.to_params(), prep)
        # metrics from the single run's signals with the published formulas
        sim = sig[:, K.O_PF:K.O_PF + 6]
        assert np.allclose(M.rmse(prep.perceived, sim), batch["rmse"][i], rtol=1e-12, atol=0)
        assert np.allclose(M.nrmse(prep.perceived, sim), batch["nrmse"][i], rtol=1e-12)
        assert np.allclose(M.pearson(prep.perceived, sim), batch["correlation"][i],
                           rtol=1e-11, atol=1e-12)
        assert np.allclose(sig[:, K.O_LEG:K.O_LEG + 6].max(axis=0), batch["leg_max"][i],
                           rtol=0, atol=1e-12)
        # streaming, one sample at a time
        stream = K.Streamer(mts.to_params(), prep)
        out = np.array([stream.step(prep.inputs[n, :3], prep.inputs[n, 3:6],
                                    prep.inputs[n, 6:9]) for n in range(prep.n)])
        assert np.max(np.abs(out - sig)) <= 1e-12 * max(1.0, np.max(np.abs(sig)))


def test_batch_is_independent_of_candidate_order_and_count() -> None:
    arr = _flight(1500, seed=3)
    prep, _ = run(arr, BASE)
    params = np.array([m.to_params() for m in _candidates(9, seed=5)])
    full = K.evaluate_batch(params, prep)
    perm = np.random.default_rng(0).permutation(len(params))
    shuffled = K.evaluate_batch(params[perm], prep)
    assert np.array_equal(full[perm], shuffled)
    one = K.evaluate_batch(params[3:4], prep)
    assert np.array_equal(one[0], full[3])


def test_nonlinear_settings_change_the_result_and_linear_switches_them_off() -> None:
    arr = _flight(2000, seed=11)
    prep, _ = run(arr, BASE)
    nl = _candidates(2)[-1]
    assert nl.nonlinear and not nl.linear().nonlinear
    a = K.run_single(nl.to_params(), prep)
    b = K.run_single(nl.linear().to_params(), prep)
    assert np.max(np.abs(a - b)) > 1e-3


def test_tuned_vector_round_trip() -> None:
    v = np.linspace(0.2, 1.7, len(TUNED_NAMES))
    assert np.allclose(BASE.with_tuned(v).tuned_vector(), v)
    assert PLATFORM.name == "heliflight-r"


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_kernel_rejects_non_finite_parameters(bad: float) -> None:
    p = BASE.to_params()
    p[1] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        K.check_params(p)


def test_every_metric_sum_matches_the_single_runs_signals() -> None:
    """Each metric slot of the batch recomputed with numpy from the single run's signals.

    The envelope and strokes are narrowed to the first candidate's motion (half its peaks; its legs'
    2 % and 97 % quantiles), so that its counts of samples beyond them are neither 0 nor all
    samples (they could not tell a defect otherwise).
    """
    import dataclasses

    arr = _flight(1500, seed=13)
    prep, _ = run(arr, BASE)
    cands = _candidates(4, seed=2)
    params = np.array([m.to_params() for m in cands])
    sig0 = K.run_single(params[0], prep)
    env = np.array(prep.envelope, dtype=float)
    span = np.abs(sig0[:, 0:18]).max(axis=0) * 0.5
    lo18, hi18 = -span, span
    for d in range(6):  # back from out order to (DOF, kind)
        for kind in range(3):
            j = (3 * kind + d) if d < 3 else (9 + 3 * kind + d - 3)
            env[d, kind] = (lo18[j], hi18[j])
    legs = sig0[:, K.O_LEG:K.O_LEG + 6]
    narrow = dataclasses.replace(prep, envelope=env, leg_min=np.quantile(legs, 0.02, axis=0),
                                 leg_max=np.quantile(legs, 0.97, axis=0),
                                 thresholds=np.full(6, 0.05))
    sums = K.evaluate_batch(params, narrow)
    for i, p in enumerate(params):
        sig = K.run_single(p, narrow)
        s, a = sig[:, K.O_PF:K.O_PF + 6], narrow.perceived
        e = a - s
        m = sums[i]
        tol = dict(rtol=1e-12, atol=1e-12)
        assert np.allclose(m[K.M_SSE:K.M_SSE + 6], (e * e).sum(axis=0), **tol)
        ds, da = s - s[0], a - a[0]
        assert np.allclose(m[K.M_S0:K.M_S0 + 6], s[0], **tol)
        assert np.allclose(m[K.M_SUM_S:K.M_SUM_S + 6], ds.sum(axis=0), **tol)
        assert np.allclose(m[K.M_SUM_SS:K.M_SUM_SS + 6], (ds * ds).sum(axis=0), **tol)
        assert np.allclose(m[K.M_SUM_AS:K.M_SUM_AS + 6], (da * ds).sum(axis=0), **tol)
        assert np.array_equal(m[K.M_N_THR:K.M_N_THR + 6], (np.abs(e) > 0.05).sum(axis=0))
        out = sig[:, 0:18]
        assert np.array_equal(m[K.M_ENV_MIN:K.M_ENV_MIN + 18], out.min(axis=0))
        assert np.array_equal(m[K.M_ENV_MAX:K.M_ENV_MAX + 18], out.max(axis=0))
        n_env = np.any((out < narrow.env_lo) | (out > narrow.env_hi), axis=1).sum()
        assert m[K.M_N_ENV] == n_env and (i > 0 or 0 < n_env < prep.n)
        lg = sig[:, K.O_LEG:K.O_LEG + 6]
        assert np.array_equal(m[K.M_LEG_MIN:K.M_LEG_MIN + 6], lg.min(axis=0))
        assert np.array_equal(m[K.M_LEG_MAX:K.M_LEG_MAX + 6], lg.max(axis=0))
        n_leg = np.any((lg < narrow.leg_min) | (lg > narrow.leg_max), axis=1).sum()
        assert m[K.M_N_LEG] == n_leg and (i > 0 or 0 < n_leg < prep.n)


def test_scoring_loop_without_counts_keeps_every_other_slot() -> None:
    """``evaluate_batch(counts=False)`` (the optimiser's loop) is a separately compiled copy of
    the lane loop: every slot but the counts equals the full loop's bit for bit (sums, minima,
    maxima: what a score is made of), the counts are NaN, not a plausible zero."""
    arr = _flight(1200, seed=5)
    prep, _ = run(arr, BASE)
    params = np.array([m.to_params() for m in _candidates(9, seed=4)])  # two blocks
    full = K.evaluate_batch(params, prep)
    score = K.evaluate_batch(params, prep, counts=False)
    other = np.setdiff1d(np.arange(K.N_METRIC), K.COUNT_SLOTS)
    assert np.array_equal(score[:, other], full[:, other])
    assert np.isnan(score[:, K.COUNT_SLOTS]).all()
    assert np.isfinite(full[:, K.COUNT_SLOTS]).all() and full[:, K.M_N_THR:K.M_N_THR + 6].any()
    a, b = M.summarise_sums(full, prep), M.summarise_sums(score, prep)
    assert np.array_equal(M.worst_margin(a), M.worst_margin(b))
    assert np.array_equal(a["vmpe_nrmse_percent"], b["vmpe_nrmse_percent"], equal_nan=True)


def test_several_records_in_one_call_equal_one_call_each() -> None:
    """:func:`K.evaluate_records` shares the threads between the records' blocks: each
    record's sums must equal its own :func:`K.evaluate_batch` bit for bit, in record order."""
    preps = [run(_flight(900, seed=s), BASE)[0] for s in (21, 22, 23)]
    params = np.array([m.to_params() for m in _candidates(10, seed=6)])  # 11: two blocks
    got = K.evaluate_records(params, preps, counts=False)
    assert len(got) == 3
    for prep, m in zip(preps, got, strict=True):
        assert np.array_equal(m, K.evaluate_batch(params, prep, counts=False), equal_nan=True)
    assert not np.array_equal(got[0], got[1], equal_nan=True)  # the records differ
