"""The MPC's fitted aircraft-motion predictor (``prediction = "fitted"``,
:mod:`cuetune.mda.mpc_predict`): the fit against an analytic predictor, the features against a
stepped low-pass, the cost's prediction against scipy's filter on the explicit future, the
wiring against the hold and decay predictions, and causality."""

from __future__ import annotations

import numpy as np
import pytest
from physics_util import PLATFORM, multisine_record
from scipy.signal import dlsim

from cuetune.assess import prepare_record
from cuetune.errors import TuningError
from cuetune.mda import mpc_model as M
from cuetune.mda import mpc_predict as P
from cuetune.mda import mpc_step as S
from cuetune.mda.mpc import MpcDrive
from cuetune.perception import CANAL, OTOLITH
from cuetune.records import FlightRecord

DT = 0.01


def _predictor_file(tmp_path, coef: np.ndarray, taus=(0.2, 1.0), name="p.csv"):
    return str(P.save_predictor(P.Predictor(tuple(taus), DT, coef), tmp_path / name))


def test_fit_recovers_an_exact_exponential_predictor() -> None:
    """Stimuli that decay exponentially (time constant T_a per axis, any amplitude) have the
    exact predictor w(k+j) = e^(-j dt/T_a) w(k): the fit finds it, the low-passes unused."""
    t_a = np.array([0.3, 0.5, 1.0, 2.0, 4.0, 0.7])
    rng = np.random.default_rng(3)
    n_s = 400
    stim = []
    for _ in range(6):
        amp = rng.normal(size=6)
        k0 = rng.integers(0, 200)  # the low-pass starts at w[0]: records start mid-decay
        stim.append(amp * np.exp(-(np.arange(n_s) + k0)[:, None] * DT / t_a))
    coef = P.fit_coefficients(stim, DT, 50, taus=(0.1, 1.0), step=3, ridge=0.0)
    expect = np.exp(-np.arange(50)[:, None] * DT / t_a)
    np.testing.assert_allclose(coef[:, :, 0], expect, atol=1e-7)
    np.testing.assert_allclose(coef[:, :, 1:], 0.0, atol=1e-7)


def test_features_are_the_stepped_low_pass() -> None:
    """scipy's ``lfilter`` features equal the controller's stepped ones (and start at w0)."""
    rng = np.random.default_rng(1)
    w = np.cumsum(rng.normal(size=(300, 6)), axis=0)
    taus = (0.1, 0.3, 3.0)
    feats = P.features(w, taus, DT)
    gains = P.lowpass_gains(taus, DT)
    h = np.zeros(24)
    for k in range(len(w)):
        S.predictor_features(w[k], gains, k == 0, h)
        np.testing.assert_allclose(h, feats[k].reshape(-1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(feats[0, 1:], np.repeat(w[:1], 3, axis=0))


def test_prediction_map_is_the_filter_on_the_explicit_future() -> None:
    """``Ψ_W P h`` equals scipy's dlsim of the perception filters on the future written out
    axis by axis from the coefficients (catches a wrong row or column layout)."""
    rng = np.random.default_rng(7)
    n = 40
    pred = P.Predictor((0.2, 1.0), DT, rng.normal(size=(n, 6, 3)))
    h = rng.normal(size=18)
    future = np.array([[sum(pred.coef[j, a, f] * h[6 * f + a] for f in range(3))
                        for a in range(6)] for j in range(n)])
    perc = M.perception_model(OTOLITH, CANAL, DT)
    _, y, _ = dlsim((perc.A, perc.B, perc.C, perc.D, DT), future, x0=np.zeros(M.NZ))
    got = M.stimulus_response(perc, pred.matrix(DT, n)) @ h
    np.testing.assert_allclose(got, y.reshape(-1), atol=1e-12)


@pytest.mark.parametrize("decay_s", [None, 0.4])
def test_fitted_hold_or_decay_coefficients_give_that_prediction(tmp_path, decay_s) -> None:
    """A predictor whose coefficients are 1 (or ρ^j) on the current value and 0 elsewhere
    drives the platform exactly as ``prediction = "hold"`` (or ``"decay"``)."""
    n = 201
    coef = np.zeros((n, 6, 3))
    coef[:, :, 0] = 1.0 if decay_s is None else np.exp(-np.arange(n) * DT / decay_s)[:, None]
    path = _predictor_file(tmp_path, coef)
    prep = prepare_record(multisine_record(3.0, seed=4), PLATFORM)
    mode = {"prediction": "hold"} if decay_s is None else {"prediction": "decay"}
    vals = {} if decay_s is None else {"decay_s": decay_s}
    ref = MpcDrive(vals, settings=mode).trajectory(prep)
    got = MpcDrive(vals, settings={"prediction": "fitted", "predictor": path}).trajectory(prep)
    np.testing.assert_allclose(got.pose, ref.pose, atol=1e-9)
    np.testing.assert_allclose(got.accel, ref.accel, atol=1e-7)


def test_fitted_prediction_is_causal(tmp_path) -> None:
    """Changing the record after sample k0 leaves every command up to k0 unchanged (the
    ``"perfect"`` prediction, the non-causal reference, does not)."""
    rng = np.random.default_rng(2)
    path = _predictor_file(tmp_path, 0.5 + 0.2 * rng.normal(size=(201, 6, 3)))
    rec = multisine_record(3.0, seed=5)
    k0 = 150
    f2 = rec.f_cg.copy()
    f2[k0 + 1:] += 3.0
    other = FlightRecord(t=rec.t, f_cg=f2, omega=rec.omega, omega_dot=rec.omega_dot,
                         name="changed")
    for mode, causal in (({"prediction": "fitted", "predictor": path}, True),
                         ({"prediction": "perfect"}, False)):
        a = MpcDrive(settings=mode).trajectory(prepare_record(rec, PLATFORM))
        b = MpcDrive(settings=mode).trajectory(prepare_record(other, PLATFORM))
        same = np.array_equal(a.accel[:k0 + 1], b.accel[:k0 + 1])
        assert same == causal, mode
        assert not np.array_equal(a.accel, b.accel)


def test_predictor_file_round_trip_and_errors(tmp_path) -> None:
    coef = np.random.default_rng(0).normal(size=(11, 6, 3))
    back = P.load_predictor(_predictor_file(tmp_path, coef))
    assert back.taus == (0.2, 1.0) and back.dt == pytest.approx(DT)
    np.testing.assert_allclose(back.coef, coef, rtol=1e-8)
    text = (tmp_path / "p.csv").read_text().replace("pitch@1,", "pitch@9,")
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(TuningError, match="pitch@1"):
        P.load_predictor(tmp_path / "bad.csv")
    with pytest.raises(TuningError, match="no such file"):
        P.load_predictor("not-a-predictor")
    (tmp_path / "unit.csv").write_text(text.replace("pitch@9,", "pitch@1s,"))
    with pytest.raises(TuningError, match="TAU in seconds"):
        P.load_predictor(tmp_path / "unit.csv")
    with pytest.raises(TuningError, match="give both or neither"):
        MpcDrive(settings={"prediction": "fitted"})
    with pytest.raises(TuningError, match="fitted over 0.1 s"):
        MpcDrive(settings={"prediction": "fitted", "predictor": str(tmp_path / "p.csv")}
                 ).trajectory(prepare_record(multisine_record(1.0, seed=1), PLATFORM))


def test_fitted_controller_is_the_perfect_one_fed_the_explicit_prediction(tmp_path) -> None:
    """End to end: the fitted controller equals the ``"perfect"`` one fed, at every sample,
    the perceived future computed independently (scipy's dlsim from the aircraft's filter
    state over the stimulus written out from the coefficients and the record's features)."""
    rng = np.random.default_rng(11)
    n_h = 201
    coef = 0.3 * rng.normal(size=(n_h, 6, 3))
    coef[:, :, 0] += 1.0
    taus = (0.2, 1.0)
    path = _predictor_file(tmp_path, coef, taus)
    prep = prepare_record(multisine_record(1.5, seed=6), PLATFORM)
    fitted = MpcDrive(settings={"prediction": "fitted", "predictor": path}).controller(prep)
    perfect = MpcDrive(settings={"prediction": "perfect"}).controller(prep)
    perc = fitted.perc
    feats = P.features(P.stimulus(prep), taus, prep.dt)
    inp = prep.inputs
    for k in range(prep.n):
        z = perc.steady_state(P.stimulus(prep)[0]) if k == 0 else fitted.z.copy()
        w_hat = np.einsum("jaf,fa->ja", coef[:fitted.n], feats[k])
        _, y, _ = dlsim((perc.A, perc.B, perc.C, perc.D, prep.dt), w_hat, x0=z)
        a = fitted.step(inp[k, 0:3], inp[k, 3:6], inp[k, 6:9])
        b = perfect.step(inp[k, 0:3], inp[k, 3:6], inp[k, 6:9], future=y + fitted.y_level)
        np.testing.assert_allclose(a, b, atol=1e-8, err_msg=f"sample {k}")


def test_a_relative_predictor_path_is_the_file_beside_the_drive_file(tmp_path, monkeypatch
                                                                       ) -> None:
    """``settings.predictor = "p.csv"`` in ``dir/mpc.toml`` is ``dir/p.csv`` wherever the
    command runs (another ``p.csv`` in the working directory is not taken)."""
    from cuetune.mda import load_drive

    folder = tmp_path / "drives"
    folder.mkdir()
    mine = np.random.default_rng(1).normal(size=(11, 6, 3))
    _predictor_file(folder, mine)
    (folder / "mpc.toml").write_text(
        'family = "mpc"\n[settings]\nprediction = "fitted"\npredictor = "p.csv"\n')
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    _predictor_file(elsewhere, np.zeros((11, 6, 3)))  # a decoy in the working directory
    monkeypatch.chdir(elsewhere)
    drive = load_drive(folder / "mpc.toml")
    np.testing.assert_allclose(P.load_predictor(drive.settings["predictor"]).coef, mine,
                               rtol=1e-8)
