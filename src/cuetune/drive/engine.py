"""The streaming engine of the real-time drive: one aircraft sample in, one platform command out.

It is the offline chain, sample by sample: the aircraft specific force is moved to the
simulator's rotation centre (Eqn 2, ``R = r_p - r_z``, DESIGN.md §1.2) with
:func:`cuetune.frames.transfer_specific_force`, and the compiled per-sample step of the offline
kernel (:func:`cuetune.kernel._step`, through :class:`cuetune.kernel.Streamer`) gives the CWA's
platform pose, the hexapod's actuator lengths and the simulator's perceived motion (Eqns 4-7).
Nothing here knows about sockets, clocks or safety.

Sample rate. The compiled step is discretised (Tustin) for one fixed interval, so the engine
runs at a fixed rate ``rate_hz`` chosen when it is built; a live source whose rate differs or
jitters is resampled by the caller (the drive loop holds the latest accepted sample, a
zero-order hold, and steps the engine once per tick of its own clock). Stepped with the samples
of a uniformly sampled record at that record's rate, the engine reproduces the offline
:func:`cuetune.kernel.run` (tests/test_drive_engine.py, to 1e-9).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .. import kernel as K
from ..errors import CuetuneError
from ..frames import G0
from ..perception import CANAL, OTOLITH
from ..platform import Platform
from ..tuning import MotionTuningSet

#: where a source's specific force is measured
POINTS = ("cg", "pilot")


def check_engine_inputs(rate_hz: float, pilot_offset_m: Any) -> np.ndarray:
    """An engine's rate (1-5000 Hz) and the pilot's head from the c.g. (3 finite numbers, m,
    body axes), refused with the value when wrong; returns the offset as a (3,) array."""
    if not (np.isfinite(rate_hz) and 1.0 <= rate_hz <= 5000.0):
        raise CuetuneError(f"engine rate {rate_hz!r} Hz: expected 1-5000 Hz")
    r_p = np.asarray(pilot_offset_m, dtype=np.float64).reshape(-1)
    if r_p.shape != (3,) or not np.all(np.isfinite(r_p)):
        raise CuetuneError(f"pilot offset {pilot_offset_m!r}: expected 3 finite numbers [m]")
    return r_p


@nb.njit(cache=True)
def _transfer(f: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray, r: np.ndarray,
              out: np.ndarray) -> None:
    """``out = f + omega_dot × r + omega × (omega × r)`` (Eqns 2, 3) for one sample.

    The formula of :func:`cuetune.frames.transfer_specific_force`, compiled for one sample
    (``numpy.cross`` costs about 15 µs a call on 3-vectors; tests check the two agree).
    """
    wx, wy, wz = omega[0], omega[1], omega[2]
    rx, ry, rz = r[0], r[1], r[2]
    cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx  # omega × r
    out[0] = f[0] + (omega_dot[1] * rz - omega_dot[2] * ry) + (wy * cz - wz * cy)
    out[1] = f[1] + (omega_dot[2] * rx - omega_dot[0] * rz) + (wz * cx - wx * cz)
    out[2] = f[2] + (omega_dot[0] * ry - omega_dot[1] * rx) + (wx * cy - wy * cx)


@dataclass(frozen=True)
class _StreamArrays:
    """What :class:`cuetune.kernel.Streamer` reads of a prepared record (no record needed)."""

    perc_coef: np.ndarray
    dt: float
    g: float
    base: np.ndarray
    top: np.ndarray
    r_z: np.ndarray


class Engine:
    """The CWA, platform and simulator perception stepped one sample at a time.

    Parameters
    ----------
    mts : MotionTuningSet
    platform : Platform
        Envelope, hexapod and ``r_z`` (pilot's head from the rotation centre, cab body axes [m]).
    pilot_offset_m : (3,) array, m
        Pilot's head from the aircraft c.g., aircraft body axes (``r_p``).
    rate_hz : float, Hz
        The fixed rate the filters are discretised for; call :meth:`step` at this rate.

    Notes
    -----
    The first :meth:`step` starts every filter in the steady state of that sample, as the
    offline run does (DESIGN.md §1.6). :meth:`reset` starts over.
    """

    def __init__(self, mts: MotionTuningSet, platform: Platform, pilot_offset_m: Any,
                 rate_hz: float) -> None:
        r_p = check_engine_inputs(rate_hz, pilot_offset_m)
        ka = platform.kernel_arrays()
        self.platform = platform
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.pilot_offset_m = r_p
        self.r_z_m = np.array(ka.r_z)
        #: c.g. to rotation centre mapped onto the aircraft, ``r_p - r_z`` [m] (Eqn 2)
        self.R_m = r_p - self.r_z_m
        self._params = mts.to_params()
        self._arrays = _StreamArrays(
            perc_coef=K.design_perception(OTOLITH, CANAL, self.dt), dt=self.dt, g=G0,
            base=ka.base, top=ka.top, r_z=ka.r_z)
        self.leg_neutral_m = np.array(ka.leg_neutral)
        self._f = np.empty(3)
        self._r_pilot = np.ascontiguousarray(-self.r_z_m)
        self.reset()

    def reset(self) -> None:
        """Forget the filter states: the next :meth:`step` starts in its own steady state."""
        self._streamer = K.Streamer(self._params, self._arrays)  # type: ignore[arg-type]

    def f_rc(self, f: Any, omega: Any, omega_dot: Any, point: str = "cg") -> np.ndarray:
        """Aircraft specific force at the simulator's rotation centre (Eqn 2) [m/s²], body axes.

        ``f`` is measured at the c.g. (``point="cg"``, moved by ``R = r_p - r_z``) or at the
        pilot's head (``"pilot"``, moved by ``-r_z``). The formula is
        :func:`cuetune.frames.transfer_specific_force`'s, compiled for one sample.
        """
        if point == "cg":
            r = self.R_m
        elif point == "pilot":
            r = self._r_pilot
        else:
            raise CuetuneError(f"specific-force point {point!r}: expected one of {POINTS}")
        out = np.empty(3)
        _transfer(np.asarray(f, dtype=np.float64), np.asarray(omega, dtype=np.float64),
                  np.asarray(omega_dot, dtype=np.float64), r, out)
        return out

    def step(self, f: Any, omega: Any, omega_dot: Any, point: str = "cg") -> np.ndarray:
        """Advance one interval ``dt`` with one aircraft sample.

        Parameters
        ----------
        f : (3,) array, m/s²
            Aircraft specific force, body axes, at ``point`` (``"cg"`` or ``"pilot"``).
        omega : (3,) array, rad/s
            Body rates p, q, r.
        omega_dot : (3,) array, rad/s²
            Body angular accelerations.

        Returns
        -------
        (N_OUT,) array
            The kernel's outputs (slots ``cuetune.kernel.O_*``): pose ``O_POS``/``O_BETA``
            (surge, sway, heave [m], inertial, heave down; roll, pitch, yaw [rad]), actuator
            lengths ``O_LEG`` [m], simulator perceived motion ``O_PF``/``O_PW``, ...
        """
        om = np.asarray(omega, dtype=np.float64)
        od = np.asarray(omega_dot, dtype=np.float64)
        return self._streamer.step(self.f_rc(f, om, od, point), om, od)


def pose_of(out: np.ndarray) -> np.ndarray:
    """The 6-DOF pose (surge, sway, heave [m], roll, pitch, yaw [rad]) of an engine output."""
    return np.concatenate([out[K.O_POS:K.O_POS + 3], out[K.O_BETA:K.O_BETA + 3]])


def legs_of(out: np.ndarray) -> np.ndarray:
    """The 6 actuator lengths [m] of an engine output."""
    return out[K.O_LEG:K.O_LEG + 6].copy()
