"""Model predictive cueing (family ``"mpc"``): a linear MPC on the perception and platform
model, the envelope and the actuator stroke as constraints, one QP solved per sample.

Each sample the controller chooses the platform's accelerations over a horizon (``horizon_s``
≥ 2 s, the inputs held constant over ``n_blocks`` geometrically growing blocks: move blocking)
that minimise

    Σ_k Σ_axis w_axis (y_ac,k - y_sim,k)²                   perceived-motion error
  + Σ_k Σ_dof (c_pos p_k² / d² + c_vel v_k² / v̄² + c_acc u_k² / ā²)   motion and control

(``y`` the perceived specific force [m/s²] and angular rate [rad/s] of the aircraft and of the
simulator, Eqns 6, 7; ``d, v̄, ā`` each DOF's displacement, velocity and acceleration limit,
so that the motion weights are dimensionless), subject to the envelope per DOF (displacement
and rate at the constraint samples, acceleration on every input, each shrunk by ``margin``)
and every actuator's stroke, its leg length linearised about the current pose (the Jacobian of
the hexapod's inverse kinematics). The model (:mod:`cuetune.mda.mpc_model`) is linear: per-DOF
double integrators, the head's stimulus linearised about neutral (tilt coordination by the
gravity component of pitch and roll), the vestibular filters discretised as the kernel does.
The aircraft's motion over the horizon is predicted (``prediction``): ``"hold"`` keeps the
current stimulus, ``"decay"`` lets it decay exponentially (time constant ``decay_s``) towards
level unaccelerated flight, ``"fitted"`` applies a linear predictor fitted on training records
to the stimulus' recent past (:mod:`cuetune.mda.mpc_predict`, its file ``settings.predictor``;
causal), ``"perfect"`` takes the record's own future (offline only: a reference, not causal).

The QP (``6 n_blocks`` variables) is built once: its Hessian is constant; per step only the
cost vector, the bounds and (``relinearise_every``) the stroke rows change; it is solved by
DAQP (dual active set, warm-started from the last active set), the envelope and stroke rows
soft (a feasible QP whatever the state), the accelerations hard. A clamp after the solver
(:func:`cuetune.mda.mpc_step.clamp`) keeps every command inside the envelope and the stroke
and counts how often it acts (:attr:`MpcRun.clamped`). The first sample starts from rest at
neutral, the aircraft's perception filters in the steady state of its first sample and the
simulator's in that of rest (the kernel's convention). Unlike the CWA, whose tilt starts at its
steady target, the MPC is not pre-tilted: a record that begins with a sustained specific force
sees it tilt in from neutral over the first second or so.

Solver choice (``benchmarks/bench_mpc_solvers.py``: the same 2001 QPs of a saturating 20-s
flight, 60 variables, 198 rows and 60 bounds, replayed by each solver with only the changed
data updated): DAQP 0.15 ms per step at the median, OSQP 9.6 ms (to 1e-6), Clarabel 29 ms
(rebuilt per step), PIQP 1.8 ms and ProxQP 0.6 ms but both returned solutions that broke a
stroke row while reporting success; DAQP also has soft rows, which keep the QP feasible in any
state, and a warm-started dense workspace (``daqp.Model``). Hence DAQP.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .. import kernel as K
from ..errors import TuningError
from ..ocp.chain import Trajectory
from ..perception import CANAL, OTOLITH
from . import mpc_model as M
from . import mpc_step as S
from .base import MotionDrive, ParamSpec, check_trajectory
from .mpc_predict import Predictor, load_predictor, lowpass_gains

#: scale of a unit perceived-error weight: 1 m/s² of specific force, 0.1 rad/s of rate
F_SCALE, W_SCALE = 1.0, 0.1
PREDICTIONS = ("hold", "decay", "fitted", "perfect")
#: soft-constraint weights (DAQP's reciprocal quadratic weight, small = stiff)
SOFT_RHO = 1e-6
#: legs kept this far inside their stroke by the clamp [m]
CLAMP_STROKE_TOL = 1e-4


def _w(name: str, default: float, what: str, unit: str) -> ParamSpec:
    return ParamSpec(name, default, 0.01, 100.0, unit, what, valid_lo=0.0, valid_hi=1e4,
                     log=True)


def _c(name: str, default: float, what: str) -> ParamSpec:
    return ParamSpec(name, default, 1e-5, 10.0, "-", what, valid_lo=0.0, valid_hi=1e4,
                     log=True)


SPECS = (
    _w("w_surge", 1.0, "perceived surge specific-force error weight, per (1 m/s^2)^2", "-"),
    _w("w_sway", 1.0, "perceived sway specific-force error weight, per (1 m/s^2)^2", "-"),
    _w("w_heave", 1.0, "perceived heave specific-force error weight, per (1 m/s^2)^2", "-"),
    _w("w_roll", 1.0, "perceived roll-rate error weight, per (0.1 rad/s)^2", "-"),
    _w("w_pitch", 1.0, "perceived pitch-rate error weight, per (0.1 rad/s)^2", "-"),
    _w("w_yaw", 1.0, "perceived yaw-rate error weight, per (0.1 rad/s)^2", "-"),
    _c("pos_surge", 0.05, "surge displacement penalty, per (displacement limit)^2"),
    _c("pos_sway", 0.05, "sway displacement penalty, per (displacement limit)^2"),
    _c("pos_heave", 0.05, "heave displacement penalty, per (displacement limit)^2"),
    _c("pos_roll", 0.05, "roll angle penalty, per (angle limit)^2"),
    _c("pos_pitch", 0.05, "pitch angle penalty, per (angle limit)^2"),
    _c("pos_yaw", 0.05, "yaw angle penalty, per (angle limit)^2"),
    _c("vel_trans", 0.01, "translational velocity penalty, per (velocity limit)^2"),
    _c("vel_rot", 0.01, "Euler-rate penalty, per (rate limit)^2"),
    _c("acc_trans", 0.001, "translational acceleration penalty, per (acceleration limit)^2"),
    _c("acc_rot", 0.001, "Euler-acceleration penalty, per (acceleration limit)^2"),
    ParamSpec("decay_s", 1.0, 0.05, 10.0, "s", "time constant of the decay prediction",
              valid_lo=1e-3, valid_hi=1e3, log=True),
)

SETTINGS: dict[str, Any] = {
    "horizon_s": 2.0,
    "n_blocks": 10,
    "prediction": "hold",
    "margin": 0.06,
    "relinearise_every": 1,
    "clamp": True,
    "predictor": "",
}


@dataclass
class MpcRun:
    """What one offline run did besides the trajectory: counts over its samples.

    Attributes
    ----------
    clamped : int
        Samples whose QP command the clamp changed (per-DOF limit or full braking).
    braked : int
        Samples the clamp braked every DOF for the stroke.
    soft_violated : int
        Samples whose QP solution left a soft (envelope or stroke) row at the first
        constraint sample by more than 1e-6.
    failed : int
        Samples the solver did not report optimal (the clamp then acts on the last plan).
    iterations, max_iterations : int
        Solver iterations in all and at the worst sample (counters: a drive runs for hours).
    """

    clamped: int = 0
    braked: int = 0
    soft_violated: int = 0
    failed: int = 0
    iterations: int = 0
    max_iterations: int = 0


@lru_cache(maxsize=16)
def _model(dt: float, g: float, r_z: tuple, blocks: tuple) -> tuple[M.Perception, M.Condensed]:
    """The perception filters and the condensed model (no weight enters them): built once per
    interval, platform head position and blocking, then shared (an optimiser's evaluations)."""
    perc = M.perception_model(OTOLITH, CANAL, dt)
    a, b, c, d, _, _ = M.simulator_model(perc, dt, g, np.array(r_z))
    return perc, M.condense(a, b, c, d, np.array(blocks))


@lru_cache(maxsize=64)
def _aircraft(dt: float, n: int, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`cuetune.mda.mpc_model.aircraft_prediction`, cached like :func:`_model`."""
    return M.aircraft_prediction(_model_perception(dt), n, rho)


@lru_cache(maxsize=8)
def _predictor(source: str) -> Predictor:
    """:func:`cuetune.mda.mpc_predict.load_predictor`, read once per file."""
    return load_predictor(source)


@lru_cache(maxsize=16)
def _model_perception(dt: float) -> M.Perception:
    return M.perception_model(OTOLITH, CANAL, dt)


class MpcController:
    """The MPC stepped one sample at a time (see the module docstring).

    Parameters
    ----------
    drive : MpcDrive
    dt, g : float
        Sample interval [s] and gravity [m/s²].
    envelope : (6, 3, 2) array
        Per-DOF ``[min, max]`` of displacement, velocity, acceleration (SI).
    base, top : (6, 3) arrays
        Hexapod joints [m] (:class:`cuetune.kernel.Prepared`).
    leg_min, leg_max, leg_neutral : (6,) arrays
        Leg lengths at the stroke ends and in the neutral pose [m].
    r_z : (3,) array
        Pilot's head from the RC, cab body axes [m].
    """

    def __init__(self, drive: MpcDrive, dt: float, g: float, envelope: np.ndarray,
                 base: np.ndarray, top: np.ndarray, leg_min: np.ndarray, leg_max: np.ndarray,
                 leg_neutral: np.ndarray, r_z: np.ndarray) -> None:
        st = drive.settings
        self.dt, self.g = float(dt), float(g)
        self.env = np.ascontiguousarray(envelope, dtype=float)
        self.base, self.top = np.ascontiguousarray(base, float), np.ascontiguousarray(top, float)
        self.leg_min = np.ascontiguousarray(leg_min, float)
        self.leg_max = np.ascontiguousarray(leg_max, float)
        self.leg_neutral = np.ascontiguousarray(leg_neutral, float)
        self.r_z = np.ascontiguousarray(r_z, float)
        self.n = max(2, int(round(st["horizon_s"] / self.dt)))
        self.blocks = M.block_lengths(self.n, min(int(st["n_blocks"]), self.n))
        self.n_u = 6 * len(self.blocks)
        self.prediction = st["prediction"]
        self.relin_every = int(st["relinearise_every"])
        self.use_clamp = bool(st["clamp"])
        self.perc, self.cond = _model(self.dt, self.g, tuple(self.r_z.tolist()),
                                      tuple(self.blocks.tolist()))
        self._cost(drive)
        self._constraints(float(st["margin"]))
        self._setup_solver()
        self.reset()

    # ----- build once -----------------------------------------------------------------------
    def _cost(self, drive: MpcDrive) -> None:
        v = drive.values
        cd = self.cond
        w_y = np.array([v[f"w_{a}"] for a in ("surge", "sway", "heave")]) / F_SCALE ** 2
        w_y = np.concatenate([w_y, np.array([v[f"w_{a}"] for a in ("roll", "pitch", "yaw")])
                              / W_SCALE ** 2])
        half = lambda k: np.maximum(np.abs(self.env[:, k, :]).max(axis=1), 1e-12)  # noqa: E731
        dofs = ("surge", "sway", "heave", "roll", "pitch", "yaw")
        w_p = np.array([v[f"pos_{d}"] for d in dofs]) / half(0) ** 2
        w_v = np.array([v["vel_trans"]] * 3 + [v["vel_rot"]] * 3) / half(1) ** 2
        w_a = np.array([v["acc_trans"]] * 3 + [v["acc_rot"]] * 3) / half(2) ** 2
        wy = np.tile(w_y, self.n)
        wm = np.tile(np.concatenate([w_p, w_v]), self.n)
        wu = np.repeat(self.blocks, 6) * np.tile(w_a, len(self.blocks))
        wp = S.weighted_product
        h = wp(cd.y_u, wy, cd.y_u) + wp(cd.m_u, wm, cd.m_u) + np.diag(wu)
        h = 0.5 * (h + h.T)
        h += np.eye(self.n_u) * 1e-9 * np.trace(h) / self.n_u
        self.H = h
        self.G = np.ascontiguousarray(cd.y_u.T * wy)         # Γ_yᵀ W, a perfect prediction
        self.F_x = wp(cd.y_u, wy, cd.y_x) + wp(cd.m_u, wm, cd.m_x)
        rho = 1.0 if self.prediction in ("hold", "fitted") else float(
            np.exp(-self.dt / v["decay_s"]))
        psi_z, psi_w = _aircraft(self.dt, self.n, rho)
        self.F_z = wp(cd.y_u, wy, psi_z)
        self.lp_gain = np.zeros(0)
        if self.prediction == "fitted":
            pred = _predictor(drive.settings["predictor"])
            pred.check_horizon(self.dt, self.n, drive._where)
            psi_w = M.stimulus_response(self.perc, pred.matrix(self.dt, self.n))
            self.lp_gain = lowpass_gains(pred.taus, self.dt)
        self.F_w = wp(cd.y_u, wy, psi_w)
        self.h = np.zeros(6 * (1 + self.lp_gain.size))
        self._no_z = np.zeros((self.n_u, 0))
        # perceived signal of level rest (absolute = deviation + this)
        s_lvl = np.array([0.0, 0.0, -self.g, 0.0, 0.0, 0.0])
        self.y_level = self.perc.C @ self.perc.steady_state(s_lvl) + self.perc.D @ s_lvl

    def _constraints(self, margin: float) -> None:
        env = self.env
        shrink = 1.0 - margin
        n_pts = len(self.cond.points)
        self.env_lo = np.concatenate([env[:, 0, 0], env[:, 1, 0]]) * shrink
        self.env_hi = np.concatenate([env[:, 0, 1], env[:, 1, 1]]) * shrink
        # each side's travel from neutral shrunk by the margin (as the envelope limits are)
        self.leg_lo = self.leg_min + margin * (self.leg_neutral - self.leg_min)
        self.leg_hi = self.leg_max - margin * (self.leg_max - self.leg_neutral)
        m = n_pts * 18
        self.A = np.zeros((m, self.n_u))
        self.A[:n_pts * 12] = self.cond.g_u
        self.lo = np.empty(self.n_u + m)
        self.hi = np.empty(self.n_u + m)
        self.lo[:self.n_u] = np.tile(env[:, 2, 0] * shrink, len(self.blocks))
        self.hi[:self.n_u] = np.tile(env[:, 2, 1] * shrink, len(self.blocks))
        self.sense = np.zeros(self.n_u + m, dtype=np.intc)
        self.sense[self.n_u:] = 8  # soft
        self.jac = np.zeros((6, 6))

    def _setup_solver(self) -> None:
        try:
            import daqp
        except ImportError:  # pragma: no cover - a declared dependency
            raise TuningError("the mpc family needs the daqp package: pip install daqp") from None
        self._daqp = daqp.Model()
        self.q = np.zeros(self.n_u)
        self.lo[self.n_u:] = -1.0
        self.hi[self.n_u:] = 1.0
        flag, _ = self._daqp.setup(self.H, self.q, self.A, self.hi, self.lo, self.sense)
        if flag < 0:
            raise TuningError(f"mpc: the QP could not be set up (DAQP flag {flag})")
        self._daqp.settings = {"rho_soft": SOFT_RHO, "iter_limit": 2000}

    # ----- per step -------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to rest at neutral; the next :meth:`step` starts the filters steady."""
        self.x = np.zeros(M.NX)
        self.z = np.zeros(M.NZ)
        self.w = np.zeros(6)
        self.u = np.zeros(6)
        self.plan = np.zeros(self.n_u)
        self.k = 0
        self.stats = MpcRun()
        self.record_qp: list | None = None

    def step(self, f_rc: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray,
             future: np.ndarray | None = None) -> np.ndarray:
        """One sample: the aircraft's specific force at the RC [m/s², body], rates [rad/s],
        angular accelerations [rad/s²]; ``future`` (N, 6) the aircraft's perceived signals of
        this and the next samples (absolute, a ``"perfect"`` prediction). Returns this sample's
        ``pose, rate, accel`` (18,)."""
        S.aircraft_stimulus(np.asarray(f_rc, float), np.asarray(omega, float),
                            np.asarray(omega_dot, float), self.r_z, self.g, self.w)
        if self.k == 0:
            self.z[:] = self.perc.steady_state(self.w)
        S.predictor_features(self.w, self.lp_gain, self.k == 0, self.h)
        q = np.empty(self.n_u)
        if future is not None:
            dev = (np.asarray(future, float) - self.y_level).reshape(-1)
            S.cost_vector(self.F_x, self.x, self._no_z, self.z[:0], self.G, dev, q)
        else:
            S.cost_vector(self.F_x, self.x, self.F_z, self.z, self.F_w, self.h, q)
        relin = self.k % self.relin_every == 0
        S.qp_vectors(self.x, q, self.cond.g_x, self.cond.g_u, self.env_lo, self.env_hi,
                     self.leg_lo, self.leg_hi, self.base, self.top, self.n_u, relin, self.A,
                     self.lo, self.hi, self.jac)
        u_qp = self._solve(q, relin)
        out = np.empty(18)
        flag = S.clamp(self.x, u_qp, self.dt, self.env, self.base, self.top, self.leg_min,
                       self.leg_max, CLAMP_STROKE_TOL, self.u)
        if not self.use_clamp:  # the QP's own command (checks of the QP alone)
            self.u[:] = u_qp
        self.stats.clamped += flag > 0
        self.stats.braked += flag == 2
        S.advance(self.x, self.z, self.u, self.w, self.perc.A, self.perc.B, self.r_z, self.g,
                  self.dt, out)
        self.k += 1
        return out

    def _solve(self, q: np.ndarray, relin: bool) -> np.ndarray:
        if self.record_qp is not None:
            self.record_qp.append((q.copy(), self.A.copy() if relin else None, self.lo.copy(),
                                   self.hi.copy()))
        d = self._daqp
        if relin:
            d.update(f=q, A=self.A, bupper=self.hi, blower=self.lo)
        else:
            d.update(f=q, bupper=self.hi, blower=self.lo)
        x, _, flag, info = d.solve()
        it = int(info["iterations"])
        self.stats.iterations += it
        self.stats.max_iterations = max(self.stats.max_iterations, it)
        if flag < 1:
            self.stats.failed += 1
            # the last plan shifted by one sample is what is left
            return self.plan[0:6] if self.blocks[0] > 1 else self.plan[6:12]
        self.plan = np.asarray(x, float)
        n1 = 12  # rows of the first constraint point (sample 1)
        r = self.A[:n1] @ self.plan
        lo, hi = self.lo[self.n_u:self.n_u + n1], self.hi[self.n_u:self.n_u + n1]
        pts = len(self.cond.points)
        rs = self.A[pts * 12:pts * 12 + 6] @ self.plan
        los = self.lo[self.n_u + pts * 12:self.n_u + pts * 12 + 6]
        his = self.hi[self.n_u + pts * 12:self.n_u + pts * 12 + 6]
        viol = max(np.max(lo - r), np.max(r - hi), np.max(los - rs), np.max(rs - his))
        self.stats.soft_violated += viol > 1e-6
        return self.plan[0:6]


class MpcDrive(MotionDrive):
    """Model predictive cueing (see the module docstring for the cost, model, constraints)."""

    FAMILY = "mpc"
    SPECS = SPECS
    SETTINGS = SETTINGS

    def _check(self) -> None:
        st = self.settings
        if st["prediction"] not in PREDICTIONS:
            raise TuningError(f"{self._where}: settings.prediction = {st['prediction']!r}: "
                              f"give one of {', '.join(PREDICTIONS)}")
        if not 2.0 <= st["horizon_s"] <= 20.0:
            raise TuningError(f"{self._where}: settings.horizon_s = {st['horizon_s']:g}: give "
                              "2-20 s (the issue asks for at least 2 s)")
        if not 1 <= st["n_blocks"] <= 40:
            raise TuningError(f"{self._where}: settings.n_blocks = {st['n_blocks']}: give 1-40")
        if not 0.0 <= st["margin"] < 0.5:
            raise TuningError(f"{self._where}: settings.margin = {st['margin']:g}: give "
                              "0 <= margin < 0.5 (a fraction of each limit)")
        if st["relinearise_every"] < 1:
            raise TuningError(f"{self._where}: settings.relinearise_every must be >= 1")
        if (st["prediction"] == "fitted") != bool(st["predictor"]):
            raise TuningError(f"{self._where}: settings.predictor names the fitted predictor's "
                              "file and goes with prediction = \"fitted\" (give both or "
                              "neither)")
        if st["predictor"]:
            _predictor(st["predictor"])

    def controller(self, prep: K.Prepared) -> MpcController:
        """An :class:`MpcController` on the prepared record's platform and interval."""
        return MpcController(self, prep.dt, prep.g, prep.envelope, prep.base, prep.top,
                             prep.leg_min, prep.leg_max, prep.leg_neutral, prep.r_z)

    def run(self, prep: K.Prepared) -> tuple[Trajectory, MpcRun]:
        """The trajectory on a prepared record and the run's counts (:class:`MpcRun`)."""
        ctl = self.controller(prep)
        inp = prep.inputs
        n = prep.n
        out = np.empty((n, 18))
        perfect = self.settings["prediction"] == "perfect"
        fut = None
        if perfect:
            pad = np.vstack([prep.perceived, np.repeat(prep.perceived[-1:], ctl.n, axis=0)])
        for k in range(n):
            if perfect:
                fut = pad[k:k + ctl.n]
            out[k] = ctl.step(inp[k, 0:3], inp[k, 3:6], inp[k, 6:9], fut)
        traj = Trajectory(pose=out[:, 0:6], rate=out[:, 6:12], accel=out[:, 12:18])
        return check_trajectory(traj, n, f"mpc drive {self.name!r}"), ctl.stats

    def trajectory(self, prep: K.Prepared) -> Trajectory:
        """The platform's commanded motion at every sample of ``prep``."""
        return self.run(prep)[0]

    def streamer(self, prep: K.Prepared) -> MpcController:
        """The controller, stepped by the real-time drive (hold or decay prediction)."""
        if self.settings["prediction"] == "perfect":
            raise TuningError(f"{self._where}: a perfect prediction needs the record's future; "
                              "the real-time drive takes prediction = \"hold\" or \"decay\"")
        return self.controller(prep)


DRIVE = MpcDrive

__all__ = ["DRIVE", "MpcController", "MpcDrive", "MpcRun", "PREDICTIONS", "SETTINGS", "SPECS"]
