"""The achievable optimum U and the certified lower bound L (issues 15, 21): their pieces
against independent computations, their limiting cases, a closed-form case, the counterexample
of issue 21, and L <= VMPE(MTS) <= ... for random MTSs inside the limits."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from physics_util import PLATFORM
from scipy import sparse
from scipy.interpolate import BSpline
from typer.testing import CliRunner

from cuetune import kernel as K
from cuetune.assess import assess, prepare_record
from cuetune.cli import app
from cuetune.errors import CuetuneError
from cuetune.frames import G0, body_rates
from cuetune.ocp import bound, share_of_achievable_gain
from cuetune.ocp.chain import Trajectory, body_rate_derivative, head_stimulus, judge, mts_trajectory
from cuetune.ocp.lower import stimulus_bounds
from cuetune.ocp.problem import Grid, stimulus_jacobian
from cuetune.ocp.spline import basis_matrices
from cuetune.platform import DofLimits, Envelope
from cuetune.records import FlightRecord
from cuetune.scenarios import hover
from cuetune.tuning import load_mts

BASE = load_mts("heliflight-r-baseline")


def _window(t: np.ndarray, t_end: float) -> np.ndarray:
    """``sin²(π t / T)``: zero, with zero slope, at both ends."""
    return np.sin(np.pi * t / t_end) ** 2


def _rigid_body_record(duration_s: float = 10.0, rate_hz: float = 50.0,
                       scale: float = 1.0) -> FlightRecord:
    """An aircraft that translates and rotates smoothly and ends where and as it started.

    Pose of the c.g. ``x(t) = scale · A · w(t)² sin(ω t)`` with a ``sin²`` window ``w``; the
    record's specific force and rates come from the rigid-body kinematics of that motion
    (``head_stimulus`` with a zero lever arm), so a platform without limits can copy it.
    """
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    amp = scale * np.array([0.15, 0.1, 0.08, np.radians(3), np.radians(2.5), np.radians(4)])
    omega = 2 * np.pi * np.array([0.35, 0.5, 0.6, 0.3, 0.45, 0.25])
    win = _window(t, t[-1])
    dwin = np.pi / t[-1] * np.sin(2 * np.pi * t / t[-1])
    ddwin = 2 * (np.pi / t[-1]) ** 2 * np.cos(2 * np.pi * t / t[-1])
    # x = A w² sin(ωt): exact derivatives
    w2, dw2, ddw2 = win ** 2, 2 * win * dwin, 2 * (dwin ** 2 + win * ddwin)
    s, c = np.sin(np.outer(t, omega)), np.cos(np.outer(t, omega))
    x = amp * w2[:, None] * s
    xd = amp * (dw2[:, None] * s + w2[:, None] * omega * c)
    xdd = amp * (ddw2[:, None] * s + 2 * dw2[:, None] * omega * c - w2[:, None] * omega ** 2 * s)
    stim = head_stimulus(xdd[:, :3], x[:, 3:], xd[:, 3:], xdd[:, 3:], np.zeros(3), G0)
    wdot = body_rate_derivative(x[:, 3:], xd[:, 3:], xdd[:, 3:])
    return FlightRecord(t=t, f_cg=stim[:, :3], omega=stim[:, 3:], omega_dot=wdot,
                        name=f"rigid-body-x{scale:g}")


def _unlimited_platform():
    big = DofLimits(displacement=(-1e6, 1e6), velocity=(-1e6, 1e6), acceleration=(-1e6, 1e6))
    env = Envelope(**{d: big for d in ("surge", "sway", "heave", "roll", "pitch", "yaw")})
    hexa = dataclasses.replace(PLATFORM.hexapod, leg_min_m=np.full(6, 1e-6),
                               leg_max_m=np.full(6, 1e6), stroke_m=1e6 - 1e-6)
    return dataclasses.replace(PLATFORM, name="unlimited", envelope=env, hexapod=hexa)


# ------------------------------------------------------------------------------ the pieces
def test_spline_basis_matches_scipy_bspline() -> None:
    k, h = 7, 0.13
    rng = np.random.default_rng(3)
    coef = rng.normal(size=k + 3)
    knots = h * np.arange(-3, k + 4)
    ref = BSpline(knots, coef, 3)
    tau = np.linspace(0.0, k * h, 101)
    s0, s1, s2 = basis_matrices(tau, k, h)
    np.testing.assert_allclose(s0 @ coef, ref(tau), atol=1e-12)
    np.testing.assert_allclose(s1 @ coef, ref.derivative(1)(tau), atol=1e-10)
    np.testing.assert_allclose(s2 @ coef, ref.derivative(2)(tau), atol=1e-8)


def test_body_rate_derivative_is_the_derivative_of_body_rates() -> None:
    t = np.linspace(0, 2, 2001)
    e = np.column_stack([0.3 * np.sin(1.3 * t), 0.2 * np.cos(0.7 * t), 0.5 * np.sin(0.4 * t)])
    edd = np.column_stack([-0.3 * 1.69 * np.sin(1.3 * t), -0.2 * 0.49 * np.cos(0.7 * t),
                           -0.5 * 0.16 * np.sin(0.4 * t)])
    ed = np.column_stack([0.3 * 1.3 * np.cos(1.3 * t), -0.2 * 0.7 * np.sin(0.7 * t),
                          0.5 * 0.4 * np.cos(0.4 * t)])
    numeric = np.gradient(body_rates(e, ed), t, axis=0, edge_order=2)
    np.testing.assert_allclose(body_rate_derivative(e, ed, edd)[5:-5], numeric[5:-5],
                               atol=1e-6)


def test_forward_chain_reproduces_the_kernel_on_a_cwa_trajectory() -> None:
    """The bound's judge, fed the CWA's own platform motion, gives the kernel's perception,
    VMPE and stroke use: it is the same forward chain."""
    rec = hover(wind_kt=30.0, duration_s=10.0, rate_hz=50.0)
    prep = prepare_record(rec, PLATFORM)
    sums, sig = K.run(BASE.to_params(), prep)
    traj = mts_trajectory(BASE.to_params(), prep)
    np.testing.assert_array_equal(traj.accel[:, :3], sig[:, K.O_ACC:K.O_ACC + 3])
    j = judge(traj, prep, PLATFORM)
    np.testing.assert_allclose(j.perceived, sig[:, K.O_PF:K.O_PF + 6], atol=1e-9)
    a = assess(rec, BASE, PLATFORM, signals=False)
    assert j.vmpe_nrmse_percent == pytest.approx(a.vmpe_nrmse_percent, rel=1e-9)
    assert j.max_stroke_use == pytest.approx(float(np.max(a.summary["leg_use"])), rel=1e-9)


def test_linearised_stimulus_predicts_a_small_step() -> None:
    """Central-difference Jacobian of the head stimulus: a small step is predicted to second
    order (the error shrinks 100-fold when the step shrinks 10-fold)."""
    rng = np.random.default_rng(0)
    m = 50
    ref = Trajectory(pose=np.c_[np.zeros((m, 3)), rng.normal(0, 0.2, (m, 3))],
                     rate=rng.normal(0, 0.3, (m, 6)), accel=rng.normal(0, 1.0, (m, 6)))
    prep = prepare_record(_rigid_body_record(duration_s=2.0), PLATFORM)
    h0, jac = stimulus_jacobian(ref, prep)
    step = rng.normal(size=(m, 12))
    errs = []
    for eps in (1e-2, 1e-3):
        q = np.hstack([ref.accel[:, :3], ref.pose[:, 3:], ref.rate[:, 3:], ref.accel[:, 3:]])
        q1 = q + eps * step
        true = head_stimulus(q1[:, :3], q1[:, 3:6], q1[:, 6:9], q1[:, 9:], prep.r_z, G0)
        lin = h0 + eps * np.einsum("mij,mj->mi", jac, step)
        errs.append(np.max(np.abs(true - lin)))
    assert errs[1] < errs[0] / 50


def _equality_point(prob, coef_free: np.ndarray) -> np.ndarray:
    """The problem's variables with the correction ``coef_free`` and every other variable
    (stimulus, filter states, errors) solved from the zero-cone rows, which determine them."""
    from scipy.sparse.linalg import spsolve

    n_eq = sum(m for kind, m in prob.cones if kind == "zero")
    a_eq = prob.A.tocsr()[:n_eq]
    nc = prob.layout["coef"].stop
    x = np.zeros(prob.n_variables)
    x[:nc] = coef_free
    rest = spsolve(a_eq[:, nc:].tocsc(), prob.b[:n_eq] - a_eq[:, :nc] @ x[:nc])
    x[nc:] = rest
    return x


def test_quadratic_subproblem_touches_the_vmpe_at_the_reference_and_lies_above() -> None:
    """U's round subproblem (the quadratic majoriser): at the reference its value
    ``(½xᵀPx + qᵀx + const) / κ`` is the VMPE the forward chain judges there (the
    linearisation is exact at the reference); at perturbed corrections it is at least the
    linearised VMPE, which is the judged VMPE to second order of the perturbation."""
    from cuetune.ocp.problem import assemble, model_objective

    rec = hover(wind_kt=30.0, duration_s=2.0, rate_hz=25.0)
    prep = prepare_record(rec, PLATFORM)
    base = mts_trajectory(BASE.to_params(), prep)
    grid = Grid.build(prep.n, prep.dt, 1, "free")
    ref = np.random.default_rng(5).normal(0.0, 1e-4, (6, grid.n_segments + 3))
    jr = judge(grid.trajectory(ref, base), prep, PLATFORM)
    idx = np.flatnonzero(np.isfinite(jr.nrmse) & (np.ptp(prep.perceived, axis=0) > 0))
    from cuetune.metrics import exclusion_mask

    idx = idx[~exclusion_mask(prep.perceived, prep.thresholds)[idx]]
    at = jr.nrmse[idx]
    prob = assemble(prep, PLATFORM, grid, ref, None, "vmpe", base=base, margin=0.05,
                    majorise_at=at)
    assert prob.cones[-1][0] == "nonneg" and not any(k == "soc" for k, _ in prob.cones)
    kappa, const = prob.info["objective_scale"], prob.info["objective_constant"]

    def value(x: np.ndarray) -> float:
        return float(0.5 * x @ (prob.P @ x + sparse.triu(prob.P, 1).T @ x) + prob.q @ x
                     + const) / kappa

    x_ref = _equality_point(prob, ref.ravel())
    vmpe_ref = 100.0 * np.mean(jr.nrmse[idx])
    assert value(x_ref) == pytest.approx(vmpe_ref, rel=1e-8)
    lin_ref = np.sum(model_objective(prob, x_ref, prep) * prob.scale)
    assert lin_ref == pytest.approx(vmpe_ref, rel=1e-8)
    rng = np.random.default_rng(6)
    for eps in (1e-4, 1e-3):
        dz = rng.normal(0.0, eps, ref.shape)
        x = _equality_point(prob, (ref + dz).ravel())
        lin = np.sum(model_objective(prob, x, prep) * prob.scale)
        assert value(x) >= lin - 1e-12
        assert value(x) > lin + 1e-9  # away from ‖e‖ = δ the bound is strict
        jd = judge(grid.trajectory(ref + dz, base), prep, PLATFORM)
        assert abs(lin - 100.0 * np.mean(jd.nrmse[idx])) < 0.05 * abs(lin - vmpe_ref) + 1e-9


def test_quadratic_round_is_solved_again_after_a_failed_first_factorisation(monkeypatch) -> None:
    """A quadratic subproblem that Clarabel ends with NumericalError at its first iterations
    is solved again with the next attempt's scaling (prescaled or Clarabel's equilibration,
    the objective and the gap asked scaled alike), until one attempt is not such a failure;
    the seconds of all attempts are counted."""
    import cuetune.ocp.core as C
    from cuetune.ocp.solve import Solution

    calls = []

    def fake_solve(prob, threads=0, tolerance=None, gap_abs=None, prescale=False,
                   equilibrate=True):
        calls.append((float(prob.q[0]), gap_abs, prescale, equilibrate))
        fail = len(calls) < 3
        return Solution(x=np.zeros(2), status="NumericalError" if fail else "Solved",
                        objective=0.0, iterations=1 if fail else 9, seconds=1.5)

    monkeypatch.setattr(C, "solve", fake_solve)
    prob = C.ConicProblem(P=sparse.identity(2, format="csc"), q=np.array([2.0, 0.0]),
                          A=sparse.csc_matrix((0, 2)), b=np.zeros(0), cones=[], layout={},
                          axes=np.zeros(0, dtype=int), scale=np.zeros(0))
    sol = C._solve_quadratic(prob, 0)
    assert sol.status == "Solved" and sol.seconds == pytest.approx(4.5)
    ks = [k for _, _, k in C.ATTEMPTS]
    assert [c[0] for c in calls] == pytest.approx([2.0 * k for k in ks])
    assert [c[1] for c in calls] == pytest.approx([C.ROUND_GAP * k for k in ks])
    assert [c[2:] for c in calls] == [a[:2] for a in C.ATTEMPTS]


def test_kernel_and_spline_trajectories_are_in_the_lower_bound_class() -> None:
    """L's class of motions (cuetune.ocp.lower): the kernel's translational samples obey the
    trapezoidal relations exactly (Tustin), and a spline with a knot per sample obeys the
    velocity one exactly and the position one with x~ = x + dt² a / 12."""
    rec = hover(wind_kt=30.0, duration_s=4.0, rate_hz=50.0)
    prep = prepare_record(rec, PLATFORM)
    dt = prep.dt
    tr = mts_trajectory(BASE.with_tuned({"surge.k": 0.9, "sway.wn": 0.4}).to_params(), prep)
    x, v, a = tr.pose[:, :3], tr.rate[:, :3], tr.accel[:, :3]
    assert np.max(np.abs(a)) > 0.05  # it moves
    np.testing.assert_allclose(np.diff(v, axis=0), dt / 2 * (a[1:] + a[:-1]), atol=1e-13)
    np.testing.assert_allclose(np.diff(x, axis=0), dt / 2 * (v[1:] + v[:-1]), atol=1e-13)
    grid = Grid.build(prep.n, dt, 1, "free")
    coef = np.random.default_rng(1).normal(0.0, 1e-3, (6, grid.n_segments + 3))
    sp = grid.trajectory(coef)
    x, v, a = sp.pose, sp.rate, sp.accel
    np.testing.assert_allclose(np.diff(v, axis=0), dt / 2 * (a[1:] + a[:-1]), atol=1e-12)
    xt = x + dt * dt * a / 12.0
    np.testing.assert_allclose(np.diff(xt, axis=0), dt / 2 * (v[1:] + v[:-1]), atol=1e-12)
    # and the plain trapezoid does not hold for the spline: the x~ offset is needed
    assert np.max(np.abs(np.diff(x, axis=0) - dt / 2 * (v[1:] + v[:-1]))) > 1e-7


def test_stimulus_bounds_hold_on_random_poses() -> None:
    """|f − a| and |ω| of the true kinematics (head_stimulus) stay inside stimulus_bounds for
    poses, rates and accelerations drawn inside the envelope, corners included."""
    env = PLATFORM.envelope_array()
    rng = np.random.default_rng(4)
    m = 20000
    draw = [rng.uniform(env[:, k, 0], env[:, k, 1], (m, 6)) for k in range(3)]
    corner = [np.where(rng.random((m, 6)) < 0.5, env[:, k, 0], env[:, k, 1]) for k in range(3)]
    pose, rate, acc = (np.vstack([d, c]) for d, c in zip(draw, corner, strict=True))
    r_z = PLATFORM.kernel_arrays().r_z
    stim = head_stimulus(acc[:, :3], pose[:, 3:], rate[:, 3:], acc[:, 3:], r_z, G0)
    bnd = stimulus_bounds(env, r_z, G0)
    d = stim[:, :3] - acc[:, :3]
    assert np.all(d >= bnd["d_lo"]) and np.all(d <= bnd["d_hi"])
    assert np.all(np.abs(stim[:, 3:]) <= bnd["omega"])
    # not vacuous: the draws come near the bounds
    assert np.all(np.max(np.abs(stim[:, 3:]), axis=0) > 0.8 * bnd["omega"])
    assert np.max(d[:, 0]) > 0.5 * bnd["d_hi"][0]
    # the gravity terms alone (a platform that can only tilt, standing still at each pose):
    # the bounds are g sin θ_max, g sin φ_max and [-g, -g cos φ_max cos θ_max], reached
    tilt = env.copy()
    tilt[:3] = 0.0
    tilt[3:, 1:] = 0.0
    b2 = stimulus_bounds(tilt, r_z, G0)
    st = head_stimulus(np.zeros((m, 3)), draw[0][:, 3:], np.zeros((m, 3)), np.zeros((m, 3)),
                       r_z, G0)
    fm, tm = np.max(np.abs(env[3:5, 0]), axis=1)
    np.testing.assert_allclose(b2["d_hi"], [G0 * np.sin(tm), G0 * np.sin(fm),
                                            -G0 * np.cos(fm) * np.cos(tm)], rtol=1e-12)
    np.testing.assert_allclose(b2["d_lo"], [-G0 * np.sin(tm), -G0 * np.sin(fm), -G0],
                               rtol=1e-12)
    assert np.all(st[:, :3] >= b2["d_lo"]) and np.all(st[:, :3] <= b2["d_hi"])
    assert np.all(np.abs(b2["omega"]) == 0.0)


def test_share_of_achievable_gain() -> None:
    assert share_of_achievable_gain(30.0, 20.0, 10.0) == pytest.approx(0.5)
    assert share_of_achievable_gain(30.0, 10.0, 10.0) == pytest.approx(1.0)
    assert share_of_achievable_gain(30.0, 35.0, 10.0) == pytest.approx(-0.25)
    assert np.isnan(share_of_achievable_gain(10.0, 12.0, 10.0))




# ------------------------------------------------------------------------ U and L: records
def _sine_record(freq_hz: float, amp: float, duration_s: float, rate_hz: float,
                 axis: int = 0) -> FlightRecord:
    """A level aircraft whose specific force on one body axis is ``amp sin(2π f t)``."""
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    f = np.zeros((t.size, 3))
    f[:, 2] = -G0
    f[:, axis] += amp * np.sin(2 * np.pi * freq_hz * t)
    z = np.zeros((t.size, 3))
    return FlightRecord(t=t, f_cg=f, omega=z, omega_dot=z, name=f"sine-{freq_hz:g}hz")


def _locked_platform(free: dict[str, DofLimits] | None = None):
    """Heliflight-R's hexapod with every DOF locked (limits 1e-9) but those in ``free``."""
    tiny = DofLimits(displacement=(-1e-9, 1e-9), velocity=(-1e-9, 1e-9),
                     acceleration=(-1e-9, 1e-9))
    lim = {d: tiny for d in ("surge", "sway", "heave", "roll", "pitch", "yaw")}
    lim.update(free or {})
    return dataclasses.replace(PLATFORM, name="locked", envelope=Envelope(**lim))


def _small_platform(factor: float):
    """Heliflight-R with every envelope limit scaled by ``factor`` (same hexapod)."""
    env = PLATFORM.envelope
    small = {d: DofLimits(*(tuple(factor * v for v in getattr(env[d], k))
                            for k in ("displacement", "velocity", "acceleration")))
             for d in ("surge", "sway", "heave", "roll", "pitch", "yaw")}
    return dataclasses.replace(PLATFORM, name=f"small-x{factor:g}", envelope=Envelope(**small))


CWA_K1 = BASE.with_tuned({"surge.k": 1.0, "surge.wn": 0.3}, name="cwa-k1-wn0.3")


def test_counterexample_of_issue_21() -> None:
    """12 Hz surge specific force of 0.5 m/s² on an unlimited platform: U from the baseline
    alone beats the CWA with k = 1, wn = 0.3 (it needs the record's bandwidth, not 20 Hz
    knots), U from both is at most both, L is at most U, and both are 0 within 0.05 %."""
    rec = _sine_record(12.0, 0.5, 2.0, 100.0)
    plat = _unlimited_platform()
    v_base = assess(rec, BASE, plat, axes=["surge"], signals=False).vmpe_nrmse_percent
    v_cwa = assess(rec, CWA_K1, plat, axes=["surge"], signals=False).vmpe_nrmse_percent
    assert v_cwa < v_base
    alone = bound(rec, plat, axes=["surge"], compute_lower=False)
    assert alone.start_mts == BASE.name
    assert alone.optimum_vmpe_nrmse_percent < min(0.05, v_cwa)
    res = bound(rec, plat, axes=["surge"], mts=CWA_K1)
    assert res.start_mts == CWA_K1.name  # the better start
    assert res.within_limits
    assert res.optimum_value <= min(v_cwa, v_base) and res.optimum_value < 0.05
    assert 0.0 <= res.lower_bound_value <= res.optimum_value + 1e-9
    assert res.lower.duality_gap <= 1e-6
    c = res.comparison
    assert c["mts_value"] == pytest.approx(v_cwa, rel=1e-9)
    assert 0.0 <= c["share_of_achievable_gain"] <= 1.0
    assert c["gap_to_lower_bound"] == pytest.approx(v_cwa - res.lower_bound_value)


def test_unlimited_platform_gives_zero_for_both() -> None:
    """A platform without limits copies a rigid-body motion on all six axes: U and L are 0
    within 0.05 %, the baseline CWA far above."""
    plat = _unlimited_platform()
    rec = _rigid_body_record(duration_s=4.0, rate_hz=25.0)
    res = bound(rec, plat, max_rounds=3)
    assert res.within_limits
    assert res.optimum_vmpe_nrmse_percent < 0.05
    assert 0.0 <= res.lower_bound_value < 0.05
    assert assess(rec, BASE, plat, signals=False).vmpe_nrmse_percent > 5.0


def test_closed_form_one_axis_sinusoid_with_a_displacement_limit() -> None:
    """Surge alone (every other DOF locked), the aircraft ``A sin ωt`` on surge, the objective
    the surge NRMSE. Displacement limit 0 (locked too): the optimum is the platform at rest,
    NRMSE = rms(p)/range(p) of the aircraft's perceived signal p, computed here with
    scipy.signal on the otolith's transfer function; L and U both equal it. Limit X with
    ``X ω² = A/2``: the sinusoid ``x = −X sin ωt`` leaves half the error, so the optimum is at
    most half the rest value (by linearity of the perception, exactly half), and L ≤ U ≤ it."""
    from scipy import signal

    from cuetune.perception import otolith_telban_cardullo

    amp, f_hz, rate = 1.0, 0.5, 50.0
    rec = _sine_record(f_hz, amp, 8.0, rate)
    oto = otolith_telban_cardullo()
    prep = prepare_record(rec, PLATFORM)
    p = prep.perceived[:, 0]
    # the target, independently: scipy's continuous-time simulation of Eqn 6
    _, y, _ = signal.lsim((oto.num, oto.den), amp * np.sin(2 * np.pi * f_hz * rec.t), rec.t)
    np.testing.assert_allclose(p, y, atol=0.01 * np.ptp(y))
    rest = 100.0 * np.sqrt(np.mean(y ** 2)) / np.ptp(y)
    locked = bound(rec, _locked_platform(), axes=["surge"], max_rounds=2)
    assert locked.lower_bound_value == pytest.approx(rest, rel=0.01)
    assert locked.optimum_value == pytest.approx(rest, rel=0.01)
    assert locked.optimum_value - locked.lower_bound_value < 1e-6 * rest
    w = 2 * np.pi * f_hz
    x_lim = 0.5 * amp / w ** 2
    surge = DofLimits(displacement=(-x_lim, x_lim), velocity=(-1.0, 1.0),
                      acceleration=(-5.0, 5.0))
    half = bound(rec, _locked_platform({"surge": surge}), axes=["surge"], margin=0.0,
                 max_rounds=4)
    assert half.within_limits
    assert half.lower_bound_value <= half.optimum_value + 1e-9
    assert half.optimum_value <= 0.5 * rest * 1.001
    # the displacement limit binds in L too, and here L is tight: the relaxation is exact
    # for one translational axis without rotation but for the small position offset σ
    assert half.optimum_value - half.lower_bound_value < 0.05 * half.optimum_value


def test_lower_bound_and_optimum_rise_as_the_platform_shrinks() -> None:
    """Heliflight-R's envelope scaled down step by step: L never falls (the relaxations nest)
    and U never falls: swept from the smallest platform up, each U starts from the smaller
    platform's U as well, which is inside the larger platform's limits too."""
    rec = hover(wind_kt=30.0, duration_s=3.0, rate_hz=25.0)
    lows, ups, prev = [], [], None
    for factor in (0.01, 0.05, 0.2, 1.0):
        res = bound(rec, _small_platform(factor), max_rounds=2, start_trajectory=prev)
        assert res.within_limits
        lows.append(res.lower_bound_value)
        ups.append(res.optimum_value)
        assert res.lower_bound_value <= res.optimum_value + 1e-9
        assert res.optimum_value <= res.start_value + 1e-12
        prev = res.trajectory
    assert all(a >= b - 1e-6 for a, b in zip(lows, lows[1:], strict=False)), lows
    assert all(a >= b - 1e-9 for a, b in zip(ups, ups[1:], strict=False)), ups
    assert lows[0] > lows[-1] + 1.0 and ups[0] > ups[-1] + 1.0
    # how tight (docs/bound.md): with rotations free the relaxation is loose where the limits
    # bind, U − L a good part of U on the smallest platforms (18 % and 59 % of U since U's
    # line search keeps the largest step inside the limits; 24 % and 59 % before); both near
    # 0 at full size
    assert all(u - lo > 0.15 * u for u, lo in zip(ups[:2], lows[:2], strict=True))
    assert ups[-1] < 0.05 and lows[-1] < 0.05


def test_contraction_stop_predicts_the_rest_of_a_geometric_series() -> None:
    """Gains 10 then 1 contract by 0.1: the further gain predicted is 1·0.1/0.9 = 1/9; the
    rounds stop when that is at most ``stall`` of the 11 gained, not when the gains grow or
    a round gained nothing before."""
    from cuetune.ocp.core import _contraction_stop

    assert not _contraction_stop([10.0, 1.0], 11.0, (1 / 9) / 11 * 0.999)
    assert _contraction_stop([10.0, 1.0], 11.0, (1 / 9) / 11 * 1.001)
    assert not _contraction_stop([1.0, 2.0], 3.0, 1.0)
    assert not _contraction_stop([0.0, 1.0], 1.0, 1.0)
    assert not _contraction_stop([1.0], 1.0, 1.0)
    # the geometric series itself: after gains 10, 1 the rest 0.1 + 0.01 + ... is 1/9
    assert sum(10.0 * 0.1 ** k for k in range(2, 60)) == pytest.approx(1 / 9)


def test_line_search_takes_the_largest_step_inside_the_limits() -> None:
    """Surge alone with a displacement limit: a step that overshoots the limit by 4 % is cut
    back to the largest step inside it (found here independently on a fine grid of steps),
    not to half of it, and that step is inside the limits and better than half a step."""
    from cuetune.ocp.core import _line_search, _Search

    x_lim = 0.1
    surge = DofLimits(displacement=(-x_lim, x_lim), velocity=(-1.0, 1.0),
                      acceleration=(-5.0, 5.0))
    plat = _locked_platform({"surge": surge})
    rec = _sine_record(0.5, 1.0, 4.0, 50.0)
    prep = prepare_record(rec, plat)
    grid = Grid.build(prep.n, prep.dt, 1, "free")
    idx = np.array([0])
    search = _Search(prep, plat, grid, Trajectory(*(np.zeros((prep.n, 6)),) * 3), ("surge",),
                     idx, np.array([100.0]), "vmpe", 1.0)
    # the correction: x ≈ -1.04 X sin(ωt) (spline coefficients the sinusoid at the knots),
    # towards the copy of the aircraft's surge, -(A/ω²) sin(ωt), A/ω² ≈ 1.01 X
    s0 = grid.samples[0].toarray()
    coef = np.zeros((6, grid.n_segments + 3))
    coef[0] = -1.04 * x_lim * np.sin(np.pi * prep.dt * (np.arange(grid.n_segments + 3) - 1))
    ref = grid.zero()
    best0 = search.evaluate(ref)
    from cuetune.ocp.core import _Optimum

    best = _Optimum(best0[0], ref, best0[1])
    taken, v_full, j_full, new = _line_search(search, ref, coef, best, (0.0, 0.0))
    assert not search.inside(j_full)
    alphas = np.linspace(0.0, 1.0, 20001)
    peak = np.max(np.abs(s0 @ coef[0]))
    grid_best = alphas[alphas * peak <= x_lim][-1]  # envelope only: the strokes are far
    assert grid_best == pytest.approx(1 / 1.04, abs=1e-3)
    assert grid_best - 2.0 ** -10 - 1e-4 <= taken <= grid_best + 1e-4
    assert new is not None and search.inside(new.judgement)
    assert new.value < search.evaluate(0.5 * coef)[0] < best.value


def _random_mtss(rng: np.random.Generator, count: int) -> list:
    """``count`` MTSs, tuned coefficients drawn uniformly inside the optimiser's default
    bounds (log-uniform for the frequencies)."""
    from cuetune.tuning import DEFAULT_BOUNDS, TUNED_NAMES

    out = []
    for i in range(count):
        vals = {}
        for name in TUNED_NAMES:
            lo, hi = DEFAULT_BOUNDS[name]
            vals[name] = (float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
                          if name.endswith(".wn") else float(rng.uniform(lo, hi)))
        out.append(BASE.with_tuned(vals, name=f"random-{i}"))
    return out


@pytest.fixture(scope="module")
def fuzz_records() -> list[FlightRecord]:
    """A hover, the last 8 s of a deck landing (the touchdown), both on all six axes, and the
    12 Hz surge case on surge (its other axes are constant: their range is rounding noise)."""
    from cuetune.scenarios import deck_landing

    deck = deck_landing(25.0, seed=0, rate_hz=25.0)
    return [(hover(wind_kt=35.0, duration_s=5.0, rate_hz=25.0, seed=2), None),
            (deck.slice(deck.t[-1] - 8.0, deck.t[-1]), None),
            (_sine_record(12.0, 0.5, 2.0, 100.0), ["surge"])]


def test_fuzz_lower_bound_below_every_mts_and_optimum_below_its_start(fuzz_records) -> None:
    """Random MTSs inside the limits (at least 50 over the records, one kernel batch per
    record): L <= VMPE(MTS) every time; U started from one of them (against the baseline)
    is at most its VMPE and the baseline's."""
    from cuetune.metrics import summarise_sums, worst_margin

    rng = np.random.default_rng(21)
    inside_total = 0
    for rec, axes in fuzz_records:
        prep = prepare_record(rec, PLATFORM)
        mtss = _random_mtss(rng, 64)
        summ = summarise_sums(K.evaluate_batch(np.array([m.to_params() for m in mtss]), prep),
                              prep, axes)
        inside = np.flatnonzero(worst_margin(summ) <= 1.0)
        vmpe = summ["vmpe_nrmse_percent"][inside]
        assert vmpe.size >= 12, rec.name
        inside_total += vmpe.size
        # U from the first random MTS inside the limits at the optimiser's 5 % margin
        at_margin = [i for i in inside if worst_margin(summ)[i] <= 0.95]
        pick = mtss[at_margin[0]]
        res = bound(rec, PLATFORM, axes=axes, mts=pick, max_rounds=2)
        low = res.lower_bound_value
        assert np.isfinite(low) and res.lower.duality_gap < 1e-6
        assert np.all(low <= vmpe + 1e-9), (rec.name, low, vmpe.min())
        c = res.comparison
        assert c["mts_vmpe_nrmse_percent"] == pytest.approx(
            summ["vmpe_nrmse_percent"][at_margin[0]], rel=1e-9)
        assert res.within_limits
        assert res.optimum_value <= c["mts_value"] + 1e-12
        if c["start_within_limits"]:
            assert res.optimum_value <= c["start_value"] + 1e-12
        assert low <= res.optimum_value + 1e-9
    assert inside_total >= 50


def test_too_short_record_is_refused() -> None:
    rec = _rigid_body_record(duration_s=0.06)
    with pytest.raises(CuetuneError, match="too short"):
        bound(rec, PLATFORM, ends="rest")


def test_cli_bound_writes_json_with_true_names_and_signals(tmp_path) -> None:
    path = tmp_path / "rec.csv"
    _rigid_body_record(duration_s=4.0, rate_hz=25.0).save(path)
    out, sig = tmp_path / "b.json", tmp_path / "b.csv"
    r = CliRunner().invoke(app, ["bound", str(path), "--axes", "surge,sway,heave",
                                 "--objective", "rmse", "--json", str(out), "--rounds", "2",
                                 "--signals", str(sig), "--mts", "heliflight-r-baseline"])
    assert r.exit_code == 0, r.output
    assert "lower bound" in r.output and "achievable optimum" in r.output.lower()
    d = json.loads(out.read_text())["bounds"][0]
    assert d["within_limits"] and d["objective"] == "rmse"
    assert d["axes_in_objective"] == ["surge", "sway", "heave"]
    assert d["lower_bound_vmpe_nrmse_percent"] is None  # the objective is an RMSE
    c = d["comparison"]
    assert d["lower_bound_objective"] <= d["optimum_objective"] <= c["start_value"]
    assert c["gap_to_lower_bound"] == pytest.approx(c["mts_value"] - d["lower_bound_objective"])
    assert set(c) >= {"share_of_achievable_gain", "gap_to_lower_bound"}
    assert "bound_vmpe_nrmse_percent" not in d and "bound_objective" not in d
    assert "pos_surge_m" in sig.read_text().splitlines()[0]
    vm = tmp_path / "v.json"
    r = CliRunner().invoke(app, ["bound", str(path), "--lower-only", "--json", str(vm)])
    assert r.exit_code == 0, r.output
    d = json.loads(vm.read_text())["bounds"][0]
    assert d["optimum_vmpe_nrmse_percent"] is None
    assert d["lower_bound_vmpe_nrmse_percent"] == pytest.approx(d["lower_bound_objective"])
    bad = CliRunner().invoke(app, ["bound", str(path), "--objective", "rmse"])
    assert bad.exit_code == 2 and "one channel" in bad.output


def test_study_report_gets_optimum_and_lower_bound_bars() -> None:
    """``add_bounds`` puts each condition's U and L into the study, L <= U <= every MTS
    there, and the VMPE figure gains an "achievable optimum" and a "lower bound" group."""
    from cuetune.report.figures import LOWER_BOUND_LABEL, OPTIMUM_LABEL, plot_metric_bars
    from cuetune.study import add_bounds, run_study

    rec = _rigid_body_record(duration_s=4.0, rate_hz=25.0)
    result = run_study([rec], [BASE], PLATFORM, record_labels=["rigid"])
    ups, lows = add_bounds(result, max_rounds=2)
    assert set(ups) == set(lows) == {"rigid"}
    assert lows["rigid"] <= ups["rigid"] <= result.metrics["vmpe_nrmse_percent"].min()
    fig = plot_metric_bars(result, "vmpe_nrmse_percent", "VMPE [%]", "VMPE")
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert labels[-2:] == [OPTIMUM_LABEL, LOWER_BOUND_LABEL] and len(labels) == 3
