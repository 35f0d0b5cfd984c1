"""Stage "derive": the record's signals from the file's, and the angular accelerations.

* the specific force at the c.g.: the file's ``fx, fy, fz`` or Eqn 1 of the seed paper from
  the body states (:func:`cuetune.frames.specific_force_from_body_states`);
* the attitude ``phi, theta, psi`` (3-2-1) when the file has roll and pitch (``psi`` 0 when
  absent);
* ω̇ [rad/s²]: the file's ``pdot, qdot, rdot`` or the smoothed derivative of the rates
  (:func:`differentiate`, Savitzky-Golay).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..frames import specific_force_from_body_states
from .units import RATE_DOT_COLUMNS


def body_signals(si: Mapping[str, np.ndarray], has_f: bool, say: Callable[[str], None],
                 meta: dict[str, Any]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool]:
    """Body rates, specific force at the c.g. and attitude from the SI signals.

    Parameters
    ----------
    si : mapping
        Canonical name → (N,) SI signal (rad/s, m/s², m/s, rad).
    has_f : bool
        The file gives ``fx, fy, fz``; else they come from the body states (Eqn 1, noted and
        recorded in ``meta["specific_force"]``).
    say : callable
        Takes a note.
    meta : dict
        Gets ``specific_force`` (Eqn 1) and ``euler`` (psi absent, set to 0).

    Returns
    -------
    (omega, f_cg, euler, psi_known) : (N, 3) rad/s, (N, 3) m/s² body axes, (N, 3) rad or
        None, whether the file gives psi.
    """
    omega = np.column_stack([si["p"], si["q"], si["r"]])
    if has_f:
        f_cg = np.column_stack([si["fx"], si["fy"], si["fz"]])
    else:
        uvw = np.column_stack([si["u"], si["v"], si["w"]])
        uvw_dot = np.column_stack([si["udot"], si["vdot"], si["wdot"]])
        f_cg = specific_force_from_body_states(uvw, uvw_dot, omega, si["phi"], si["theta"])
        say("specific force computed from the body states (Eqn 1)")
        meta["specific_force"] = "Eqn 1 from u, v, w, udot, vdot, wdot, phi, theta"
    euler = None
    psi_known = "psi" in si
    if "phi" in si and "theta" in si:
        psi = si["psi"] if psi_known else np.zeros(omega.shape[0])
        euler = np.column_stack([si["phi"], si["theta"], psi])
        if not psi_known:
            meta["euler"] = "psi not in the file, set to 0"
    return omega, f_cg, euler, psi_known


def differentiation_window(dt: float, window_s: float = 0.11) -> int:
    """Samples in the Savitzky-Golay window of :func:`differentiate`: odd, at least 5."""
    return max(int(round(window_s / dt)) | 1, 5)


def differentiate(x: np.ndarray, dt: float, window_s: float = 0.11) -> np.ndarray:
    """Smoothed time derivative along axis 0: Savitzky-Golay (cubic) over ``window_s`` seconds.

    Parameters
    ----------
    x : (N, ...) array
        Uniformly sampled signal (e.g. rates in rad/s).
    dt : float, s
        Sample interval.
    window_s : float, s
        Window length; rounded to an odd number of samples, at least 5.

    Returns
    -------
    (N, ...) array
        ``dx/dt`` in the units of ``x`` per second. The cubic fit over a symmetric window is
        exact for polynomials up to degree 4; a sine of frequency ω is attenuated by about
        ``(ω M)^4 / 500`` with ``M`` the half-window [s] (the continuous limit of the degree-5
        remainder is ``5/21 · (ω M)^4 / 120``; 0.04 % at 2 Hz with the default). Near the ends
        the fit is one-sided. Falls back to central differences for records shorter
        than the window.
    """
    from scipy.signal import savgol_filter

    win = differentiation_window(dt, window_s)
    if x.shape[0] < win:
        return np.gradient(x, dt, axis=0)
    return savgol_filter(x, win, 3, deriv=1, delta=dt, axis=0, mode="interp")


def angular_accelerations(omega: np.ndarray, si: Mapping[str, np.ndarray], dt: float,
                          data: Mapping[str, str], choice: str, meta: dict[str, Any],
                          say: Callable[[str], None], quiet: bool = False) -> np.ndarray:
    """ω̇ [rad/s²]: the file's columns (``auto``/``file``) or the smoothed derivative.

    Where the file's are used, the note says how far they are from the derivative (rms per
    axis), which is the size of the difference the choice makes; ``quiet`` leaves the
    columns taken from a plain table unmentioned (as a saved record's own).

    Parameters
    ----------
    omega : (N, 3) array, rad/s
        Body rates on a uniform grid.
    si : mapping
        The SI signals; those of ``pdot, qdot, rdot`` present are the file's.
    dt : float, s
        Sample interval.
    data : mapping
        Canonical name → header of the file (for notes).
    choice : {"auto", "file", "derive"}
        The ``omega_dot`` option (the notes say when ``derive`` set the file's aside).
    meta : dict
        Gets ``omega_dot`` (which were derived), ``omega_dot_source`` and
        ``omega_dot_comparison`` (rms file vs derivative).
    say : callable
        Takes a note.
    """
    from_file = [c for c in RATE_DOT_COLUMNS if c in si]
    absent = [c for c in RATE_DOT_COLUMNS if c not in si]
    derived = differentiate(omega, dt) if absent or from_file else None
    if absent:
        window = differentiation_window(dt)
        omega_dot = np.column_stack(
            [si[c] if c in si else derived[:, i] for i, c in enumerate(RATE_DOT_COLUMNS)]
        )
        why = " (--omega-dot derive)" if choice == "derive" and any(
            c in data for c in RATE_DOT_COLUMNS) else ""
        say(f"{', '.join(absent)} differentiated from the rates (Savitzky-Golay, cubic, "
            f"{window} samples = {window * dt:.3g} s window){why}")
        meta["omega_dot"] = f"{', '.join(absent)}: Savitzky-Golay derivative of the rates"
    else:
        omega_dot = np.column_stack([si[c] for c in RATE_DOT_COLUMNS])
    if quiet and not absent:
        return omega_dot
    meta["omega_dot_source"] = ("file" if not absent else "derived" if not from_file
                                else "mixed")
    if from_file:
        _compare(omega_dot, derived, from_file, data, meta, say)
    return omega_dot


def _compare(omega_dot: np.ndarray, derived: np.ndarray, from_file: list[str],
             data: Mapping[str, str], meta: dict[str, Any], say: Callable[[str], None]) -> None:
    """Note how far the file's ω̇ are from the derivative of the rates (rms per axis)."""
    idx = [RATE_DOT_COLUMNS.index(c) for c in from_file]
    diff = np.sqrt(np.mean((omega_dot[:, idx] - derived[:, idx]) ** 2, axis=0))
    size = np.sqrt(np.mean(omega_dot[:, idx] ** 2, axis=0))
    parts = ", ".join(f"{c} {d:.3g} rad/s^2 ({(d / s if s > 0 else 0.0):.0%})"
                      for c, d, s in zip(from_file, diff, size, strict=True))
    say(f"{', '.join(from_file)} from the file ({', '.join(data[c] for c in from_file)}); "
        f"the smoothed derivative of the rates differs by {parts} rms "
        "(--omega-dot derive uses it)")
    meta["omega_dot_comparison"] = {c: {"rms_difference_rad_s2": float(d),
                                        "rms_file_rad_s2": float(s)}
                                    for c, d, s in zip(from_file, diff, size, strict=True)}
