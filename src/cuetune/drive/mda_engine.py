"""A drive engine for any motion drive algorithm family with a streamer (e.g. ``"mpc"``).

The same interface as :class:`cuetune.drive.engine.Engine` (``reset``, ``f_rc``, ``step``
returning the kernel's output slots), so that :class:`cuetune.drive.loop.Drive` and its safety
stage take it unchanged: the family's streamer (:meth:`cuetune.mda.base.MotionDrive.streamer`)
gives the pose, rate and acceleration of each sample; this fills ``O_POS``/``O_VEL``/``O_ACC``,
``O_BETA``/``O_BETA_D``/``O_BETA_DD`` and the actuator lengths ``O_LEG`` (the hexapod's inverse
kinematics); the other slots (the simulator's perceived motion) are NaN: the offline chain
judges them (:mod:`cuetune.ocp.chain`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import kernel as K
from ..frames import G0
from ..perception import CANAL, OTOLITH
from ..platform import Platform
from .engine import Engine, check_engine_inputs


@dataclass(frozen=True)
class StreamPrep:
    """What a family's streamer reads of a prepared record, without a record (the fields of
    :class:`cuetune.kernel.Prepared` that no aircraft sample sets)."""

    perc_coef: np.ndarray
    dt: float
    g: float
    base: np.ndarray
    top: np.ndarray
    r_z: np.ndarray
    envelope: np.ndarray
    leg_min: np.ndarray
    leg_max: np.ndarray
    leg_neutral: np.ndarray


class MdaEngine(Engine):
    """A family's streamer stepped one sample at a time, in the drive's engine interface.

    Parameters
    ----------
    drive : cuetune.mda.base.MotionDrive
        A family with :meth:`~cuetune.mda.base.MotionDrive.streamer`.
    platform : Platform
    pilot_offset_m : (3,) array, m
        Pilot's head from the aircraft c.g., body axes (``r_p``).
    rate_hz : float, Hz
        The fixed rate the family is built for; call :meth:`step` at this rate.
    """

    def __init__(self, drive: Any, platform: Platform, pilot_offset_m: Any,
                 rate_hz: float) -> None:
        r_p = check_engine_inputs(rate_hz, pilot_offset_m)
        ka = platform.kernel_arrays()
        self.drive = drive
        self.platform = platform
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.pilot_offset_m = r_p
        self.r_z_m = np.array(ka.r_z)
        self.R_m = r_p - self.r_z_m
        self.leg_neutral_m = np.array(ka.leg_neutral)
        self._r_pilot = np.ascontiguousarray(-self.r_z_m)
        self._prep = StreamPrep(
            perc_coef=K.design_perception(OTOLITH, CANAL, self.dt), dt=self.dt, g=G0,
            base=ka.base, top=ka.top, r_z=ka.r_z, envelope=ka.envelope, leg_min=ka.leg_min,
            leg_max=ka.leg_max, leg_neutral=ka.leg_neutral)
        self._streamer = drive.streamer(self._prep)

    def reset(self) -> None:
        """Start over: the next :meth:`step` starts the family in its steady state (the
        streamer's own ``reset`` where it has one, else a new streamer)."""
        if hasattr(self._streamer, "reset"):
            self._streamer.reset()
        else:
            self._streamer = self.drive.streamer(self._prep)

    def step(self, f: Any, omega: Any, omega_dot: Any, point: str = "cg") -> np.ndarray:
        """Advance one interval with one aircraft sample (see :meth:`Engine.step`)."""
        om = np.asarray(omega, dtype=np.float64)
        od = np.asarray(omega_dot, dtype=np.float64)
        y = self._streamer.step(self.f_rc(f, om, od, point), om, od)
        out = np.full(K.N_OUT, np.nan)
        out[K.O_POS:K.O_POS + 3] = y[0:3]
        out[K.O_BETA:K.O_BETA + 3] = y[3:6]
        out[K.O_VEL:K.O_VEL + 3] = y[6:9]
        out[K.O_BETA_D:K.O_BETA_D + 3] = y[9:12]
        out[K.O_ACC:K.O_ACC + 3] = y[12:15]
        out[K.O_BETA_DD:K.O_BETA_DD + 3] = y[15:18]
        out[K.O_LEG:K.O_LEG + 6] = self.platform.leg_lengths(y[0:3], y[3:6])
        return out
