"""LQ-optimal washout (Sivan, Ish-Shalom and Huang 1982; Telban and Cardullo 2005).

Each channel is an infinite-horizon LQ problem on a linear model of the platform, the pilot's
vestibular system (the otolith and canal of :mod:`cuetune.perception`, Eqns 6, 7) and the
aircraft's motion (first-order filtered white noise). The cost weighs the difference between
what the pilot would perceive in the simulator and in the aircraft, the platform's excursion and
its acceleration; the algebraic Riccati equation (:func:`cuetune.mda.linear.solve_lq`) gives
the gain, and the closed loop, driven by the aircraft's measured motion in place of the noise
model's state, is the washout filter: a linear system run by the compiled LTI loop.

Four channels (small-angle design, at the rotation centre):

* ``x``: surge and pitch together (inputs ``f_x`` and ``q``; ``f_x,sim ≈ ẍ + g θ``),
* ``y``: sway and roll together (inputs ``f_y`` and ``p``; ``f_y,sim ≈ ÿ - g φ``),
* ``z``: heave (input ``f_z + g``, the increment from 1 g level; ``f_z,sim + g ≈ z̈``),
* ``yaw`` (input ``r``).

The controls are the platform's linear and angular accelerations, so the pose, its rate and
acceleration all come from the filter states (no differencing), as in the kernel. docs/mda.md
gives the equations, the sources and what was chosen where they are silent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import kernel as K
from ..errors import TuningError
from ..ocp.chain import Trajectory
from ..perception import CANAL, OTOLITH, TransferFunction
from .base import MotionDrive, ParamSpec
from .linear import LQSolution, simulate, solve_lq, tf_state_space


@dataclass(frozen=True)
class ChannelDesign:
    """One channel's LQ design and the washout filter it gives.

    Attributes
    ----------
    A, B, Q, R, N : arrays
        The augmented LQ problem, state ``[otolith error, canal error, pos, vel, ang, rate,
        noise f, noise ω]`` (the parts the channel has), controls ``[acc, angacc]``.
    lq : LQSolution
    F_A, F_B, F_C, F_D : arrays
        The washout filter: state ``z`` (vestibular error and platform states), input the
        aircraft's ``[f, ω]`` (those the channel has), output ``[pos, vel, acc, ang, rate,
        angacc]`` (NaN-free zeros for a DOF the channel does not move).
    inputs : tuple of str
        ``"f"`` and/or ``"w"``: which aircraft signals the filter takes.
    """

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    lq: LQSolution
    F_A: np.ndarray
    F_B: np.ndarray
    F_C: np.ndarray
    F_D: np.ndarray
    inputs: tuple[str, ...]


def design_channel(*, translation: bool, rotation: bool, tilt_sign: float, g: float,
                   w_f: float, w_w: float, q_pos: float, q_vel: float, q_ang: float,
                   q_rate: float, r_acc: float, r_angacc: float, beta: float,
                   lever: float = 0.0, otolith: TransferFunction = OTOLITH,
                   canal: TransferFunction = CANAL) -> ChannelDesign:
    """Build and solve one channel's LQ problem (see docs/mda.md, "LQ-optimal washout").

    Parameters
    ----------
    translation, rotation : bool
        Whether the channel moves a linear DOF (with the otolith) and/or an angular DOF (with
        the canal).
    tilt_sign : float
        ``c`` in ``f_sim ≈ acc + c g ang``: +1 pitch-surge, -1 roll-sway, 0 none.
    g : float, m/s²
    w_f, w_w : float
        Weights of the perceived specific-force error [(m/s²)⁻²] and angular-rate error
        [(rad/s)⁻²].
    q_pos, q_vel, q_ang, q_rate : float
        Weights of the platform's displacement [m⁻²], velocity [(m/s)⁻²], angle [rad⁻²],
        angular rate [(rad/s)⁻²].
    r_acc, r_angacc : float
        Weights of the platform's linear [(m/s²)⁻²] and angular [(rad/s²)⁻²] acceleration.
    beta : float, rad/s
        Break frequency of the first-order filter that models the aircraft's motion as
        filtered white noise (``ṅ = -β n + w``).
    lever : float, m
        ``l`` in ``f_sim ≈ acc + c g ang + l angacc``: the head's tangential specific force
        from the angular acceleration (Eqn 5 linearised; ``r_z,z`` for pitch, ``-r_z,z`` for
        roll), so that the design sees the specific force at the head.
    otolith, canal : TransferFunction
        The vestibular models (default Eqns 6, 7); any proper SISO model.
    """
    blocks = []  # (name, size)
    Ao, Bo, Co, Do = tf_state_space(otolith) if translation else (np.zeros((0, 0)),) * 4
    Ac, Bc, Cc, Dc = tf_state_space(canal) if rotation else (np.zeros((0, 0)),) * 4
    no, nc = Ao.shape[0], Ac.shape[0]
    nt = 2 if translation else 0
    nr = 2 if rotation else 0
    nn = int(translation) + int(rotation)
    nz = no + nc + nt + nr
    n = nz + nn
    m = int(translation) + int(rotation)
    io, ic, it, ir, inn = 0, no, no + nc, no + nc + nt, nz
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    Ce = np.zeros((m, n))  # perceived errors [e_f, e_w]
    De = np.zeros((m, m))
    ua = 0  # control index of acc
    ur = int(translation)  # of angacc
    nf = inn  # noise state of f
    nw = inn + int(translation)
    ef, ew = 0, int(translation)
    if translation:
        # otolith on the specific-force difference  d = acc + c g ang - f
        A[io:io + no, io:io + no] = Ao
        B[io:io + no, ua] = Bo[:, 0]
        A[io:io + no, nf] = -Bo[:, 0]
        Ce[ef, io:io + no] = Co[0]
        De[ef, ua] = Do[0, 0]
        Ce[ef, nf] = -Do[0, 0]
        if rotation:
            A[io:io + no, ir] = tilt_sign * g * Bo[:, 0]
            Ce[ef, ir] += tilt_sign * g * Do[0, 0]
            B[io:io + no, ur] = lever * Bo[:, 0]
            De[ef, ur] = lever * Do[0, 0]
        A[it, it + 1] = 1.0  # pos' = vel, vel' = acc
        B[it + 1, ua] = 1.0
        A[nf, nf] = -beta
        blocks.append("f")
    if rotation:
        # canal on the rate difference  rate - ω
        A[ic:ic + nc, ic:ic + nc] = Ac
        A[ic:ic + nc, ir + 1] = Bc[:, 0]
        A[ic:ic + nc, nw] = -Bc[:, 0]
        Ce[ew, ic:ic + nc] = Cc[0]
        Ce[ew, ir + 1] += Dc[0, 0]
        Ce[ew, nw] = -Dc[0, 0]
        A[ir, ir + 1] = 1.0  # ang' = rate, rate' = angacc
        B[ir + 1, ur] = 1.0
        A[nw, nw] = -beta
        blocks.append("w")
    we = np.diag([w for w, on in ((w_f, translation), (w_w, rotation)) if on])
    qd = np.zeros(n)
    if translation:
        qd[it], qd[it + 1] = q_pos, q_vel
    if rotation:
        qd[ir], qd[ir + 1] = q_ang, q_rate
    ru = np.diag([r for r, on in ((r_acc, translation), (r_angacc, rotation)) if on])
    Q = Ce.T @ we @ Ce + np.diag(qd)
    N = Ce.T @ we @ De
    R = ru + De.T @ we @ De
    lq = solve_lq(A, B, Q, R, N)
    Kz, Kn = lq.K[:, :nz], lq.K[:, nz:]
    FA = A[:nz, :nz] - B[:nz] @ Kz
    FB = A[:nz, nz:] - B[:nz] @ Kn
    FC = np.zeros((6, nz))
    FD = np.zeros((6, nn))
    if translation:
        FC[0, it], FC[1, it + 1] = 1.0, 1.0
        FC[2], FD[2] = -Kz[ua], -Kn[ua]
    if rotation:
        FC[3, ir], FC[4, ir + 1] = 1.0, 1.0
        FC[5], FD[5] = -Kz[ur], -Kn[ur]
    return ChannelDesign(A=A, B=B, Q=Q, R=R, N=N, lq=lq, F_A=FA, F_B=FB, F_C=FC, F_D=FD,
                         inputs=tuple(blocks))


def _w(name: str, default: float, lo: float, hi: float, unit: str, what: str) -> ParamSpec:
    return ParamSpec(name, default, lo, hi, unit, what, valid_lo=1e-12, valid_hi=1e12, log=True)


def _w0(name: str, default: float, lo: float, hi: float, unit: str, what: str) -> ParamSpec:
    """A weight that may be zero (searched linearly)."""
    return ParamSpec(name, default, lo, hi, unit, what, valid_lo=0.0, valid_hi=1e12)


_SPECS: list[ParamSpec] = []
for _c, _dof, _ang in (("x", "surge", "pitch"), ("y", "sway", "roll")):
    _SPECS += [
        _w(f"w_rot_{_c}", 30.0, 0.1, 1e5, "(m/s^2)^2/(rad/s)^2",
           f"{_ang} canal error weight relative to the {_dof} otolith error (weight 1)"),
        _w(f"q_pos_{_c}", 10.0, 1e-3, 1e4, "(m/s^2)^2/m^2", f"{_dof} displacement weight"),
        _w0(f"q_vel_{_c}", 1.0, 0.0, 1e3, "(m/s^2)^2/(m/s)^2", f"{_dof} velocity weight"),
        _w(f"q_ang_{_c}", 1.0, 1e-3, 1e4, "(m/s^2)^2/rad^2", f"{_ang} angle weight"),
        _w0(f"q_rate_{_c}", 1.0, 0.0, 1e4, "(m/s^2)^2/(rad/s)^2", f"{_ang} rate weight"),
        _w(f"r_acc_{_c}", 1.0, 1e-4, 1e3, "(m/s^2)^2/(m/s^2)^2", f"{_dof} acceleration weight"),
        _w(f"r_angacc_{_c}", 0.1, 1e-5, 1e3, "(m/s^2)^2/(rad/s^2)^2",
           f"{_ang} angular acceleration weight"),
    ]
_SPECS += [
    _w("q_pos_z", 10.0, 1e-3, 1e4, "(m/s^2)^2/m^2", "heave displacement weight"),
    _w0("q_vel_z", 1.0, 0.0, 1e3, "(m/s^2)^2/(m/s)^2", "heave velocity weight"),
    _w("r_acc_z", 1.0, 1e-4, 1e3, "-", "heave acceleration weight"),
    _w("q_ang_yaw", 1.0, 1e-4, 1e4, "(rad/s)^2/rad^2", "yaw angle weight (canal error 1)"),
    _w0("q_rate_yaw", 0.1, 0.0, 1e3, "-", "yaw rate weight"),
    _w("r_angacc_yaw", 0.01, 1e-5, 1e2, "(rad/s)^2/(rad/s^2)^2", "yaw angular acceleration "
       "weight"),
    ParamSpec("beta", 1.0, 0.05, 20.0, "rad/s", "break frequency of the aircraft-motion "
              "noise model (all channels)", valid_lo=1e-3, valid_hi=1e3, log=True),
]


class OptimalWashout(MotionDrive):
    """LQ-optimal washout (see the module docstring and docs/mda.md)."""

    FAMILY = "optimal"
    SPECS = tuple(_SPECS)

    def designs(self, g: float = 9.80665, r_z: np.ndarray | None = None
                ) -> dict[str, ChannelDesign]:
        """The four channels' LQ designs ``{"x", "y", "z", "yaw"}``.

        ``r_z`` (3,) [m]: the head from the rotation centre (cab axes; default the RC itself),
        whose lever arm the coupled channels' otolith sees.
        """
        v = self._values
        rz = 0.0 if r_z is None else float(np.asarray(r_z)[2])
        # the designs are continuous (the record's step enters only the discretisation): a
        # drive run on many records or sines (cuetune.mda.frequency) solves them once
        cache = self.__dict__.setdefault("_designs", {})
        if (g, rz) in cache:
            return cache[(g, rz)]
        out = {}
        for c, sign in (("x", 1.0), ("y", -1.0)):
            out[c] = design_channel(
                translation=True, rotation=True, tilt_sign=sign, g=g, w_f=1.0,
                lever=sign * rz,
                w_w=v[f"w_rot_{c}"], q_pos=v[f"q_pos_{c}"], q_vel=v[f"q_vel_{c}"],
                q_ang=v[f"q_ang_{c}"], q_rate=v[f"q_rate_{c}"], r_acc=v[f"r_acc_{c}"],
                r_angacc=v[f"r_angacc_{c}"], beta=v["beta"])
        out["z"] = design_channel(
            translation=True, rotation=False, tilt_sign=0.0, g=g, w_f=1.0, w_w=0.0,
            q_pos=v["q_pos_z"], q_vel=v["q_vel_z"], q_ang=0.0, q_rate=0.0,
            r_acc=v["r_acc_z"], r_angacc=1.0, beta=v["beta"])
        out["yaw"] = design_channel(
            translation=False, rotation=True, tilt_sign=0.0, g=g, w_f=0.0, w_w=1.0,
            q_pos=0.0, q_vel=0.0, q_ang=v["q_ang_yaw"], q_rate=v["q_rate_yaw"], r_acc=1.0,
            r_angacc=v["r_angacc_yaw"], beta=v["beta"])
        for c, d in out.items():
            if not np.all(np.isfinite(d.lq.K)) or np.max(np.linalg.eigvals(d.F_A).real) >= 0:
                raise TuningError(f"{self._where}: the LQ design of channel {c!r} has no "
                                  "stable solution; raise its position weights")
        cache[(g, rz)] = out
        return out

    def trajectory(self, prep: K.Prepared) -> Trajectory:
        """Run the four washout filters on the record (compiled Tustin loop)."""
        inp = prep.inputs
        fp = prep.f_pilot  # the aircraft's specific force at the head: what the VMPE compares
        sig = {
            "x": np.column_stack([fp[:, 0], inp[:, 4]]),  # f_x, q
            "y": np.column_stack([fp[:, 1], inp[:, 3]]),  # f_y, p
            "z": fp[:, [2]] + prep.g,  # f_z + g
            "yaw": inp[:, [5]],  # r
        }
        pose = np.zeros((prep.n, 6))
        rate = np.zeros((prep.n, 6))
        acc = np.zeros((prep.n, 6))
        where = {"x": (0, 4), "y": (1, 3), "z": (2, None), "yaw": (None, 5)}
        for c, d in self.designs(prep.g, prep.r_z).items():
            out = simulate(d.F_A, d.F_B, d.F_C, d.F_D, sig[c], prep.dt)
            lin, rot = where[c]
            if lin is not None:
                pose[:, lin], rate[:, lin], acc[:, lin] = out[:, 0], out[:, 1], out[:, 2]
            if rot is not None:
                pose[:, rot], rate[:, rot], acc[:, rot] = out[:, 3], out[:, 4], out[:, 5]
        return Trajectory(pose=pose, rate=rate, accel=acc)


DRIVE = OptimalWashout
