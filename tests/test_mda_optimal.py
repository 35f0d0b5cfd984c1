"""LQ-optimal washout (issue 22 item 2): the Riccati solutions' residuals, a one-axis design
against its hand derivation, and the compiled Tustin loop against scipy's discretisation."""

from __future__ import annotations

import numpy as np
import pytest
from physics_util import PLATFORM
from scipy import signal

from cuetune.assess import prepare_record
from cuetune.errors import TuningError
from cuetune.frames import G0
from cuetune.mda import evaluate, load_drive
from cuetune.mda.linear import are_residual, simulate
from cuetune.mda.optimal import OptimalWashout, design_channel
from cuetune.perception import TransferFunction
from cuetune.records import FlightRecord

IDENTITY = TransferFunction((1.0,), (1.0,), "identity")


def _record(duration_s: float = 20.0, rate_hz: float = 50.0) -> FlightRecord:
    t = np.arange(int(duration_s * rate_hz) + 1) / rate_hz
    w = np.sin(np.pi * t / t[-1]) ** 2
    f = np.stack([1.5 * w * np.sin(1.3 * t), 1.0 * w * np.sin(0.9 * t + 1),
                  -G0 + 1.2 * w * np.sin(2.1 * t)], axis=1)
    om = np.stack([0.08 * w * np.sin(1.1 * t), 0.06 * w * np.sin(0.7 * t),
                   0.1 * w * np.sin(0.5 * t)], axis=1)
    return FlightRecord(t=t, f_cg=f, omega=om, omega_dot=np.gradient(om, t, axis=0),
                        name="synthetic")


def _random_drive(rng: np.random.Generator) -> OptimalWashout:
    d = OptimalWashout()
    lo, hi = d.bounds()
    z = rng.uniform(size=lo.size)
    log = d.log_scale()
    v = np.where(log, np.exp(np.log(np.maximum(lo, 1e-300)) + z * np.log(hi / np.maximum(
        lo, 1e-300))), lo + z * (hi - lo))
    return d.with_values(v)


@pytest.mark.parametrize("seed", [None, 0, 1, 2, 3])
def test_riccati_residual_below_1e9(seed) -> None:
    """Every channel's ARE, default weights and random weights across the search bounds (up
    to eight decades apart): the relative residual below 1e-9, the filter stable."""
    d = OptimalWashout() if seed is None else _random_drive(np.random.default_rng(seed))
    for name, ch in d.designs().items():
        res = are_residual(ch.A, ch.B, ch.Q, ch.R, ch.N, ch.lq.P)
        scale = max(1.0, np.abs(ch.Q).max(), np.abs(ch.lq.P).max())
        assert np.abs(res).max() / scale < 1e-9, name
        assert ch.lq.residual < 1e-9
        np.testing.assert_allclose(ch.lq.P, ch.lq.P.T, atol=1e-12 * scale)
        assert np.linalg.eigvalsh(ch.lq.P).min() > -1e-9 * scale
        assert np.linalg.eigvals(ch.F_A).real.max() < 0


@pytest.mark.parametrize(("q", "r", "beta"), [(4.0, 0.5, 1.0), (0.3, 2.0, 0.2),
                                               (50.0, 0.0, 5.0)])
def test_one_axis_design_matches_the_hand_derivation(q, r, beta) -> None:
    """One translational axis, perception the identity, cost ``(a - f)² + q x² + r a²``,
    aircraft motion ``ḟ = -β f + w``. By hand (docs/mda.md): with ``ρ = 1 + r`` and
    ``ω0 = (q/ρ)^(1/4)`` the gains are ``K = [ω0², √2 ω0, -β²/(ρ(β² + √2 ω0 β + ω0²))]`` and
    the washout filter is ``a/f = (1/ρ) β²/(β² + √2 ω0 β + ω0²) · s²/(s² + √2 ω0 s + ω0²)``,
    a Butterworth high-pass."""
    ch = design_channel(translation=True, rotation=False, tilt_sign=0.0, g=G0, w_f=1.0,
                        w_w=0.0, q_pos=q, q_vel=0.0, q_ang=0.0, q_rate=0.0, r_acc=r,
                        r_angacc=1.0, beta=beta, otolith=IDENTITY)
    rho = 1.0 + r
    w0 = (q / rho) ** 0.25
    kn = -beta ** 2 / (rho * (beta ** 2 + np.sqrt(2) * w0 * beta + w0 ** 2))
    np.testing.assert_allclose(ch.lq.K, [[w0 ** 2, np.sqrt(2) * w0, kn]], rtol=1e-10)
    np.testing.assert_allclose(ch.lq.P[0, 1], np.sqrt(q * rho), rtol=1e-10)
    w = np.logspace(-2, 2, 30)
    s = 1j * w
    expect = (-kn) * s ** 2 / (s ** 2 + np.sqrt(2) * w0 * s + w0 ** 2)
    got = np.array([ch.F_C[2] @ np.linalg.solve(si * np.eye(2) - ch.F_A, ch.F_B[:, 0])
                    + ch.F_D[2, 0] for si in s])
    np.testing.assert_allclose(got, expect, rtol=1e-9)
    # the platform position is the acceleration integrated twice
    pos = np.array([ch.F_C[0] @ np.linalg.solve(si * np.eye(2) - ch.F_A, ch.F_B[:, 0])
                    for si in s])
    np.testing.assert_allclose(pos * s ** 2, expect, rtol=1e-9)


def test_compiled_tustin_loop_matches_scipy() -> None:
    """The LTI loop against scipy.signal's bilinear discretisation and dlsim, from rest."""
    ch = OptimalWashout().designs()["x"]
    rng = np.random.default_rng(5)
    u = np.cumsum(rng.normal(size=(400, 2)), axis=0) * 0.01
    u[0] = 0.0
    dt = 0.01
    got = simulate(ch.F_A, ch.F_B, ch.F_C, ch.F_D, u, dt)
    sysd = signal.cont2discrete((ch.F_A, ch.F_B, ch.F_C, ch.F_D), dt, method="bilinear")
    _, want, _ = signal.dlsim(sysd[:4] + (dt,), u)
    np.testing.assert_allclose(got, want, atol=1e-10 * np.abs(want).max())


def _dc(ch) -> np.ndarray:
    """Steady-state outputs (pos, vel, acc, ang, rate, angacc) per unit constant input."""
    return ch.F_C @ np.linalg.solve(-ch.F_A, ch.F_B) + ch.F_D


def test_sustained_force_is_cued_by_tilt() -> None:
    """A sustained forward specific force ends as nose-up tilt (``f_x = +g sin θ``), a
    sustained right one as left wing down (``f_y = -g sin φ``): the coupled channel does the
    CWA's tilt coordination (at any angle weight)."""
    d = OptimalWashout()
    for qa in (0.01, 1.0, 100.0):
        e = d.with_values({"q_ang_x": qa, "q_ang_y": qa}).designs()
        assert _dc(e["x"])[3, 0] > 0
        assert _dc(e["y"])[3, 0] < 0


def test_family_file_round_trip_and_scores(tmp_path) -> None:
    d = OptimalWashout(name="t").with_values({"q_pos_x": 3.0})
    p = d.save(tmp_path / "o.toml")
    e = load_drive(p)
    assert isinstance(e, OptimalWashout)
    np.testing.assert_array_equal(e.vector(), d.vector())
    prep = prepare_record(_record(), PLATFORM)
    s = evaluate(e, prep)
    assert np.isfinite(s["vmpe_nrmse_percent"]) and 0 < s["vmpe_nrmse_percent"] < 100
    (tmp_path / "bad.toml").write_text('family = "optimal"\n[parameters]\nq_pos_xx = 1.0\n')
    with pytest.raises(TuningError, match="did you mean 'q_pos_x'"):
        load_drive(tmp_path / "bad.toml")
    (tmp_path / "neg.toml").write_text('family = "optimal"\n[parameters]\nr_acc_x = -1.0\n')
    with pytest.raises(TuningError, match="r_acc_x = -1 is outside"):
        load_drive(tmp_path / "neg.toml")


def test_design_specific_force_model_is_the_chains_linearisation() -> None:
    """The coupled channels' otolith input ``acc + c g ang + l angacc`` against the Jacobian of
    the chain's exact head stimulus (Eqns 4, 5, :func:`cuetune.ocp.chain.head_stimulus`) at
    neutral, for the Heliflight-R's head 1.8 m above the rotation centre."""
    from cuetune.mda.linear import tf_state_space
    from cuetune.ocp.chain import head_stimulus
    from cuetune.perception import OTOLITH

    r_z = PLATFORM.r_z_m
    bo = tf_state_space(OTOLITH)[1][:, 0]
    designs = OptimalWashout().designs(G0, r_z)
    eps = 1e-6
    for c, lin, rot in (("x", 0, 1), ("y", 1, 0)):
        ch = designs[c]
        no = bo.size
        # the otolith block is the first; its input's coefficients on acc, angle, angacc
        k_acc = ch.B[:no, 0] @ bo / (bo @ bo)
        k_ang = ch.A[:no, no + 2 + 2] @ bo / (bo @ bo)  # after otolith, canal (2), pos, vel
        k_angacc = ch.B[:no, 1] @ bo / (bo @ bo)

        def f(acc, ang, angacc, lin=lin, rot=rot):
            a = np.zeros(3)
            e, ed, edd = np.zeros(3), np.zeros(3), np.zeros(3)
            a[lin], e[rot], edd[rot] = acc, ang, angacc
            return head_stimulus(a, e, ed, edd, r_z, G0)[lin]

        f0 = f(0, 0, 0)
        assert k_acc == pytest.approx((f(eps, 0, 0) - f0) / eps, rel=1e-6)
        assert k_ang == pytest.approx((f(0, eps, 0) - f0) / eps, rel=1e-6)
        assert k_angacc == pytest.approx((f(0, 0, eps) - f0) / eps, rel=1e-6)
