"""A motion drive's OMCT and Sinacori numbers, simulated through its trajectory (issue 22).

The CWA's OMCT and Sinacori points are analytic, from its filters
(:mod:`cuetune.criteria.omct`, :mod:`cuetune.criteria.sinacori`). A family that is not a set
of linear filters (the adaptive washout, the MPC; the LQ washout is linear but its filters
are a closed loop of its design) is measured instead: each test's sine is run through
``drive.trajectory()`` to steady state and the gain and phase are the Fourier coefficients of
output over input at the test frequency, over an integer number of periods, as
:func:`cuetune.criteria.omct.omct` does with ``method="simulated"`` for the CWA's compiled loop.

* :func:`drive_omct`: the OMCT tests (ICAO 9625 Att. F) of a drive. The input motion, the
  outputs (the simulator's Euler angle, or its specific force at the pilot's head by the
  shared chain, :func:`cuetune.ocp.chain.trajectory_stimulus`), the sample interval and the
  normalisation of each test are those of :mod:`cuetune.criteria.omct`.
* :func:`drive_sinacori`: each axis's gain and phase at 1 rad/s, a sine in one DOF *at the
  rotation centre* (so that no lever arm couples the DOFs): rotational axes, the aircraft's
  Euler angle with the specific force held at 1 g (the tilt coordination is not excited),
  output the platform's angle: for a CWA, its rotational high-pass exactly (linearised);
  translational axes, a specific-force increment, output the platform's acceleration: for a
  CWA, ``HP(j) (1 - LP_tilt(j))`` in surge and sway (what the translational washout passes
  once the tilt coordination took its share) and ``HP(j)`` in heave. A family has a Sinacori
  point on an axis only where its response there is a steady sinusoid (below).

A simulated response is *steady* when its coefficient over the last analysis window differs
from the one over the window before by at most :data:`STEADY_RTOL` (else the settling time is
doubled, up to :data:`MAX_SETTLE_S`), and *linear* when the output's part that is not the
fundamental (nor constant) is at most :data:`DISTORTION_MAX` of the fundamental's RMS. The
frequencies where either fails are flagged in :attr:`OmctResult.limited` with the reason in
:attr:`OmctResult.limiters` (the report rings them); a Sinacori axis that fails is left out.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .. import kernel as K
from ..criteria.omct import (
    ALL_TESTS,
    OMCT_FREQUENCIES,
    OMCT_TESTS,
    OmctResult,
    OmctTest,
    _amplitudes,
    _check_frequencies,
    _fourier,
    _motion,
    _platform,
    check_tests,
)
from ..criteria.sinacori import AXES as SINACORI_AXES
from ..criteria.sinacori import (
    DEFAULT_CRITERION,
    SinacoriCriterion,
    SinacoriPoint,
    classify,
    get_criterion,
)
from ..errors import CuetuneError
from ..frames import G0, gravity_specific_force
from ..ocp.chain import trajectory_stimulus
from ..perception import CANAL, OTOLITH, Thresholds
from .base import MotionDrive
from .registry import load_drive

#: first settling time before the analysis windows [s] (doubled until steady)
SETTLE_S = 30.0
#: longest settling time tried [s]
MAX_SETTLE_S = 240.0
#: relative change of the coefficient between the last two windows that counts as steady
STEADY_RTOL = 1e-3
#: largest RMS of the output's non-fundamental part, relative to the fundamental's [-]
DISTORTION_MAX = 0.05
_DT_MAX = 0.01  # s, as cuetune.criteria.omct
_MIN_WINDOW_S = 10.0  # s
#: Sinacori input amplitudes: deg of aircraft angle, m/s² of specific force (as the OMCT's)
SINACORI_AMPLITUDES = {"rotational": 0.5, "translational": 0.05}


def _grid(w: float) -> tuple[float, int]:
    """The sample interval (an integer number of samples per period, at most 0.01 s) and the
    samples of one analysis window (integer periods, at least 10 s)."""
    period = 2.0 * math.pi / w
    n_per = math.ceil(period / _DT_MAX)
    return period / n_per, max(1, math.ceil(_MIN_WINDOW_S / period)) * n_per


def _coefficient(y: np.ndarray, u: np.ndarray, w: float, t: np.ndarray) -> complex:
    """``Y(jw) / U(jw)`` by the Fourier coefficients over whole periods."""
    return _fourier(y, w, t) / _fourier(u, w, t)


def _distortion(y: np.ndarray, w: float, t: np.ndarray) -> float:
    """RMS of ``y`` less its mean and its fundamental, over the fundamental's RMS [-]."""
    c = 2.0 * np.mean(y * np.exp(-1j * w * t))
    fund = np.real(c * np.exp(1j * w * t))
    rest = y - np.mean(y) - fund
    amp = abs(c) / math.sqrt(2.0)
    return float(np.sqrt(np.mean(rest * rest)) / amp) if amp > 0 else math.inf


def _respond(drive: MotionDrive, platform: Any, f_p: np.ndarray, omega: np.ndarray,
             omega_dot: np.ndarray, dt: float, g: float, r_p: np.ndarray,
             output: Any) -> np.ndarray:
    """The drive's output signal ``output(traj, prep)`` for a given aircraft motion."""
    prep = K.prepare(f_p, omega, omega_dot, dt, platform, Thresholds().as_array(), OTOLITH,
                     CANAL, g, r_p=r_p)
    return output(drive.trajectory(prep), prep)


def _steady_response(drive: MotionDrive, platform: Any, motion: Any, output: Any,
                     w: float, g: float, r_p: np.ndarray, settle_s: float
                     ) -> tuple[complex, list[str]]:
    """The coefficient at ``w`` once steady, and what failed (``"not steady"``,
    ``"distorted"``); ``motion(t)`` gives ``f_p, omega, omega_dot, u``."""
    dt, n_win = _grid(w)
    settle = max(settle_s, n_win * dt)
    while True:
        n = math.ceil(settle / dt) + n_win
        t = np.arange(n) * dt
        f_p, omega, omega_dot, u = motion(t)
        y = _respond(drive, platform, f_p, omega, omega_dot, dt, g, r_p, output)
        last, prev = slice(n - n_win, n), slice(n - 2 * n_win, n - n_win)
        h = _coefficient(y[last], u[last], w, t[last])
        h_prev = _coefficient(y[prev], u[prev], w, t[prev])
        steady = abs(h - h_prev) <= STEADY_RTOL * max(abs(h), 1e-12)
        if steady or settle >= MAX_SETTLE_S:
            break
        settle = min(2.0 * settle, MAX_SETTLE_S)
    bad = [] if steady else ["not steady"]
    if _distortion(y[last], w, t[last]) > DISTORTION_MAX:
        bad.append("distorted")
    return h, bad


def _omct_output(test: OmctTest) -> Any:
    """The output signal of an OMCT test: the simulator's Euler angle, or its specific force
    at the pilot's head (the shared chain)."""
    if test.output_kind == "translational":
        return lambda traj, prep: trajectory_stimulus(traj, prep)[:, test.output_axis]
    return lambda traj, prep: traj.pose[:, 3 + test.output_axis]


def _continuous_phase(h: np.ndarray, w: np.ndarray, anchor: str) -> np.ndarray:
    """Phase [deg], unwrapped along frequency and anchored in (−180°, 180°] at the test's
    transparent end (the convention of :class:`cuetune.criteria.omct.OmctResult`)."""
    ph = np.unwrap(np.angle(h[np.argsort(w)]))
    end = ph[-1] if anchor == "high" else ph[0]
    ph -= 2 * np.pi * np.ceil(end / (2 * np.pi) - 0.5)
    out = np.empty_like(ph)
    out[np.argsort(w)] = ph
    return np.degrees(out)


def _multisine_motion(test: OmctTest, amp_si: float, w: np.ndarray, t: np.ndarray, g: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One test's input at every frequency at once, each sine of amplitude ``amp_si`` with
    Schroeder's phases (a low crest factor): ``f_P, omega, omega_dot`` (N, 3) at the pilot's
    head and the input signal, consistent as :func:`cuetune.criteria.omct._motion`'s."""
    k = np.arange(w.size)
    ph = -np.pi * k * (k - 1) / w.size
    arg = np.outer(t, w) + ph
    u = amp_si * np.sin(arg).sum(axis=1)
    n = t.size
    omega, omega_dot = np.zeros((n, 3)), np.zeros((n, 3))
    if test.input_kind == "rotational":
        euler = np.zeros((n, 3))
        euler[:, test.input_axis] = u
        omega[:, test.input_axis] = amp_si * (w * np.cos(arg)).sum(axis=1)
        omega_dot[:, test.input_axis] = -amp_si * (w * w * np.sin(arg)).sum(axis=1)
        return gravity_specific_force(euler, g), omega, omega_dot, u
    f_p = np.zeros((n, 3))
    f_p[:, 2] = -g
    f_p[:, test.input_axis] += u
    return f_p, omega, omega_dot, u


def _fit(ys: np.ndarray, w: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares complex amplitudes at every ``w`` (with a constant) of each column of
    ``ys`` (n, m): ``(m, len(w))``, and each residual's RMS over its fitted oscillation's RMS.
    Normal equations: the basis is well conditioned over whole periods of the lowest ``w``."""
    basis = np.column_stack([np.ones_like(t), np.cos(np.outer(t, w)), np.sin(np.outer(t, w))])
    c = np.linalg.solve(basis.T @ basis, basis.T @ ys)
    fitted = basis[:, 1:] @ c[1:]
    rest = ys - c[0] - fitted
    scale = np.sqrt(np.mean(fitted * fitted, axis=0))
    ratio = np.where(scale > 0, np.sqrt(np.mean(rest * rest, axis=0)) / np.maximum(scale,
                                                                                  1e-300),
                     np.inf)
    return (c[1:w.size + 1] - 1j * c[w.size + 1:]).T, ratio


def _multisine_test(drive: MotionDrive, platform: Any, test: OmctTest, amp_si: float,
                    w: np.ndarray, g: float, settle_s: float
                    ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """One run of a test with every frequency at once (a drive linear at these amplitudes):
    the responses, which frequencies are flagged and why."""
    dt = _DT_MAX
    period = 2.0 * math.pi / float(w.min())
    n_win = round(max(1, math.ceil(_MIN_WINDOW_S / period)) * period / dt)
    settle = max(settle_s, n_win * dt)
    while True:
        n = math.ceil(settle / dt) + n_win
        t = np.arange(n) * dt
        f_p, omega, omega_dot, u = _multisine_motion(test, amp_si, w, t, g)
        y = _respond(drive, platform, f_p, omega, omega_dot, dt, g, np.zeros(3),
                     _omct_output(test))
        last, prev = slice(n - n_win, n), slice(n - 2 * n_win, n - n_win)
        c, ratio = _fit(np.column_stack([y[last], u[last]]), w, t[last])
        c_prev, _ = _fit(np.column_stack([y[prev], u[prev]]), w, t[prev])
        h, h_prev, resid = c[0] / c[1], c_prev[0] / c_prev[1], ratio[0]
        unsteady = np.abs(h - h_prev) > STEADY_RTOL * np.maximum(np.abs(h), 1e-12)
        if not unsteady.any() or settle >= MAX_SETTLE_S:
            break
        settle = min(2.0 * settle, MAX_SETTLE_S)
    reasons = ["not steady"] if unsteady.any() else []
    flagged = unsteady.copy()
    if resid > DISTORTION_MAX:  # not the sum of its sines: not linear at this amplitude
        reasons.append("distorted")
        flagged[:] = True
    return h, flagged, reasons


def drive_omct(drive: MotionDrive | str, platform: Any = None,
               tests: str | Iterable[str] | None = ALL_TESTS,
               amplitude: float | Mapping[str, float] | None = None,
               frequencies: Sequence[float] | np.ndarray = OMCT_FREQUENCIES,
               g: float = G0, settle_s: float = SETTLE_S,
               method: str = "sines") -> dict[str, OmctResult]:
    """The OMCT of a motion drive of any family, simulated through its trajectory.

    Parameters
    ----------
    drive : MotionDrive or anything :func:`cuetune.mda.load_drive` takes
    platform : Platform, preset name, TOML file or None (the Heliflight-R)
    tests, amplitude, frequencies, g : as :func:`cuetune.criteria.omct.omct` (amplitudes in
        deg of aircraft angle or m/s² of specific force; defaults 0.5 deg and 0.05 m/s²)
    settle_s : first settling time before the analysis windows [s]
    method : ``"sines"`` (one run per test and frequency: any drive) or ``"multisine"``
        (one run per test with every frequency at once, Schroeder-phased, the responses by
        least squares over whole periods of the lowest frequency: for a drive that is linear
        at these amplitudes, which the fit's residual checks; ~12 times fewer samples)

    Returns
    -------
    dict of str to OmctResult
        ``method = "simulated"`` (``"simulated multisine"``); ``limited`` flags the
        frequencies whose response was not steady or not sinusoidal (with a multisine: not the
        sum of its sines, every frequency), ``limiters`` says which.
    """
    if method not in ("sines", "multisine"):
        raise CuetuneError(f"drive_omct: unknown method {method!r}; use sines or multisine")
    names = check_tests(tests)
    w = _check_frequencies(frequencies)
    amps = _amplitudes(amplitude, names)
    drive = load_drive(drive)
    plat = _platform(platform)
    head = np.zeros(3)  # the OMCT's motion is at the pilot's head: the "c.g." is the head
    out: dict[str, OmctResult] = {}
    for name in names:
        d = OMCT_TESTS[name]
        amp_si = math.radians(amps[name]) if d.input_kind == "rotational" else amps[name]
        if method == "multisine":
            hm, flagged_m, why = _multisine_test(drive, plat, d, amp_si, w, g, settle_s)
            h = d.scale * hm
            out[name] = OmctResult(name, w.copy(), np.abs(h), _continuous_phase(h, w,
                                   d.phase_anchor), "simulated multisine", flagged_m,
                                   tuple(why), amps[name], d)
            continue
        h = np.empty(w.size, dtype=complex)
        flagged = np.zeros(w.size, dtype=bool)
        reasons: list[str] = []
        for i, wi in enumerate(w):
            def motion(t: np.ndarray, wi: float = float(wi), d: OmctTest = d,
                       amp: float = amp_si) -> Any:
                return _motion(d, amp, wi, t, g)

            hi, bad = _steady_response(drive, plat, motion, _omct_output(d), float(wi), g,
                                       head, settle_s)
            h[i], flagged[i] = d.scale * hi, bool(bad)
            reasons += [b for b in bad if b not in reasons]
        out[name] = OmctResult(name, w.copy(), np.abs(h), _continuous_phase(h, w,
                               d.phase_anchor), "simulated", flagged, tuple(reasons),
                               amps[name], d)
    return out


def _sinacori_motion(axis: int, rotational: bool, amp: float, g: float) -> Any:
    """A 1-rad/s sine in one DOF at the rotation centre: ``t -> f, omega, omega_dot, u``."""
    def motion(t: np.ndarray) -> tuple[np.ndarray, ...]:
        n = t.size
        f = np.zeros((n, 3))
        f[:, 2] = -g
        om, om_d = np.zeros((n, 3)), np.zeros((n, 3))
        u = amp * np.sin(t)
        if rotational:  # one Euler angle at a time: its rate is the body rate exactly
            om[:, axis] = amp * np.cos(t)
            om_d[:, axis] = -u
        else:
            f[:, axis] += u
        return f, om, om_d, u
    return motion


def drive_sinacori(drive: MotionDrive | str, platform: Any = None,
                   criterion: str | SinacoriCriterion = DEFAULT_CRITERION,
                   g: float = G0, settle_s: float = SETTLE_S
                   ) -> dict[str, SinacoriPoint | None]:
    """Each axis's gain and phase at 1 rad/s of a motion drive, simulated (module docstring).

    Returns
    -------
    dict of str to SinacoriPoint or None
        For ``surge, sway, heave, roll, pitch, yaw``: gain [-], phase [deg, positive = the
        platform leads, taken in [−90°, 270°) as a high-pass's lead] and fidelity region;
        ``None`` where the response at 1 rad/s is not a steady sinusoid. No tilt channels.
    """
    drive = load_drive(drive)
    plat = _platform(platform)
    crit = get_criterion(criterion)
    rc = np.asarray(plat.kernel_arrays().r_z, dtype=float)  # the "c.g." at the RC
    out: dict[str, SinacoriPoint | None] = {}
    for axis in SINACORI_AXES:
        rot = axis in ("roll", "pitch", "yaw")
        j = ("roll", "pitch", "yaw").index(axis) if rot else ("surge", "sway",
                                                              "heave").index(axis)
        amp = (math.radians(SINACORI_AMPLITUDES["rotational"]) if rot
               else SINACORI_AMPLITUDES["translational"])

        def output(traj: Any, prep: Any, j: int = j, rot: bool = rot) -> np.ndarray:
            return traj.pose[:, 3 + j] if rot else traj.accel[:, j]

        h, bad = _steady_response(drive, plat, _sinacori_motion(j, rot, amp, g), output,
                                  1.0, g, rc, settle_s)
        if bad:
            out[axis] = None
            continue
        gain = abs(h)
        phase = (math.degrees(np.angle(h)) + 90.0) % 360.0 - 90.0
        out[axis] = SinacoriPoint(gain, phase, classify(gain, phase, crit, axis=axis))
    return out


__all__ = ["DISTORTION_MAX", "MAX_SETTLE_S", "SETTLE_S", "STEADY_RTOL", "drive_omct",
           "drive_sinacori"]
