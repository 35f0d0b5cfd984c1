"""The model predictive cueing family (issue 22, item 4): its model against independent
computations (scipy's and the forward chain's), tracking on an unlimited platform with a
perfect prediction, and the limits under fuzzed and saturating input, judged by the forward
chain (:func:`cuetune.ocp.chain.judge`) exactly as the CWA is."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from physics_util import PLATFORM, multisine_record
from scipy.signal import dlsim

from cuetune import kernel as K
from cuetune.assess import prepare_record
from cuetune.errors import TuningError
from cuetune.frames import G0
from cuetune.mda import mpc_model as M
from cuetune.mda import mpc_step as S
from cuetune.mda.mpc import MpcDrive
from cuetune.ocp.chain import head_stimulus, judge
from cuetune.perception import CANAL, OTOLITH
from cuetune.platform import DofLimits, Envelope
from cuetune.records import FlightRecord

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _unlimited_platform():
    big = DofLimits(displacement=(-1e3, 1e3), velocity=(-1e3, 1e3), acceleration=(-1e3, 1e3))
    env = Envelope(**{d: big for d in DOFS})
    hexa = dataclasses.replace(PLATFORM.hexapod, leg_min_m=np.full(6, 1e-6),
                               leg_max_m=np.full(6, 1e6), stroke_m=1e6 - 1e-6)
    return dataclasses.replace(PLATFORM, name="unlimited", envelope=env, hexapod=hexa)


def fuzz_record(seed: int, duration_s: float = 12.0, dt: float = 0.01) -> FlightRecord:
    """Saturating input: random steps held 0.1-1.5 s of up to 25 m/s² specific force and
    2 rad/s rates on every axis, white noise on top."""
    rng = np.random.default_rng(seed)
    n = int(duration_s / dt) + 1
    f = np.zeros((n, 3))
    f[:, 2] = -G0
    om = np.zeros((n, 3))
    k = 0
    while k < n:
        hold = int(rng.integers(10, 150))
        f[k:k + hold] += rng.uniform(-1, 1, 3) * rng.choice([2.0, 8.0, 25.0])
        om[k:k + hold] += rng.uniform(-1, 1, 3) * rng.choice([0.1, 0.5, 2.0])
        k += hold
    f += rng.normal(size=f.shape) * 0.5
    om += rng.normal(size=om.shape) * 0.05
    return FlightRecord(t=np.arange(n) * dt, f_cg=f, omega=om,
                        omega_dot=np.gradient(om, dt, axis=0), name=f"fuzz-{seed}")


# ------------------------------------------------------------------------------ the model
def test_perception_filters_are_the_kernels_discrete_models() -> None:
    """scipy's bilinear discretisation (the MPC's) and the kernel's own Tustin step give the
    same perceived signals from the same steady start."""
    dt = 0.01
    perc = M.perception_model(OTOLITH, CANAL, dt)
    rng = np.random.default_rng(0)
    s = np.cumsum(rng.normal(size=(400, 6)), axis=0) * 0.02
    ref = K._perceive_aircraft(K.design_perception(OTOLITH, CANAL, dt),
                               np.ascontiguousarray(s[:, :3]), np.ascontiguousarray(s[:, 3:]))
    _, y, _ = dlsim((perc.A, perc.B, perc.C, perc.D, dt), s, x0=perc.steady_state(s[0]))
    np.testing.assert_allclose(y, ref, atol=1e-12)


def test_simulator_stimulus_matches_the_forward_chain() -> None:
    """The compiled one-sample stimulus (exact, Eqns 4, 5) equals the chain's numpy one."""
    rng = np.random.default_rng(1)
    r_z = np.array([0.1, -0.2, -1.8])
    out = np.empty(6)
    for _ in range(20):
        pose, rate, acc = rng.normal(size=6) * 0.3, rng.normal(size=6) * 0.5, \
            rng.normal(size=6) * 2.0
        S.sim_stimulus(pose, rate, acc, r_z, G0, out)
        ref = head_stimulus(acc[:3], pose[3:], rate[3:], acc[3:], r_z, G0)
        np.testing.assert_allclose(out, ref, atol=1e-12)


def test_linear_stimulus_is_the_first_order_of_the_exact_one() -> None:
    """The MPC's linearised stimulus ``Cs x + Ds u`` misses the exact one by a second-order
    remainder: halving every amplitude divides the error by about four."""
    perc = M.perception_model(OTOLITH, CANAL, 0.01)
    r_z = PLATFORM.r_z_m
    *_, cs, ds = M.simulator_model(perc, 0.01, G0, r_z)
    rng = np.random.default_rng(2)
    base = rng.normal(size=(3, 6)) * np.array([[0.2] * 3 + [0.2] * 3, [0.3] * 6, [2.0] * 6])
    errs = []
    for scale in (0.1, 0.05):
        pose, rate, acc = base * scale
        x = np.concatenate([pose, rate, np.zeros(12)])
        lin = cs @ x + ds @ acc
        exact = head_stimulus(acc[:3], pose[3:], rate[3:], acc[3:], r_z, G0)
        exact[2] += G0
        errs.append(np.max(np.abs(lin - exact)))
    assert errs[0] > 1e-6
    assert 3.5 < errs[0] / errs[1] < 4.5


def test_leg_jacobian_against_the_platforms_inverse_kinematics() -> None:
    """``legs_and_jacobian`` against :meth:`Platform.leg_lengths` and its central
    differences."""
    ka = PLATFORM.kernel_arrays()
    rng = np.random.default_rng(3)
    legs = np.empty(6)
    jac = np.empty((6, 6))
    for _ in range(10):
        pose = rng.uniform(-1, 1, 6) * [0.2, 0.2, 0.15, 0.2, 0.2, 0.2]
        S.legs_and_jacobian(pose, ka.base, ka.top, legs, jac)
        np.testing.assert_allclose(legs, PLATFORM.leg_lengths(pose[:3], pose[3:]), atol=1e-12)
        h = 1e-6
        for j in range(6):
            dp = np.zeros(6)
            dp[j] = h
            fd = (PLATFORM.leg_lengths((pose + dp)[:3], (pose + dp)[3:])
                  - PLATFORM.leg_lengths((pose - dp)[:3], (pose - dp)[3:])) / (2 * h)
            np.testing.assert_allclose(jac[:, j], fd, atol=1e-8)


def test_condensed_prediction_is_the_simulated_model() -> None:
    """``Φ x₀ + Γ U`` of the condensed form equals stepping the model with the blocked input."""
    perc = M.perception_model(OTOLITH, CANAL, 0.01)
    a, b, c, d, _, _ = M.simulator_model(perc, 0.01, G0, PLATFORM.r_z_m)
    blocks = M.block_lengths(60, 5)
    cd = M.condense(a, b, c, d, blocks)
    rng = np.random.default_rng(4)
    x0 = rng.normal(size=M.NX) * 0.1
    u = rng.normal(size=6 * len(blocks))
    u_full = np.repeat(u.reshape(-1, 6), blocks, axis=0)
    x = x0.copy()
    ys, ms = [], []
    for k in range(60):
        ys.append(c @ x + d @ u_full[k])
        ms.append(x[:12].copy())
        x = a @ x + b @ u_full[k]
    np.testing.assert_allclose(cd.y_x @ x0 + cd.y_u @ u, np.concatenate(ys), atol=1e-10)
    np.testing.assert_allclose(cd.m_x @ x0 + cd.m_u @ u, np.concatenate(ms), atol=1e-10)


def test_block_lengths() -> None:
    for n, nb in ((200, 10), (200, 1), (20, 10), (400, 12)):
        bl = M.block_lengths(n, nb)
        assert bl.sum() == n and len(bl) == nb and bl.min() >= 1
        if nb > 1:
            assert bl[0] == 1 and bl[-1] >= bl[0]
    with pytest.raises(ValueError):
        M.block_lengths(5, 10)


# --------------------------------------------------------------------------- the family
def test_settings_are_checked() -> None:
    with pytest.raises(TuningError, match="prediction"):
        MpcDrive(settings={"prediction": "psychic"})
    with pytest.raises(TuningError, match="horizon_s"):
        MpcDrive(settings={"horizon_s": 1.0})
    with pytest.raises(TuningError, match="w_surge"):
        MpcDrive({"w_surge": -1.0})


def test_unlimited_platform_perfect_prediction_tracks_below_one_percent() -> None:
    """Issue 22: on an unlimited platform with a perfect prediction the MPC tracks the
    aircraft's perceived motion to VMPE < 1 % (judged by the forward chain, all six axes);
    with the held prediction (causal) it is worse, still below 1 % here; on the real platform
    the perfect prediction is far worse."""
    plat = _unlimited_platform()
    rec = multisine_record(10.0, seed=1)
    prep = prepare_record(rec, plat)
    traj, run = MpcDrive(settings={"prediction": "perfect"}).run(prep)
    j = judge(traj, prep, plat)
    assert j.vmpe_nrmse_percent < 1.0
    assert np.min(j.correlation) > 0.99
    assert run.failed == 0 and run.clamped == 0
    held = judge(MpcDrive().trajectory(prep), prep, plat)  # the causal, held prediction
    assert j.vmpe_nrmse_percent < held.vmpe_nrmse_percent < 1.0
    limited = judge(MpcDrive(settings={"prediction": "perfect"}).trajectory(
        prepare_record(rec, PLATFORM)), prepare_record(rec, PLATFORM), PLATFORM)
    assert limited.vmpe_nrmse_percent > 3 * j.vmpe_nrmse_percent


def test_trajectory_is_consistent() -> None:
    """Rate is the derivative of pose and accel of rate (zero-order-hold accelerations)."""
    prep = prepare_record(multisine_record(3.0, seed=2), PLATFORM)
    tr = MpcDrive().trajectory(prep)
    dt = prep.dt
    np.testing.assert_allclose(tr.pose[1:], tr.pose[:-1] + tr.rate[:-1] * dt
                               + 0.5 * tr.accel[:-1] * dt * dt, atol=1e-12)
    np.testing.assert_allclose(tr.rate[1:], tr.rate[:-1] + tr.accel[:-1] * dt, atol=1e-12)
    assert np.all(tr.pose[0] == 0) and np.all(tr.rate[0] == 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fuzzed_saturating_input_stays_inside_and_the_qp_alone_does(seed: int) -> None:
    """Issue 22: under fuzzed, saturating input no command leaves the envelope or the stroke
    (true inverse kinematics). The QP alone (clamp off) does too, within 1 % of its margin
    (the soft rows' slack and the stroke's linearisation); the
    clamp acts on at most 2 % of the samples (it acts on none of these)."""
    prep = prepare_record(fuzz_record(seed), PLATFORM)
    for clamp in (True, False):
        traj, run = MpcDrive(settings={"clamp": clamp}).run(prep)
        j = judge(traj, prep, PLATFORM)
        assert j.within_limits, (clamp, j.env_use.max(), j.max_stroke_use)
        assert j.worst_use > 0.9  # the input does saturate the platform
        assert run.clamped <= 0.02 * prep.n
        assert run.failed == 0
        if not clamp:
            margin = MpcDrive().settings["margin"]
            assert j.worst_use <= 1.0 - margin + 0.01  # its margin, less the soft rows' slack


def test_the_clamp_keeps_a_bad_command_inside() -> None:
    """A command that would drive the legs past their stroke end next sample is blended
    towards braking: the next pose is inside, and the flag says so; a harmless command is
    passed untouched. (Displacement limits widened so that the stroke binds first.)"""
    ka = PLATFORM.kernel_arrays()
    env = PLATFORM.envelope_array().copy()
    env[:, 0, :] *= 3.0
    reach = PLATFORM.single_dof_reach()["heave"][1]
    dt = 0.01
    x = np.zeros(M.NX)
    x[2] = reach - 0.005   # heave 5 mm from the stroke end, moving down at 0.5 m/s
    x[8] = 0.5
    u = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    nxt = x[:6] + x[6:12] * dt + 0.5 * u * dt * dt
    assert np.max(np.abs(PLATFORM.stroke_use(nxt[:3], nxt[3:]))) > 1.0
    out = np.empty(6)
    flag = S.clamp(x, u, dt, env, ka.base, ka.top, ka.leg_min, ka.leg_max, 1e-4, out)
    assert flag == 2
    p1 = x[:6] + x[6:12] * dt + 0.5 * out * dt * dt
    assert np.max(np.abs(PLATFORM.stroke_use(p1[:3], p1[3:]))) < 1.0
    flag0 = S.clamp(np.zeros(M.NX), np.full(6, 0.1), dt, env, ka.base, ka.top, ka.leg_min,
                    ka.leg_max, 1e-4, out)
    assert flag0 == 0 and np.allclose(out, 0.1)


def test_the_clamp_brakes_before_a_displacement_limit() -> None:
    """Surge 2 cm from its limit at 0.6 m/s cannot stop inside with any acceleration the
    envelope allows but the hardest braking: the clamp brakes at once, replacing the QP's
    command."""
    ka = PLATFORM.kernel_arrays()
    env = PLATFORM.envelope_array()
    x = np.zeros(M.NX)
    x[0] = env[0, 0, 1] - 0.02
    x[6] = 0.6 * env[0, 1, 1] / 0.7
    out = np.empty(6)
    flag = S.clamp(x, np.zeros(6), 0.01, env, ka.base, ka.top, ka.leg_min, ka.leg_max, 1e-4,
                   out)
    assert flag == 1 and out[0] < 0.0 and np.allclose(out[1:], 0.0)


@pytest.mark.parametrize("rho", [1.0, 0.97])
def test_aircraft_prediction_is_the_filter_on_the_predicted_input(rho: float) -> None:
    """``Ψ_z z₀ + Ψ_w w₀`` equals scipy's dlsim of the perception filters on ``ρ^j w₀``."""
    perc = M.perception_model(OTOLITH, CANAL, 0.01)
    psi_z, psi_w = M.aircraft_prediction(perc, 50, rho)
    rng = np.random.default_rng(5)
    z0, w0 = rng.normal(size=M.NZ), rng.normal(size=6)
    w = w0 * rho ** np.arange(50)[:, None]
    _, y, _ = dlsim((perc.A, perc.B, perc.C, perc.D, 0.01), w, x0=z0)
    np.testing.assert_allclose(psi_z @ z0 + psi_w @ w0, y.reshape(-1), atol=1e-12)


# ------------------------------------------------------------------------------ the drive
def test_drive_engine_runs_the_mpc_as_offline_and_the_drive_keeps_it_inside() -> None:
    """``MdaEngine`` stepping the MPC with a record's samples gives the offline run's
    trajectory (the same QPs: to rounding), its legs are the platform's inverse kinematics,
    and the drive loop (safety stage included) never hits an emergency on saturating input."""
    from cuetune.drive.engine import pose_of
    from cuetune.drive.loop import Drive
    from cuetune.drive.mda_engine import MdaEngine
    from cuetune.drive.safety import Sample
    from cuetune.drive.sinks import NullSink

    r_p = np.array([1.295, 0.0, -0.279])
    rec = fuzz_record(7, duration_s=4.0)
    rec = FlightRecord(t=rec.t, f_cg=rec.f_cg, omega=rec.omega, omega_dot=rec.omega_dot,
                       meta={"pilot_offset_m": list(r_p)})
    prep = prepare_record(rec, PLATFORM)
    traj = MpcDrive().trajectory(prep)
    eng = MdaEngine(MpcDrive(), PLATFORM, r_p, 100.0)
    out = np.array([eng.step(rec.f_cg[k], rec.omega[k], rec.omega_dot[k])
                    for k in range(prep.n)])
    np.testing.assert_allclose(out[:, K.O_POS:K.O_POS + 3], traj.pose[:, :3], atol=1e-9)
    np.testing.assert_allclose(out[:, K.O_BETA:K.O_BETA + 3], traj.pose[:, 3:], atol=1e-9)
    np.testing.assert_allclose(out[:, K.O_LEG:K.O_LEG + 6],
                               PLATFORM.leg_lengths(traj.pose[:, :3], traj.pose[:, 3:]),
                               atol=1e-9)
    drive = Drive(None, MdaEngine(MpcDrive(), PLATFORM, r_p, 100.0), NullSink(),
                  realtime=False)
    env = PLATFORM.envelope_array()
    for k in range(prep.n):
        o = drive.tick(k * 0.01, [Sample(rec.t[k], tuple(rec.f_cg[k]), tuple(rec.omega[k]),
                                         tuple(rec.omega_dot[k]))])
        assert np.all(o.pose >= env[:, 0, 0]) and np.all(o.pose <= env[:, 0, 1])
        assert np.max(np.abs(PLATFORM.stroke_use(o.pose[:3], o.pose[3:]))) <= 1.0
    assert drive.stats.emergencies == 0 and not drive.errors
    assert np.any(pose_of(out[-1]) != 0.0)


def test_the_preset_is_a_valid_mpc_file() -> None:
    """``data/mda/heliflight-r-mpc.toml`` names only known parameters and settings."""
    import tomllib
    from importlib import resources

    text = resources.files("cuetune").joinpath("data", "mda", "heliflight-r-mpc.toml")
    data = tomllib.loads(text.read_text(encoding="utf-8"))
    assert data["family"] == "mpc"
    d = MpcDrive(data["parameters"], settings=data["settings"], name=data["name"])
    assert set(data["parameters"]) == set(d.names)
    assert d.settings["prediction"] == "decay" and d.settings["horizon_s"] >= 2.0


def test_cuetune_drive_takes_the_mpc_preset(tmp_path) -> None:
    """``cuetune drive --mts heliflight-r-mpc`` builds the MPC engine (a family preset or file
    by its ``family`` key; an MTS keeps the CWA's engine) and runs (no input: it parks and
    stops at ``--duration``, exit 0)."""
    from typer.testing import CliRunner

    from cuetune.cli import app
    from cuetune.drive.app import family_of, make_engine
    from cuetune.drive.engine import Engine
    from cuetune.drive.mda_engine import MdaEngine

    r_p = np.zeros(3)
    assert isinstance(make_engine("heliflight-r-mpc", PLATFORM, r_p, 100.0), MdaEngine)
    assert type(make_engine("heliflight-r-baseline", PLATFORM, r_p, 100.0)) is Engine
    f = tmp_path / "mine.toml"
    f.write_text('family = "mpc"\nname = "mine"\n[settings]\nprediction = "hold"\n')
    assert family_of(str(f)) == "mpc"
    res = CliRunner().invoke(app, ["drive", "--source", "jsbsim://127.0.0.1:0", "--dry-run",
                                   "--mts", str(f), "--duration", "0.3", "--no-view"])
    assert res.exit_code == 0, res.output
