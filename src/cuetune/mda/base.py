"""One interface for a motion drive algorithm (MDA): a family with named, bounded parameters.

A *family* (``"cwa"``, ``"optimal"``, ``"adaptive"``, ``"mpc"``) turns the aircraft's motion at
the simulator's rotation centre (RC) into the platform's commanded motion at the RC at every
record sample. Everything after the MDA is shared and is the project's own forward chain
(:mod:`cuetune.ocp.chain`): the cab's specific force and rates (Eqns 4, 5), the otolith and
canal (Eqns 6, 7), the metrics (Eqns 8-14), the envelope per DOF and every actuator's stroke by
the true inverse kinematics. A non-CWA family is therefore judged exactly as the CWA is; the CWA
itself, expressed through this interface (:class:`cuetune.mda.cwa.CwaDrive`), reproduces the
kernel's metric sums (tests/test_mda_interface.py).

The contract of a family (subclass :class:`MotionDrive`)
--------------------------------------------------------
* ``FAMILY``: its name (the ``family`` key of its file).
* ``SPECS``: a tuple of :class:`ParamSpec`, the tunable float parameters in vector order, each
  with a default, default search bounds, hard validity limits, a unit and a description.
* ``SETTINGS``: a dict ``name -> default`` of fixed (not tuned) options: numbers, strings or
  booleans (e.g. a prediction mode, a horizon). Optional.
* :meth:`MotionDrive.trajectory` ``(prep) -> Trajectory``: the platform motion at every sample
  of a prepared record (:class:`cuetune.kernel.Prepared`): ``prep.inputs[:, 0:3]`` the
  aircraft's specific force at the RC [m/s², body axes, level at rest ``(0, 0, -g)``],
  ``prep.inputs[:, 3:6]`` its body rates [rad/s], ``prep.inputs[:, 6:9]`` their derivatives
  [rad/s²]; ``prep.dt`` [s], ``prep.g`` [m/s²]; the platform's envelope ``prep.envelope``
  ``(6 DOF, 3 kinds, [min, max])`` and joints ``prep.base``/``prep.top`` for a family that uses
  its limits. The result is a :class:`cuetune.ocp.chain.Trajectory`: ``pose``, ``rate``,
  ``accel`` ``(N, 6)``: surge, sway, heave of the RC [m, m/s, m/s², inertial NED, heave
  positive down], then roll, pitch, yaw Euler angles (3-2-1) [rad, rad/s, rad/s²]. The three
  must be consistent (``rate`` the derivative of ``pose``, ``accel`` of ``rate``): the chain
  takes the cab's specific force from ``accel`` and the body rates from the Euler rates. The
  loop over samples must be compiled (numba); start in the steady state of the first sample
  (the kernel's convention) so that a record begun in steady flight starts at rest.
* Optionally :meth:`MotionDrive.streamer` ``(prep) -> Stepper`` for a real-time drive: an
  object whose ``step(f_rc, omega, omega_dot)`` returns the 18 values ``pose, rate, accel`` of
  one sample (the first call starts in its steady state).

Parameters are read and written with the rest of the file (:func:`cuetune.mda.load_drive`)::

    family = "optimal"
    name = "heliflight-r-optimal"
    description = "..."
    [parameters]              # any subset of SPECS; the others keep their defaults
    w_surge = 1.0
    [bounds]                  # optional search bounds, inside the hard validity limits
    w_surge = [0.1, 10.0]
    [settings]                # optional fixed options of the family
    prediction = "hold"

A file without ``family`` (or ``family = "cwa"``) is a classical MTS (:mod:`cuetune.tuning`),
its numbers unchanged.
"""

from __future__ import annotations

import difflib
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from .. import kernel as K
from ..errors import TuningError
from ..fileio import write_text_atomically
from ..ocp.chain import Trajectory

Setting = float | int | str | bool


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter of a family.

    Attributes
    ----------
    name : str
        Key in the ``[parameters]`` table (a TOML bare key: letters, digits, ``_``, ``.``).
    default : float
        Value when the file does not give it.
    lo, hi : float
        Default search bounds of the optimiser (``lo <= default <= hi``).
    unit : str
        SI unit of the value (``"-"`` dimensionless, ``"rad/s"``, ``"(m/s^2)^-2"``...).
    description : str
        What it does, one line.
    valid_lo, valid_hi : float
        Hard validity limits: a value or a bound outside them is refused.
    log : bool
        Whether the optimiser should search it on a log scale (weights spanning decades).
    """

    name: str
    default: float
    lo: float
    hi: float
    unit: str
    description: str
    valid_lo: float = -math.inf
    valid_hi: float = math.inf
    log: bool = False

    def __post_init__(self) -> None:
        if not (self.valid_lo <= self.lo <= self.default <= self.hi <= self.valid_hi):
            raise ValueError(f"parameter {self.name}: need valid_lo <= lo <= default <= hi <= "
                             f"valid_hi, got {self.valid_lo}, {self.lo}, {self.default}, "
                             f"{self.hi}, {self.valid_hi}")
        if self.log and self.lo <= 0:
            raise ValueError(f"parameter {self.name}: a log-scale bound must be > 0")


class Stepper(Protocol):
    """A family run one sample at a time (a real-time drive)."""

    def step(self, f_rc: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray) -> np.ndarray:
        """Advance one sample; return ``pose, rate, accel`` (18,) as :class:`Trajectory`."""
        ...


class MotionDrive(ABC):
    """A motion drive algorithm with named, bounded parameters (see the module docstring).

    Parameters
    ----------
    values : mapping name -> float, optional
        Parameter values; the others keep :attr:`ParamSpec.default`.
    name, description : str
    bounds : mapping name -> (lo, hi), optional
        Search bounds replacing the defaults, inside the validity limits.
    settings : mapping name -> number, str or bool, optional
        Fixed options (keys of :attr:`SETTINGS`; same type as the default).
    where : str
        The file or preset, for error messages.

    Raises
    ------
    TuningError
        Unknown parameter, bound or setting (with the nearest name), a value that is not a
        finite number, a value or bound outside its validity limits, ``lo > hi``.
    """

    FAMILY: ClassVar[str] = ""
    SPECS: ClassVar[tuple[ParamSpec, ...]] = ()
    SETTINGS: ClassVar[dict[str, Setting]] = {}

    def __init__(self, values: Mapping[str, float] | None = None, *, name: str = "",
                 description: str = "", bounds: Mapping[str, Sequence[float]] | None = None,
                 settings: Mapping[str, Setting] | None = None, where: str = "") -> None:
        self.name = name or self.FAMILY
        self.description = description
        self._where = where or f"{self.FAMILY} drive {self.name!r}"
        specs = {s.name: s for s in self.SPECS}
        vals = {s.name: s.default for s in self.SPECS}
        for key, v in (values or {}).items():
            spec = self._spec(key, "parameter")
            vals[key] = self._number(v, f"parameters.{key}")
            if not spec.valid_lo <= vals[key] <= spec.valid_hi:
                raise TuningError(f"{self._where}: parameters.{key} = {vals[key]:g} is outside "
                                  f"[{spec.valid_lo:g}, {spec.valid_hi:g}] {spec.unit}")
        self._values = vals
        bnd = {s.name: (s.lo, s.hi) for s in self.SPECS}
        for key, pair in (bounds or {}).items():
            spec = self._spec(key, "bound")
            ok = isinstance(pair, list | tuple) and len(pair) == 2
            if not ok:
                raise TuningError(f"{self._where}: bounds.{key} = {pair!r}: give [min, max]")
            lo = self._number(pair[0], f"bounds.{key}")
            hi = self._number(pair[1], f"bounds.{key}")
            if lo > hi or lo < spec.valid_lo or hi > spec.valid_hi:
                raise TuningError(f"{self._where}: bounds.{key} = [{lo:g}, {hi:g}]: need min <= "
                                  f"max inside [{spec.valid_lo:g}, {spec.valid_hi:g}] "
                                  f"{spec.unit}")
            if spec.log and lo <= 0:
                raise TuningError(f"{self._where}: bounds.{key}: a log-scale bound must be > 0")
            bnd[key] = (lo, hi)
        self._bounds = bnd
        self._specs = specs
        sets = dict(self.SETTINGS)
        for key, v in (settings or {}).items():
            if key not in sets:
                self._unknown(key, list(sets), "setting")
            want = type(sets[key])
            if want is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if not isinstance(v, want) or (want is int and isinstance(v, bool)):
                raise TuningError(f"{self._where}: settings.{key} = {v!r}: give a "
                                  f"{want.__name__} (default {sets[key]!r})")
            sets[key] = v
        self.settings = sets
        self._check()

    # ----- validation helpers ---------------------------------------------------------------
    def _unknown(self, key: str, known: list[str], what: str) -> None:
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise TuningError(f"{self._where}: unknown {what} {key!r} of family {self.FAMILY!r}"
                          f"{hint}; known: {', '.join(known) or '(none)'}")

    def _spec(self, key: str, what: str) -> ParamSpec:
        for s in self.SPECS:
            if s.name == key:
                return s
        self._unknown(key, [s.name for s in self.SPECS], what)
        raise AssertionError  # unreachable

    def _number(self, v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise TuningError(f"{self._where}: {where} = {v!r}: give a number")
        x = float(v)
        if not math.isfinite(x):
            raise TuningError(f"{self._where}: {where} = {v!r}: give a finite number")
        return x

    def _check(self) -> None:  # noqa: B027 (a hook with nothing to check by default)
        """Extra family-specific validation of values and settings (override; raise
        :class:`TuningError`)."""

    # ----- parameters -----------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in vector order (:attr:`SPECS` order)."""
        return tuple(s.name for s in self.SPECS)

    @property
    def values(self) -> dict[str, float]:
        """A copy of ``name -> value``."""
        return dict(self._values)

    def value(self, name: str) -> float:
        """The value of parameter ``name``."""
        return self._values[self._spec(name, "parameter").name]

    def vector(self) -> np.ndarray:
        """Parameter values in :attr:`names` order."""
        return np.array([self._values[n] for n in self.names], dtype=float)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper search bounds in :attr:`names` order."""
        lo = np.array([self._bounds[n][0] for n in self.names], dtype=float)
        hi = np.array([self._bounds[n][1] for n in self.names], dtype=float)
        return lo, hi

    def log_scale(self) -> np.ndarray:
        """Which parameters are searched on a log scale, in :attr:`names` order (bool)."""
        return np.array([s.log for s in self.SPECS], dtype=bool)

    def spec(self, name: str) -> ParamSpec:
        """The :class:`ParamSpec` of parameter ``name``."""
        return self._spec(name, "parameter")

    def with_values(self, values: np.ndarray | Mapping[str, float], name: str | None = None
                    ) -> MotionDrive:
        """A copy with some parameters replaced (a vector in :attr:`names` order, or a dict)."""
        if not isinstance(values, Mapping):
            arr = np.asarray(values, dtype=float)
            if arr.shape != (len(self.names),):
                raise TuningError(f"{self._where}: expected {len(self.names)} values, got "
                                  f"{arr.shape}")
            values = dict(zip(self.names, arr.tolist(), strict=True))
        vals = {**self._values, **values}
        return type(self)(vals, name=self.name if name is None else name,
                          description=self.description, bounds=self._bounds,
                          settings=self.settings, where=self._where)

    # ----- the algorithm --------------------------------------------------------------------
    @abstractmethod
    def trajectory(self, prep: K.Prepared) -> Trajectory:
        """The platform's commanded motion at the RC at every sample of ``prep``."""

    def streamer(self, prep: K.Prepared) -> Stepper:
        """A one-sample-at-a-time runner (real-time drive); not every family has one."""
        raise TuningError(f"family {self.FAMILY!r} has no real-time streamer")

    # ----- files ----------------------------------------------------------------------------
    def to_toml(self) -> str:
        """The drive as TOML text (loads back to the same values, bounds and settings)."""
        lines = [f"family = {_q(self.FAMILY)}", f"name = {_q(self.name)}"]
        if self.description:
            lines.append(f"description = {_q(self.description)}")
        lines.append("\n[parameters]")
        for s in self.SPECS:
            lines.append(f"{s.name} = {_f(self._values[s.name])}   # {s.unit}: "
                         f"{s.description}")
        changed = [s for s in self.SPECS if self._bounds[s.name] != (s.lo, s.hi)]
        if changed:
            lines.append("\n[bounds]")
            for s in changed:
                lo, hi = self._bounds[s.name]
                lines.append(f"{s.name} = [{_f(lo)}, {_f(hi)}]")
        if self.settings:
            lines.append("\n[settings]")
            for k, v in self.settings.items():
                lines.append(f"{k} = {_setting(v)}")
        return "\n".join(lines) + "\n"

    def save(self, path: str | Path) -> Path:
        """Write :meth:`to_toml` (via a temporary file, so nothing is half-written)."""
        return write_text_atomically(path, self.to_toml())

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {self._values})"


def _f(x: float) -> str:
    return repr(float(x))


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _setting(v: Setting) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return _q(v)
    return repr(v)


def check_trajectory(traj: Trajectory, n: int, where: str) -> Trajectory:
    """Refuse a trajectory of the wrong shape or with non-finite samples (a family's bug or a
    diverging filter), naming the first bad sample."""
    for kind in ("pose", "rate", "accel"):
        a = getattr(traj, kind)
        if a.shape != (n, 6):
            raise TuningError(f"{where}: trajectory {kind} has shape {a.shape}, expected "
                              f"({n}, 6)")
        bad = ~np.isfinite(a)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise TuningError(f"{where}: trajectory {kind} is not finite at sample {row} "
                              f"(DOF {col}): the drive diverged; check its parameters")
    return traj


__all__ = ["MotionDrive", "ParamSpec", "Setting", "Stepper", "Trajectory",
           "check_trajectory"]
