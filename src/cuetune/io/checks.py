"""Plausibility checks on a loaded record: wrong units and signs caught before anything runs.

A record in SI body axes obeys a few facts that hold in any flight, a hover or aerobatics
alike; a column in the wrong unit or with the wrong sign breaks them by a large factor:

* **time step** below 0.5 s (a motion record samples at several Hz at least; time in ms read
  as seconds gives steps of 10 s at 100 Hz);
* **rates** below 10 rad/s (573 deg/s; aerobatic roll rates reach about 7 rad/s): rates in
  deg/s read as rad/s pass it in any brisk manoeuvre;
* **pitch angle** within ±π/2 (the 3-2-1 pitch angle cannot leave it), and roll within ±2π
  unless the rates show the aircraft rolling round;
* **kinematics**: the derivative of the Euler angles equals the Euler rates made from the body
  rates (``φ̇ = p + (q sin φ + r cos φ) tan θ``, ``θ̇ = q cos φ − r sin φ``, ``ψ̇ = (q sin φ +
  r cos φ)/cos θ``). Whenever the aircraft moves, rates or angles in degrees miss it by 57×,
  so the check says which of the two is in degrees;
* **vertical specific force**: with the attitude, the specific force rotated to the local
  vertical, ``f_down = −sin θ f_x + sin φ cos θ f_y + cos φ cos θ f_z``, is ``a_down − g``;
  its time mean is −g within 0.5 g in most records, and when it is not, its time integral
  (the vertical speed change, :func:`vertical_speed_swing`) must stay within ±150 m/s: a
  zero-g parabola, a 2 g pull-up, a loop and inverted flight pass. ft/s² (−32), g (−1), a load
  factor mapped with its sign (``Nz`` = +1 level), and the attitude in degrees (which an
  aircraft at rest cannot show through its rates) are each tried as the fix; a fix that
  explains the mean within 0.2 g fails the record with that fix, and so does an fz of the
  other sign that halves the vertical speed change. The fix is computed per column
  (:func:`_column_fix`): fz from the vertical force, fx and fy from the horizontal balance, so
  ``Nz`` in g next to fx, fy in m/s² gets ``--unit fz=g`` only. A record that is all one
  pull-up in g units reads as a 0.2 g flight: that one passes;
* **specific force without attitude**: the median ``|f|`` between 0.3 g and 3 g and the mean
  ``f_z`` below −0.2 g (pointing up).

A failed check raises :class:`~cuetune.errors.RecordError` on one line, naming the column, what
it looks like and the option that fixes it (``--unit p=deg/s``, ``--map fz=-Nz``...), and that
``--no-check`` (``check=False``) skips the checks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import RecordError

G0 = 9.80665
FT = 0.3048
DEG = math.pi / 180.0
#: largest plausible sample interval [s]
MAX_STEP_S = 0.5
#: largest plausible body rate [rad/s] (99.5th percentile of |rate|, so one spike does not count)
MAX_RATE_RAD_S = 10.0
#: tolerance on the mean vertical specific force [m/s²] (0.5 g)
VERTICAL_TOL = 0.5 * G0
#: a diagnosed fix must bring the vertical force within this [m/s²] (0.2 g)
FIX_TOL = 0.2 * G0
#: kinematic mismatch (relative rms) below which rates and angles agree
KIN_PASS = 0.5
#: window [s] of the moving average applied before comparing Euler rates
KIN_SMOOTH_S = 0.5
#: rates and Euler-angle derivatives below this rms [rad/s] show too little motion to judge
KIN_MIN_MOTION = 0.005
NO_CHECK = "(--no-check, or check=False, skips these checks)"
#: no sample of a body rate can exceed this [rad/s]: 35 rad/s is 2000 deg/s, the full scale
#: of the common MEMS gyros and about 5.6 rev/s, far beyond any aircraft's roll rate (≈ 7 rad/s)
IMPOSSIBLE_RATE_RAD_S = 35.0
#: no sample of a specific force component can exceed this [m/s²]: 50 g, beyond the sustained
#: tolerance of any airframe or crew and the 16-32 g full scale of flight-log IMUs
IMPOSSIBLE_FORCE_M_S2 = 50.0 * G0


@dataclass
class Column:
    """Where a record signal came from: its header in the file and the unit it was read in."""

    header: str
    unit: str | None = None


def _fail(where: str, what: str, fix: str) -> None:
    raise RecordError(f"{where}: {what}; {fix} {NO_CHECK}")


def _names(cols: Mapping[str, Column], canons: Sequence[str]) -> str:
    return ", ".join(repr(cols[c].header) if c in cols else repr(c) for c in canons)


def _unit_fix(cols: Mapping[str, Column], canons: Sequence[str], unit: str) -> str:
    """``--unit c=unit`` for each column; says so when the file already gave a unit."""
    fix = " ".join(f"--unit {c}={unit}" for c in canons)
    stated = [f"{cols[c].header!r} in {cols[c].unit}" for c in canons
              if c in cols and cols[c].unit]
    if stated:
        fix += f" (the file or its reader gave {', '.join(stated)}: check which is right)"
    return "give " + fix


def check_time(t_si: np.ndarray, col: Column, where: str) -> None:
    """The sample interval must be below :data:`MAX_STEP_S` (else: time in ms, µs or ns?)."""
    if t_si.size < 2:
        return
    step = float(np.median(np.diff(t_si)))
    if step <= MAX_STEP_S:
        return
    raw = step if not col.unit else None
    guess = ""
    if raw is not None:
        unit = "ms" if raw < 500 else ("us" if raw < 5e5 else "ns")
        scale = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9}[unit]
        guess = f" (a {1 / (raw * scale):.4g} Hz record if in {unit})"
        fix = f"give --unit t={unit}"
    else:
        fix = "check the time column's unit"
    _fail(where, f"column {col.header!r}: the time step is {step:.4g} s, a "
          f"{1 / step:.3g} Hz record: time looks like it is not in seconds{guess}", fix)


def check_impossible_samples(si: Mapping[str, np.ndarray], cols: Mapping[str, Column],
                             rows: np.ndarray, where: str) -> None:
    """No sample of a rate or a specific force beyond what any flight can show.

    A single corrupt sample (``p = 1e30``, a specific force of 1e6 m/s²) passes the unit
    checks, which look at the 99.5th percentile, but it sets the range that the NRMSE divides
    by, or overflows the filters: the VMPE then means nothing. Only isolated samples are
    judged here (the column's 99.5th percentile within the bound); a whole column beyond it is
    a unit, which :func:`check_rates` and :func:`check_specific_force` name. Bounds:
    :data:`IMPOSSIBLE_RATE_RAD_S` and :data:`IMPOSSIBLE_FORCE_M_S2`, in SI (after the units).

    Parameters
    ----------
    si : canonical name -> values in SI (``t`` in s; ``p, q, r`` in rad/s; ``fx, fy, fz`` in
        m/s²); the others are not looked at
    rows : the file's row index (0-based) of each sample
    """
    t = si.get("t")
    for names, limit, unit in (("pqr", IMPOSSIBLE_RATE_RAD_S, "rad/s"),
                               (("fx", "fy", "fz"), IMPOSSIBLE_FORCE_M_S2, "m/s^2")):
        for c in names:
            if c not in si:
                continue
            bad = np.flatnonzero(np.abs(si[c]) > limit)
            if not bad.size or float(_p995(si[c])) > limit:
                continue  # none, or the whole column is off: a unit, which the checks name
            i = int(bad[0])
            when = f" (t = {t[i]:.10g} s)" if t is not None else ""
            header = cols[c].header if c in cols else c
            more = f"; {bad.size} such samples in this column" if bad.size > 1 else ""
            raise RecordError(
                f"{where}: column {header!r}, row {int(rows[i]) + 1}{when}: {si[c][i]:.4g} "
                f"{unit}, beyond any flight (|{c}| <= {limit:g} {unit}){more}: a corrupt "
                "sample; fix or remove the row, or cut the record around it with --start/--end")


def _p995(x: np.ndarray) -> np.ndarray:
    return np.percentile(np.abs(x), 99.5, axis=0)


def check_rates(omega: np.ndarray, cols: Mapping[str, Column], where: str) -> None:
    """Body rates below :data:`MAX_RATE_RAD_S` (99.5th percentile)."""
    big = _p995(omega)
    over = [c for c, v in zip("pqr", big, strict=True) if v > MAX_RATE_RAD_S]
    if over:
        v = float(big["pqr".index(over[0])])
        _fail(where, f"column(s) {_names(cols, over)}: body rates of {v:.4g} rad/s "
              f"({math.degrees(v):.4g} deg/s) look like deg/s", _unit_fix(cols, over, "deg/s"))


def _euler_rates(omega: np.ndarray, ang: np.ndarray) -> np.ndarray:
    phi, th = ang[:, 0], ang[:, 1]
    p, q, r = omega.T
    sp, cp = np.sin(phi), np.cos(phi)
    ct = np.cos(th)
    ct = np.where(np.abs(ct) < 1e-6, 1e-6, ct)
    return np.column_stack([p + (q * sp + r * cp) * np.sin(th) / ct, q * cp - r * sp,
                            (q * sp + r * cp) / ct])


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    from scipy.ndimage import uniform_filter1d

    return uniform_filter1d(x, size=n, axis=0, mode="nearest") if n > 1 else x


#: a one-sample change of an Euler angle this much larger than the body rates explain [rad]
#: is a jump (a reset, a trim), not motion
JUMP_RAD = 0.02


def _jumps(ang: np.ndarray, kin: np.ndarray, dt: float) -> np.ndarray:
    """Sample indices ``i`` where φ or θ changes from ``i-1`` to ``i`` unexplained by the rates."""
    step = np.diff(ang[:, :2], axis=0)
    step = np.angle(np.exp(1j * step))
    expect = 0.5 * (kin[1:, :2] + kin[:-1, :2]) * dt
    return np.flatnonzero(np.any(np.abs(step - expect) > JUMP_RAD, axis=1)) + 1


def kinematic_mismatch(t: np.ndarray, omega: np.ndarray, euler: np.ndarray, psi_known: bool,
                       rate_scale: float = 1.0, angle_scale: float = 1.0
                       ) -> tuple[float, float, np.ndarray]:
    """Relative rms mismatch between Euler-angle derivatives and the Euler rates of ``omega``.

    ``omega`` and ``euler`` are scaled by ``rate_scale`` and ``angle_scale`` first (π/180 tests
    the hypothesis that the column was in degrees). A few one-sample jumps of the attitude that
    the rates do not explain (a reset, JSBSim's trim) are left out of the comparison, with a
    :data:`KIN_SMOOTH_S` margin.

    Returns
    -------
    (mismatch, motion, jumps) : mismatch ``rms(d/dt angles − Euler rates) / max(rms of
        either)`` over samples with ``|cos θ| > 0.2``, after a :data:`KIN_SMOOTH_S` moving
        average; ``motion`` the larger rms [rad/s]; ``jumps`` the sample indices of the jumps
        left out (empty when there are many: then they are motion in the wrong unit).
    """
    dt = float((t[-1] - t[0]) / (t.size - 1))
    ang = np.unwrap(euler * angle_scale, axis=0)
    kin = _euler_rates(omega * rate_scale, ang)
    der = np.gradient(ang, dt, axis=0)
    n = max(1, int(round(KIN_SMOOTH_S / dt)) | 1)
    jumps = _jumps(ang, kin, dt)
    ok = np.abs(np.cos(ang[:, 1])) > 0.2
    if 0 < jumps.size <= max(3, t.size // 100):
        for j in jumps:
            ok[max(0, j - n - 1):j + n + 1] = False
    else:
        jumps = jumps[:0]
    kin, der = _smooth(kin, n), _smooth(der, n)
    comps = [0, 1, 2] if psi_known else [0, 1]
    if ok.sum() < 3:
        return math.nan, 0.0, jumps
    kin, der = kin[ok][:, comps], der[ok][:, comps]
    rk = float(np.sqrt(np.mean(kin * kin)))
    rd = float(np.sqrt(np.mean(der * der)))
    motion = max(rk, rd)
    if motion <= 0:
        return math.nan, 0.0, jumps
    return float(np.sqrt(np.mean((der - kin) ** 2)) / motion), motion, jumps


def check_attitude(t: np.ndarray, omega: np.ndarray, euler: np.ndarray, psi_known: bool,
                   cols: Mapping[str, Column], where: str) -> list[str]:
    """Pitch within ±π/2, roll within ±2π unless rolling round, rates and angles consistent."""
    angles = ["phi", "theta", "psi"] if psi_known else ["phi", "theta"]
    mis, motion, jumps = kinematic_mismatch(t, omega, euler, psi_known)
    notes: list[str] = []
    if jumps.size:
        last = int(jumps[-1])
        notes.append(
            f"the attitude jumps at t = {', '.join(f'{t[j]:.4g}' for j in jumps)} s with no "
            f"body rate to match (a reset, or a simulator's trim): start the record after it "
            f"(--start {t[last]:.10g}) unless that is the flight")
    if motion >= KIN_MIN_MOTION and math.isfinite(mis) and mis > KIN_PASS:
        hyps = {("deg/s", None): (DEG, 1.0), (None, "deg"): (1.0, DEG),
                ("deg/s", "deg"): (DEG, DEG)}
        scores = {h: kinematic_mismatch(t, omega, euler, psi_known, *sc)[0]
                  for h, sc in hyps.items()}
        best = min(scores, key=lambda h: scores[h] if math.isfinite(scores[h]) else math.inf)
        if math.isfinite(scores[best]) and scores[best] < 0.6 * KIN_PASS:
            rate_u, ang_u = best
            what, fix_cols = [], []
            if rate_u:
                what.append(f"the rates {_names(cols, 'pqr')} look like deg/s")
                fix_cols += [(c, "deg/s") for c in "pqr"]
            if ang_u:
                what.append(f"the angles {_names(cols, angles)} look like degrees")
                fix_cols += [(c, "deg") for c in angles]
            fix = "give " + " ".join(f"--unit {c}={u}" for c, u in fix_cols)
            stated = [f"{cols[c].header!r} in {cols[c].unit}" for c, _u in fix_cols
                      if c in cols and cols[c].unit]
            if stated:
                fix += f" (the file or its reader gave {', '.join(stated)}: check which is right)"
            _fail(where, f"{' and '.join(what)} (the Euler angles' rate of change and the body "
                  f"rates disagree by {mis:.0%} as read, {scores[best]:.0%} if so)", fix)
        notes.append(f"the Euler angles' rate of change and the body rates disagree by "
                     f"{mis:.0%} rms (no unit error explains it): check the columns' axes")
    theta_big = float(_p995(euler[:, 1]))
    if theta_big > math.pi / 2 + 0.02:
        _fail(where, f"column {_names(cols, ['theta'])}: pitch angles of {theta_big:.4g} rad "
              "lie outside ±π/2, which a 3-2-1 pitch angle cannot; they look like degrees",
              _unit_fix(cols, ["theta", "phi", *(["psi"] if psi_known else [])], "deg"))
    phi_big = float(np.max(np.abs(euler[:, 0])))
    rolled = motion >= KIN_MIN_MOTION and math.isfinite(mis) and mis <= KIN_PASS
    if phi_big > 2 * math.pi + 0.1 and not rolled:
        _fail(where, f"column {_names(cols, ['phi'])}: roll angles of {phi_big:.4g} rad and "
              "rates that do not roll round: they look like degrees",
              _unit_fix(cols, ["phi", "theta", *(["psi"] if psi_known else [])], "deg"))
    return notes


def _f_names(cols: Mapping[str, Column], eqn1: bool) -> list[str]:
    return ["udot", "vdot", "wdot"] if eqn1 else ["fx", "fy", "fz"]


def _map_neg(cols: Mapping[str, Column]) -> str:
    h = cols["fz"].header if "fz" in cols else "fz"
    h = h[1:] if h.startswith("-") else "-" + h
    return f"--map fz={h}"


#: a record's vertical speed stays within ± this [m/s] (about 30 000 ft/min, beyond any dive
#: of a transport aircraft or helicopter); the vertical specific force may leave −g when the
#: change of vertical speed it implies stays within twice this
MAX_VERTICAL_SPEED_M_S = 150.0
#: the horizontal balance decides the unit of fx, fy only when it improves by this [m/s²]
HORIZONTAL_DECISIVE_M_S2 = 0.05
_UNIT_SCALE = {"ft/s^2": FT, "g": G0}


def _down(f: np.ndarray, phi: np.ndarray, th: np.ndarray) -> np.ndarray:
    """Specific force rotated to the local vertical (down) [m/s²], per sample."""
    return (-np.sin(th) * f[:, 0] + np.sin(phi) * np.cos(th) * f[:, 1]
            + np.cos(phi) * np.cos(th) * f[:, 2])


def _horizontal(f: np.ndarray, phi: np.ndarray, th: np.ndarray) -> np.ndarray:
    """(N, 2) specific force in the heading frame's horizontal plane (forward, right) [m/s²]."""
    fwd = (np.cos(th) * f[:, 0] + np.sin(th) * np.sin(phi) * f[:, 1]
           + np.sin(th) * np.cos(phi) * f[:, 2])
    side = np.cos(phi) * f[:, 1] - np.sin(phi) * f[:, 2]
    return np.column_stack([fwd, side])


def _time_mean(t: np.ndarray | None, x: np.ndarray) -> float:
    if t is None or t.size < 2:
        return float(np.mean(x))
    return float(np.trapezoid(x, t) / (t[-1] - t[0]))


def vertical_speed_swing(t: np.ndarray, f_down: np.ndarray, g: float = G0) -> float:
    """Range [m/s] of the vertical speed change ``∫ (f_down + g) dt`` over the record.

    In the local vertical, ``a_down = f_down + g``: the specific force is the acceleration
    less gravity. Integrated over time (trapezoids) it gives the vertical speed less its
    unknown start; a real flight keeps that within ± :data:`MAX_VERTICAL_SPEED_M_S`.
    """
    a = f_down + g
    dv = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
    return float(np.ptp(dv))


def _column_fix(f: np.ndarray, phi: np.ndarray, th: np.ndarray, t: np.ndarray | None,
                unit: str | None, sign: bool) -> tuple[np.ndarray, list[str], bool]:
    """Per-column fix: fz in ``unit`` (and negated when ``sign``); fx, fy by the evidence.

    The vertical force tells fz's unit (fz carries it in any attitude short of a steep bank
    or pitch); fx and fy carry little of it. Their unit is told by the horizontal balance:
    over a record the horizontal specific force in the heading frame averages the change of
    horizontal speed over its length, near zero, and fx, fy in the right unit balance fz's
    share of it (``g sin θ``, ``g sin φ``). Each of fx, fy is converted too, or not, whichever
    balances better by :data:`HORIZONTAL_DECISIVE_M_S2`; one the record cannot tell follows
    the other, and when it can tell neither (level throughout) both follow fz (one file, one
    unit).

    Returns
    -------
    (scale, columns, told) : the (3,) factors, the columns converted to ``unit`` and whether
        the horizontal balance told fx, fy's unit (False: they follow fz).
    """
    s_z = (-1.0 if sign else 1.0) * (_UNIT_SCALE[unit] if unit else 1.0)
    if unit is None:
        return np.array([1.0, 1.0, s_z]), [], True
    u = _UNIT_SCALE[unit]
    base = np.array([1.0, 1.0, s_z])
    decided: dict[str, bool | None] = {}
    for i, c in enumerate(("fx", "fy")):  # fx shows in the forward balance, fy in the side one
        on = base.copy()
        on[i] = u
        off_m = abs(_time_mean(t, _horizontal(f * base, phi, th)[:, i]))
        on_m = abs(_time_mean(t, _horizontal(f * on, phi, th)[:, i]))
        decided[c] = None if abs(off_m - on_m) < HORIZONTAL_DECISIVE_M_S2 else on_m < off_m
    known = [v for v in decided.values() if v is not None]
    told = bool(known)
    follow = known[0] if len(known) == 1 else True  # the sibling's unit, else fz's
    conv = [c for c, v in decided.items() if (follow if v is None else v)]
    scale = np.array([u if "fx" in conv else 1.0, u if "fy" in conv else 1.0, s_z])
    return scale, [*conv, "fz"], told


def check_specific_force(f: np.ndarray, euler: np.ndarray | None, cols: Mapping[str, Column],
                         where: str, eqn1: bool = False,
                         angles: Sequence[str] = ("phi", "theta"),
                         t: np.ndarray | None = None) -> list[str]:
    """The specific force points up with about 1 g, or the flight explains why not.

    With the attitude, the vertical mean must be within :data:`VERTICAL_TOL` of −g, or else
    the vertical speed change it implies over time (:func:`vertical_speed_swing`, needs ``t``)
    must stay within ± :data:`MAX_VERTICAL_SPEED_M_S`: a zero-g parabola, a 2 g pull-up or
    inverted flight pass; a unit (ft/s², g) or a load factor's sign that explains the mean
    (within :data:`FIX_TOL`) fails with the fix, computed per column (:func:`_column_fix`).
    Without the attitude, the median ``|f|`` and the mean ``f_z``
    (:func:`_check_force_magnitude`).

    Returns
    -------
    list of str: notes (a record whose mean vertical force is far from −g but plausible).
    """
    if euler is None:
        _check_force_magnitude(f, cols, where, eqn1)
        return []
    phi, th = euler[:, 0], euler[:, 1]
    v = _time_mean(t, _down(f, phi, th))
    if abs(v + G0) <= VERTICAL_TOL:
        return []
    names = _f_names(cols, eqn1)
    what = (f"the specific force {_names(cols, names)} rotated to the vertical averages "
            f"{v:.3g} m/s^2, not about -9.81 (up)")
    _fail_on_a_fix(f, phi, th, t, cols, where, what, eqn1, angles)
    return _vertical_speed_verdict(f, phi, th, t, cols, where, what, eqn1)


def _hypotheses(f: np.ndarray, eqn1: bool) -> dict[str, np.ndarray]:
    """The specific force as it would be if each usual mistake were fixed (unit, sign)."""
    hyps: dict[str, np.ndarray] = {
        "ft/s^2": f * FT,
        "g": f * G0,
        "sign": f * np.array([1.0, 1.0, -1.0]),
        "sign+g": f * np.array([G0, G0, -G0]),
    }
    if eqn1:  # the sign of a load factor does not arise from body states
        hyps = {k: v for k, v in hyps.items() if not k.startswith("sign")}
    return hyps


def _hypothesis_fix(h: str, cols: Mapping[str, Column], eqn1: bool) -> tuple[str, str]:
    """What the columns look like under hypothesis ``h`` and the option that fixes them."""
    names = _f_names(cols, eqn1)
    if h == "ft/s^2":
        extra = " --unit u=ft/s --unit v=ft/s --unit w=ft/s" if eqn1 else ""
        return "look like ft/s^2", _unit_fix(cols, names, "ft/s^2") + extra
    if h == "g":
        return "look like g", _unit_fix(cols, names, "g")
    if h == "sign":
        return ("has the other sign, like a load factor (+1 in level flight)",
                f"give {_map_neg(cols)}")
    unit = "" if "fz" in cols and cols["fz"].unit else " --unit fx=g --unit fy=g --unit fz=g"
    return ("look like load factors in g with fz of the other sign (+1 level)",
            f"give {_map_neg(cols)}{unit}")


def _fail_on_a_fix(f: np.ndarray, phi: np.ndarray, th: np.ndarray, t: np.ndarray | None,
                   cols: Mapping[str, Column], where: str, what: str, eqn1: bool,
                   angles: Sequence[str]) -> None:
    """Raise when a unit or sign of the force, or the angles in degrees, explain the mean."""
    fz_unit = cols["fz"].unit if "fz" in cols else None
    res = {h: abs(_time_mean(t, _down(x, phi, th)) + G0)
           for h, x in _hypotheses(f, eqn1).items()}
    best = min(res, key=res.__getitem__)
    if res[best] <= FIX_TOL:
        if eqn1:
            looks, fix = _hypothesis_fix(best, cols, eqn1)
            _fail(where, f"{what}: they {looks}", fix)
        _fail_per_column(f, phi, th, t, cols, where, what, best, fz_unit)
    in_deg = _time_mean(t, _down(f, phi * DEG, th * DEG))
    if abs(in_deg + G0) <= FIX_TOL:
        _fail(where, f"{what} with the attitude {_names(cols, angles)} as read, "
              f"{in_deg:.3g} m/s^2 if it is in degrees: the angles look like "
              "degrees", _unit_fix(cols, list(angles), "deg"))


def _vertical_speed_verdict(f: np.ndarray, phi: np.ndarray, th: np.ndarray,
                            t: np.ndarray | None, cols: Mapping[str, Column], where: str,
                            what: str, eqn1: bool) -> list[str]:
    """A mean vertical force far from −g: flown (a note) if the vertical speed stays sane.

    Fails when fz of the other sign would halve the vertical speed change, or when the change
    leaves ± 2 :data:`MAX_VERTICAL_SPEED_M_S` (or cannot be told without ``t``).
    """
    swing = vertical_speed_swing(t, _down(f, phi, th)) if t is not None else math.inf
    if t is not None and not eqn1:
        # fz of the other sign that makes the flight twice as calm is the likelier story
        flip = vertical_speed_swing(t, _down(f * np.array([1.0, 1.0, -1.0]), phi, th))
        if flip < 0.5 * swing:
            _fail(where, f"{what}, and the vertical speed would change by {swing:.3g} m/s "
                  f"over the record as read, {flip:.3g} m/s with fz of the other sign: fz "
                  "has the other sign, like a load factor (+1 in level flight)",
                  f"give {_map_neg(cols)}")
    if swing <= 2 * MAX_VERTICAL_SPEED_M_S:
        return [f"{what}: the vertical speed changes by up to {swing:.3g} m/s over the "
                f"record (within ±{MAX_VERTICAL_SPEED_M_S:g} m/s: a parabola, a pull-up?), "
                "so the record is taken as flown"]
    how = (f" (the vertical speed would change by {swing:.3g} m/s, beyond "
           f"±{MAX_VERTICAL_SPEED_M_S:g} m/s)" if t is not None else "")
    _fail(where, what + how, "check the units and signs of the specific force and the "
          "attitude (body axes x forward, y right, z down; f = -g z at rest)")
    return []


def _check_force_magnitude(f: np.ndarray, cols: Mapping[str, Column], where: str,
                           eqn1: bool) -> None:
    """Without the attitude: the median ``|f|`` within 0.3-3 g and the mean ``f_z`` < −0.2 g.

    A failure names the unit or sign that brings them to 0.5-2 g pointing up, if one does.
    """
    mag = np.linalg.norm(f, axis=1)
    med = float(np.median(mag))
    fz_mean = float(np.mean(f[:, 2]))
    if 0.3 * G0 <= med <= 3.0 * G0 and fz_mean < -0.2 * G0:
        return
    what = (f"the specific force {_names(cols, _f_names(cols, eqn1))} has a median magnitude "
            f"of {med:.3g} m/s^2 and a mean z of {fz_mean:.3g} m/s^2, not about 9.81 pointing "
            "up (-z)")
    for h, x in _hypotheses(f, eqn1).items():
        m2 = float(np.median(np.linalg.norm(x, axis=1)))
        z2 = float(np.mean(x[:, 2]))
        if 0.5 * G0 <= m2 <= 2.0 * G0 and z2 < -0.5 * G0:
            looks, fix = _hypothesis_fix(h, cols, eqn1)
            if h == "sign":
                _fail(where, f"{what}: fz {looks}", fix)
            _fail(where, f"{what}: they {looks} (without the attitude the record cannot tell "
                  "the unit of fx, fy apart from fz's: they are taken to share it)", fix)
    _fail(where, what, "check the units and signs of the specific force (body axes, z down; "
          "f = -g z at rest)")


def _fail_per_column(f: np.ndarray, phi: np.ndarray, th: np.ndarray, t: np.ndarray | None,
                     cols: Mapping[str, Column], where: str, what: str, best: str,
                     fz_unit: str | None) -> None:
    """Raise with the fix of :func:`_column_fix` for hypothesis ``best`` (sign, unit)."""
    sign = best.startswith("sign")
    unit = "g" if best in ("g", "sign+g") else ("ft/s^2" if best == "ft/s^2" else None)
    if sign and unit and fz_unit:  # fz's unit is stated: only its sign is wrong
        unit = None
    scale, conv, told = _column_fix(f, phi, th, t, unit, sign)
    if abs(_time_mean(t, _down(f * scale, phi, th)) + G0) > FIX_TOL:  # fx, fy spoil it
        scale, conv, told = np.array([*(_UNIT_SCALE[unit] if unit else 1.0,) * 2,
                                      scale[2]]), ["fx", "fy", "fz"], False
    parts = []
    if sign:
        parts.append(_map_neg(cols))
    if unit:
        parts.append(_unit_fix(cols, conv, unit)[len("give "):])
    looks = []
    if sign and unit:
        looks.append(f"fz looks like a load factor in {unit} with the other sign (+1 level)")
    elif sign:
        looks.append("fz has the other sign, like a load factor (+1 in level flight)")
    else:
        looks.append(f"{', '.join(conv)} look{'s' if len(conv) == 1 else ''} like {unit}")
    rest = [c for c in ("fx", "fy") if c not in conv]
    if unit and rest:
        looks.append(f"{', '.join(rest)} balance{'s' if len(rest) == 1 else ''} the "
                     "horizontal force as read (m/s^2)")
    elif unit and not told:
        looks.append("the record cannot tell the unit of fx, fy (level throughout): they are "
                     "taken to share fz's")
    _fail(where, f"{what}: {'; '.join(looks)}", "give " + " ".join(parts))


def check_omega_dot(file_od: Mapping[str, np.ndarray], derived: np.ndarray,
                    cols: Mapping[str, Column], where: str) -> None:
    """File angular accelerations agree in scale with the derivative of the rates."""
    for i, c in enumerate(("pdot", "qdot", "rdot")):
        if c not in file_od:
            continue
        x, d = file_od[c], derived[:, i]
        dd = float(np.dot(d, d))
        if np.sqrt(dd / d.size) < 0.05:
            continue
        corr = np.corrcoef(x, d)[0, 1] if np.std(x) > 0 else 0.0
        slope = float(np.dot(x, d) / dd)
        if corr > 0.7 and 25.0 < slope < 130.0:
            _fail(where, f"column {_names(cols, [c])} is {slope:.3g} times the derivative of "
                  f"the rates: it looks like deg/s^2", _unit_fix(cols, [c], "deg/s^2")
                  + " (or use the derivative: --omega-dot derive)")


# ---------------------------------------------------------------------------------------------
# the loader's stage "check": the checks above, in the order load_record runs them
# ---------------------------------------------------------------------------------------------
def columns_read(data: Mapping[str, str], units: Mapping[str, str | None],
                 negated: Iterable[str], used: Sequence[str]) -> dict[str, Column]:
    """Where each used signal came from (``-header`` when negated), for the checks' messages."""
    negated = set(negated)
    return {c: Column(("-" if c in negated else "") + data[c], units[c]) for c in used}


def check_samples(t: np.ndarray, si: Mapping[str, np.ndarray], cols: Mapping[str, Column],
                  rows: np.ndarray, where: str) -> None:
    """Before resampling: the time step (:func:`check_time`) and samples no flight can have
    (:func:`check_impossible_samples`), naming the file's ``rows``."""
    check_time(t, cols["t"], where)
    check_impossible_samples(si, cols, rows, where)


def check_signals(t: np.ndarray, omega: np.ndarray, f_cg: np.ndarray, euler: np.ndarray | None,
                  psi_known: bool, cols: Mapping[str, Column], where: str, eqn1: bool,
                  say: Callable[[str], None]) -> None:
    """On the uniform record: attitude against rates, rates, specific force; notes to ``say``.

    Rates and angles are compared first (:func:`check_attitude`): it tells which of the two
    is in degrees. ``eqn1``: the specific force was made from the body states. Each note is
    said as soon as it is found (before a later check fails).
    """
    if euler is not None:
        for msg in check_attitude(t, omega, euler, psi_known, cols, where):
            say(msg)
    check_rates(omega, cols, where)
    angles = ("phi", "theta", "psi") if psi_known else ("phi", "theta")
    for msg in check_specific_force(f_cg, euler, cols, where, eqn1=eqn1, angles=angles, t=t):
        say(msg)


def check_file_omega_dot(si: Mapping[str, np.ndarray], omega: np.ndarray, dt: float,
                         cols: Mapping[str, Column], where: str) -> None:
    """The file's own ``pdot, qdot, rdot`` (if any) against the derivative of the rates
    (:func:`check_omega_dot`, :func:`cuetune.io.derive.differentiate`)."""
    from .derive import differentiate

    file_od = {c: si[c] for c in ("pdot", "qdot", "rdot") if c in si}
    if file_od:
        check_omega_dot(file_od, differentiate(omega, dt), cols, where)
