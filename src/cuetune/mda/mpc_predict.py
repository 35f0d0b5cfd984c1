"""A fitted, causal prediction of the aircraft's motion for the MPC (``prediction = "fitted"``).

The MPC's cost needs the aircraft's perceived motion over its horizon. ``"hold"`` and
``"decay"`` extrapolate the current stimulus; this module predicts it from the record's recent
past by a **direct multi-step linear predictor**, one per axis from that axis' own past:

    ŵ_a(k + j) = Σ_f c_a,f(j) h_a,f(k)        j = 0 .. N-1 (horizon samples)

with the features ``h_a,0(k) = w_a(k)`` (the current stimulus deviation from level flight at
rest, as :func:`cuetune.mda.mpc_step.aircraft_stimulus` forms it: specific force at the head
+ (0, 0, g) [m/s²], body rates [rad/s]) and ``h_a,f(k)``, ``f ≥ 1``, the same signal through a
first-order low-pass of time constant ``τ_f`` (discrete, ``s⁺ = α s + (1 - α) w``, ``α =
e^(-dt/τ)``, started at the first sample's value). Every feature uses only the past and the
present sample: the prediction is causal, as a real-time drive needs.

The coefficients ``c`` are fitted by least squares (a small ridge term) on training records:
at every ``step``-th sample the features against the record's true future stimulus over the
horizon. The fit is a file (:func:`save_predictor`, CSV: one row per horizon sample ``t_s``, one
column per axis and feature, ``surge@0`` the current value and ``surge@0.3`` its 0.3-s low-pass),
named by the MPC file's ``settings.predictor`` (a path or a name in ``data/mda/``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import kernel as K
from ..errors import TuningError

AXES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: the default low-pass time constants of the features [s]
DEFAULT_TAUS = (0.1, 0.3, 1.0, 3.0)
#: ridge term of the fit, relative to the trace of the normal matrix
RIDGE = 1e-8


@dataclass(frozen=True)
class Predictor:
    """Fitted coefficients of the direct multi-step predictor.

    Attributes
    ----------
    taus : tuple of float
        Low-pass time constants of the features after the current value [s].
    dt : float
        Sample interval of the fit [s]; row ``j`` of ``coef`` is horizon time ``j dt``.
    coef : (n, 6, 1 + len(taus)) array
        ``coef[j, a, f]``: weight of feature ``f`` of axis ``a`` in the prediction ``j``
        samples ahead (dimensionless).
    """

    taus: tuple[float, ...]
    dt: float
    coef: np.ndarray

    @property
    def n_features(self) -> int:
        """Features per axis (the current value and the low-passes)."""
        return 1 + len(self.taus)

    def matrix(self, dt: float, n: int) -> np.ndarray:
        """The stacked prediction ``Ŵ = P h`` over ``n`` samples of interval ``dt``.

        Rows sample-major (``6 j + axis``), columns feature-major (``6 f + axis``); the
        coefficients are interpolated linearly in horizon time (the last row held beyond the
        fit's horizon, which :meth:`check_horizon` refuses by default).
        """
        t_fit = np.arange(self.coef.shape[0]) * self.dt
        t = np.arange(n) * dt
        p = np.zeros((6 * n, 6 * self.n_features))
        for a in range(6):
            for f in range(self.n_features):
                p[a::6, 6 * f + a] = np.interp(t, t_fit, self.coef[:, a, f])
        return p

    def check_horizon(self, dt: float, n: int, where: str) -> None:
        """Refuse a horizon longer than the fit's."""
        if (n - 1) * dt > (self.coef.shape[0] - 1) * self.dt + 1e-9:
            raise TuningError(f"{where}: the predictor was fitted over "
                              f"{(self.coef.shape[0] - 1) * self.dt:g} s, the horizon is "
                              f"{(n - 1) * dt:g} s: refit it (scripts/tune_mpc.py) or shorten "
                              "settings.horizon_s")


def lowpass_gains(taus: Sequence[float], dt: float) -> np.ndarray:
    """``α = e^(-dt/τ)`` of each feature's low-pass."""
    return np.exp(-dt / np.asarray(taus, float))


def stimulus(prep: K.Prepared) -> np.ndarray:
    """The aircraft's stimulus deviation at the head, ``(N, 6)``: the MPC's ``w`` (its
    :func:`cuetune.mda.mpc_step.aircraft_stimulus` at every sample, vectorised)."""
    from ..frames import transfer_specific_force

    f = transfer_specific_force(prep.inputs[:, 0:3], prep.inputs[:, 3:6], prep.inputs[:, 6:9],
                                prep.r_z)
    f[:, 2] += prep.g
    return np.hstack([f, prep.inputs[:, 3:6]])


def features(w: np.ndarray, taus: Sequence[float], dt: float) -> np.ndarray:
    """The features of every sample, ``(N, 1 + len(taus), 6)``: ``w`` and its low-passes
    (each started at ``w[0]``), causal."""
    from scipy.signal import lfilter, lfilter_zi

    out = np.empty((w.shape[0], 1 + len(taus), 6))
    out[:, 0] = w
    for i, a in enumerate(lowpass_gains(taus, dt)):
        b, den = [1.0 - a], [1.0, -a]
        zi = lfilter_zi(b, den)
        for ax in range(6):
            out[:, i + 1, ax] = lfilter(b, den, w[:, ax], zi=zi * w[0, ax])[0]
    return out


def fit_predictor(preps: Sequence[K.Prepared], horizon_s: float = 2.0,
                  taus: Sequence[float] = DEFAULT_TAUS, step: int = 5) -> Predictor:
    """Least-squares fit of the predictor on prepared records (all of one interval).

    Parameters
    ----------
    preps : records prepared on the platform (:func:`cuetune.assess.prepare_record`)
    horizon_s : float
        The horizon covered [s] (at least the MPC's ``horizon_s``).
    taus : low-pass time constants of the features [s]
    step : int
        Every ``step``-th sample of each record is a fitting sample.
    """
    if not preps:
        raise TuningError("fit_predictor: no records")
    dt = preps[0].dt
    if any(abs(p.dt - dt) > 1e-12 for p in preps):
        raise TuningError("fit_predictor: the records have different sample intervals")
    n = int(round(horizon_s / dt)) + 1
    coef = fit_coefficients([stimulus(p) for p in preps], dt, n, taus, step)
    return Predictor(tuple(float(t) for t in taus), float(dt), coef)


def fit_coefficients(stimuli: Sequence[np.ndarray], dt: float, n: int,
                     taus: Sequence[float] = DEFAULT_TAUS, step: int = 5,
                     ridge: float = RIDGE) -> np.ndarray:
    """The least-squares coefficients ``(n, 6, 1 + len(taus))`` of :class:`Predictor` from
    stimulus deviations ``(N_i, 6)`` at interval ``dt`` [s] (records shorter than ``n``
    samples are skipped); per axis ``min Σ_k (w(k + j) - c(j)·h(k))²`` over every ``step``-th
    sample ``k``, with a ridge of ``ridge`` times the normal matrix's trace."""
    xs, ys = [], []
    for w in stimuli:
        if len(w) <= n:
            continue
        ks = np.arange(0, len(w) - n, step)
        xs.append(features(w, taus, dt)[ks])
        ys.append(np.stack([w[ks + j] for j in range(n)], axis=1))
    if not xs:
        raise TuningError(f"fit_predictor: every record is shorter than the horizon "
                          f"({(n - 1) * dt:g} s)")
    x, y = np.concatenate(xs), np.concatenate(ys)
    nf = x.shape[1]
    coef = np.empty((n, 6, nf))
    for a in range(6):
        xa = x[:, :, a]
        gram = xa.T @ xa
        gram += ridge * np.trace(gram) * np.eye(nf)
        coef[:, a, :] = np.linalg.solve(gram, xa.T @ y[:, :, a]).T
    return coef


def save_predictor(pred: Predictor, path: str | Path) -> Path:
    """Write the predictor as CSV (``t_s`` then ``axis@tau`` columns, ``@0`` the current
    value)."""
    from ..fileio import write_text_atomically

    cols = {"t_s": np.arange(pred.coef.shape[0]) * pred.dt}
    for f, tau in enumerate((0.0, *pred.taus)):
        for a, ax in enumerate(AXES):
            cols[f"{ax}@{tau:g}"] = pred.coef[:, a, f]
    return write_text_atomically(path, pd.DataFrame(cols).to_csv(index=False,
                                                                 float_format="%.9g"))


def load_predictor(source: str | Path) -> Predictor:
    """A predictor from a CSV file or a name in ``data/mda/`` (``NAME`` or ``NAME.csv``)."""
    from importlib import resources

    path = Path(source)
    if not path.is_file():
        name = str(source) if str(source).endswith(".csv") else f"{source}.csv"
        res = resources.files("cuetune").joinpath("data", "mda", name)
        if not res.is_file():
            raise TuningError(f"settings.predictor = {str(source)!r}: no such file or "
                              "predictor in data/mda (fit one with scripts/tune_mpc.py)")
        path = Path(str(res))
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise TuningError(f"{path}: cannot read the predictor ({exc})") from None
    return _from_frame(df, str(path))


def _from_frame(df: pd.DataFrame, where: str) -> Predictor:
    if "t_s" not in df.columns or len(df) < 2:
        raise TuningError(f"{where}: a predictor needs a t_s column and at least two rows")
    t = df["t_s"].to_numpy(float)
    dt = float(t[1] - t[0])
    if dt <= 0 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9) or abs(t[0]) > 1e-12:
        raise TuningError(f"{where}: t_s must start at 0 and be evenly spaced")
    try:
        taus = sorted({float(c.split("@", 1)[1]) for c in df.columns if "@" in c} - {0.0})
    except ValueError:
        raise TuningError(f"{where}: a column AXIS@TAU needs TAU in seconds (e.g. surge@0.3); "
                          f"found {[c for c in df.columns if '@' in c]}") from None
    feats = (0.0, *taus)
    coef = np.empty((len(df), 6, len(feats)))
    for f, tau in enumerate(feats):
        for a, ax in enumerate(AXES):
            col = f"{ax}@{tau:g}"
            if col not in df.columns:
                raise TuningError(f"{where}: column {col!r} is missing")
            coef[:, a, f] = df[col].to_numpy(float)
    if not np.all(np.isfinite(coef)):
        raise TuningError(f"{where}: non-finite coefficients")
    return Predictor(tuple(taus), dt, coef)


__all__ = ["AXES", "DEFAULT_TAUS", "Predictor", "features", "fit_coefficients", "fit_predictor",
           "load_predictor", "lowpass_gains", "save_predictor", "stimulus"]
