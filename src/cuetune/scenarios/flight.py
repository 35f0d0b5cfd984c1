"""The stepping loop: spin up, lift off, settle, fly a task over the moving deck, and record it.

:func:`_fly` steps JSBSim :data:`~cuetune.scenarios.fdm.SIM_STEPS_PER_SAMPLE` times per record
sample: each sample the pilot acts on its delayed view of the aircraft relative to the moving
spot; each step the ground elevation follows the deck under the aircraft, and the gusts, airwake
and gust moments are written (module docstring of :mod:`cuetune.scenarios.jsbsim`). It raises
:class:`~cuetune.errors.ScenarioError` when the aircraft leaves the task
(:data:`DEPARTURE_LIMITS`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields

import numpy as np

from ..errors import ScenarioError
from . import rotational
from .environment import _Environment, _ramp, fade_in
from .fdm import (
    _ACCEL_PROPS,
    _CONTROL_PROPS,
    _ENV_COLS,
    _I,
    _ROW,
    _STATE_PROPS,
    _TRIM,
    FT,
    SIM_STEPS_PER_SAMPLE,
    _apply_controls,
    _new_fdm,
    _perceived,
    _start,
    afcs_gains,
)
from .identify import rate_derivatives
from .pilot import PilotModel, PilotSettings, PilotState, Reference
from .record import _Flight
from .ship import DeckMotion, ShipMotion
from .tasks import HOVER_HEIGHT_M, Settler, Task
from .turbulence import KT, GustField, air_distance_step, wind_to_body

#: limits beyond which the aircraft has left the task (a ScenarioError, never a bad record)
DEPARTURE_LIMITS: dict[str, float] = {
    "attitude_deg": 35.0,  # |phi| or |theta|
    "position_error_m": 15.0,  # horizontal distance from the pilot's reference
    "height_error_m": 6.0,  # from the pilot's reference height
    "touchdown_sink_mps": 3.0,  # a touchdown faster than this (relative to the deck) is a crash
    "mte3_timeout_s": 60.0,  # the descent must end in a touchdown within this time
}

#: the deck motion fades in over this part of the settling hover [s before the record]
_DECK_FADE = (-16.0, -6.0)


def _fly(
    task: Task, env: _Environment, *, rate_hz: float, settings: PilotSettings,
    probes: Sequence[str] = (),
) -> _Flight:
    """Spin up, lift off, settle, then fly ``task`` and record it (see the module docstring).

    ``probes`` are JSBSim properties read at every step of the record (``_Flight.probes``).
    """
    run = _Run(task, env, rate_hz, settings, probes)
    k = 0  # sample counter since the start of the run (settling included)
    while not run.sample(k):
        k += 1
    return run.flight()


class _Run:
    """One flight between its samples: the FDM, the pilot, the gust field and deck motion on
    the step grid, and what has been recorded so far (:func:`_fly` drives it)."""

    def __init__(self, task: Task, env: _Environment, rate_hz: float, settings: PilotSettings,
                 probes: Sequence[str]) -> None:
        self.task, self.env, self.rate_hz, self.settings = task, env, rate_hz, settings
        self.probes = tuple(probes)
        self.dt_rec = 1.0 / rate_hz
        self.dt_sim = self.dt_rec / SIM_STEPS_PER_SAMPLE
        self.fdm = fdm = _new_fdm(env.seed, self.dt_sim)
        task.attach(fdm)
        _start(fdm, env.wind_kt, env.afcs)
        self.deriv = None
        if env.rotational != "off" and env.gusts is not None:
            self.deriv = rate_derivatives(env.wind_kt, rate_hz)

        self.h_ground = fdm["position/h-agl-ft"] * FT
        self.pilot = PilotModel(settings, self.dt_rec, _TRIM)
        self.ref = Reference(y=task.start_y, h=self.h_ground)
        self.lim = DEPARTURE_LIMITS
        self.settle = Settler(rate_hz, self.h_ground, task.start_y)
        self.n_pre = self.settle.n_pre
        self.i_rest = int(round(1.0 * rate_hz))  # the last second of the spin-up
        self.f_rest = np.zeros(3)
        self._air_and_deck()

        self.rows: list[list[float]] = []
        self.phases: list[str] = []
        self.spot_xy: list[tuple[float, float]] = []
        self.touchdown: dict[str, float] | None = None
        self.start_y = task.start_y
        self.env_row = [0.0] * len(_ENV_COLS)

    def _air_and_deck(self) -> None:
        """The gust field along the path through the air and the deck motion on the step grid."""
        env, dt_sim = self.env, self.dt_sim
        # gusts along the path through the air, from the record start: resolution that of the
        # hover into the wind (airspeed x dt_sim), long enough for the task's fastest flight
        n_steps = int(math.ceil((self.task.max_duration_s + 1.0) / dt_sim))
        self.wod = wod = env.wind_kt * KT
        self.field_ = None
        if env.gusts:
            reach = (wod + self.task.max_ground_speed_mps) / env.gusts.airspeed_mps
            self.field_ = GustField(env.gusts, dt_sim, int(math.ceil(n_steps * reach)), env.seed)
        self.s_air = 0.0  # distance flown through the air since the record start [m]
        self.wake = env.airwake
        self.ship = env.ship
        # deck motion on the step grid from the start of the deck fade to the end of the record
        self.k0 = int(math.floor(_DECK_FADE[0] / dt_sim))
        if self.ship is not None:
            t_deck = (np.arange(self.k0, n_steps + 1)) * dt_sim
            self.deck = _deck_on_grid(self.ship, t_deck)
            self.zu = self.ship.ship.deck_height_m
        h_ref = HOVER_HEIGHT_M
        self.i_ref = self.wake.intensity_at(h_ref, 0.0) if self.wake is not None else 1.0

    def sample(self, k: int) -> bool:
        """Fly record sample ``k`` (counted from the start of the settling): the pilot acts,
        JSBSim steps, the sample is recorded once settled. Returns whether the task is done."""
        fdm, n_pre, dt_rec = self.fdm, self.n_pre, self.dt_rec
        t = (k - n_pre) * dt_rec  # record time; negative while settling
        v = [fdm[p] for p in _STATE_PROPS]
        j0 = k * SIM_STEPS_PER_SAMPLE - n_pre * SIM_STEPS_PER_SAMPLE  # step index from t = 0
        dx, dy, hdot_deck = self._deck_under(t, v, j0)
        st = _perceived(v, self.start_y, dx, dy, hdot_deck)
        _check_state(v, st, self.ref, t, self.touchdown is None, self.lim)
        on_ground = v[_I["forces/fbz-gear-lbs"]] != 0.0

        if k < n_pre:
            phase = self.settle.reference(k, self.ref)
        else:
            phase = self.task.reference(t, self.ref, self.h_ground, dt_rec)
            self._touchdown(phase, on_ground, st, t)

        # the pilot acts once per sample; on the ground before lift-off and after touchdown
        # its integrators rest so that they do not wind up against the skids
        if k >= self.settle.i_spin:
            self._act(st, on_ground, t)
        recording = k >= n_pre
        if recording:
            v += [fdm[p] for p in _CONTROL_PROPS]
        acc = [0.0] * len(_ACCEL_PROPS)
        seen: list[float] = []
        # the air moves south at the wind speed (a headwind from the north)
        ds_air = air_distance_step(st.vx, st.vy, -self.wod, 0.0, self.dt_sim)
        for j in range(SIM_STEPS_PER_SAMPLE):
            self._step(j, j0, t, st, ds_air)
            if recording:
                for i, p in enumerate(_ACCEL_PROPS):
                    acc[i] += fdm[p] / SIM_STEPS_PER_SAMPLE
                seen += [fdm[p] for p in self.probes]
        settle, i_rest = self.settle, self.i_rest
        if settle.i_spin - i_rest <= k < settle.i_spin:  # at rest on the skids: f = -g_local
            self.f_rest += np.array([fdm[f"forces/fb{c}-total-lbs"] for c in "xyz"]) / (
                fdm["inertia/mass-slugs"] * i_rest) * FT
        if recording:
            v += acc + self.env_row
            v += seen
            self.rows.append(v)
            self.phases.append(phase)
            self.spot_xy.append((dx, dy))
            td = self.touchdown
            return bool(self.task.done(t, None if td is None else td["t"]))
        return False

    def _deck_under(self, t: float, v: list[float], j0: int) -> tuple[float, float, float]:
        """The moving spot's offset ``dx, dy`` [m] and the deck's rise rate under the aircraft
        [m/s] at this sample (zeros before the deck moves); the deck columns of ``env_row``."""
        if self.ship is None or j0 - self.k0 < 0:
            return 0.0, 0.0, 0.0
        deck, zu = self.deck, self.zu
        g_d = _ramp(t, *_DECK_FADE)
        i_d = j0 - self.k0
        dx, dy = -zu * deck.pitch_rad[i_d] * g_d, zu * deck.roll_rad[i_d] * g_d
        # rise rate of the deck under the aircraft (``x, y`` from the spot, last sample's)
        x_a = v[_I["position/from-start-neu-n-ft"]] * FT - dx
        y_a = v[_I["position/from-start-neu-e-ft"]] * FT + self.start_y - dy
        hdot_deck = (deck.heave_rate_mps[i_d] + x_a * deck.pitch_rate_rad_s[i_d]
                     - y_a * deck.roll_rate_rad_s[i_d]) * g_d
        self.env_row[:4] = [deck.heave_m[i_d] * g_d, deck.roll_rad[i_d] * g_d,
                            deck.pitch_rad[i_d] * g_d, hdot_deck]
        return dx, dy, hdot_deck

    def _touchdown(self, phase: str, on_ground: bool, st: PilotState, t: float) -> None:
        """Note the first ground contact: a touchdown in MTE3 below the sink-rate limit, else a
        crash (:class:`~cuetune.errors.ScenarioError`)."""
        if self.touchdown is None and on_ground:
            lim = self.lim
            if phase != "MTE3":
                raise ScenarioError(f"crash: ground contact during {phase} at t={t:.2f}s")
            sink = -st.hdot
            self.touchdown = {"t": t, "sink_mps": sink, "x_spot": st.x, "y_spot": st.y}
            if sink > lim["touchdown_sink_mps"]:
                raise ScenarioError(
                    f"crash: touchdown at {sink:.2f} m/s sink rate relative to the deck "
                    f"(limit {lim['touchdown_sink_mps']:.1f} m/s) at t={t:.2f}s"
                )

    def _act(self, st: PilotState, on_ground: bool, t: float) -> None:
        """The pilot's controls for this sample, into the FDM; after touchdown the collective
        is lowered over 2 s."""
        self.pilot.hold_integrators = on_ground
        c = self.pilot.step(st, self.ref)
        col = c.collective
        if self.touchdown is not None:  # lower the collective over 2 s after touchdown
            col = max(0.0, c.collective * (1.0 - (t - self.touchdown["t"]) / 2.0))
        _apply_controls(self.fdm, c, col)

    def _step(self, j: int, j0: int, t: float, st: PilotState, ds_air: float) -> None:
        """JSBSim step ``j`` of the sample: the deck's height under the aircraft, the gusts and
        gust moments written, the FDM run, the distance through the air advanced."""
        fdm, dt_sim, ship, k0 = self.fdm, self.dt_sim, self.ship, self.k0
        jj = j0 + j
        h_now = fdm["position/h-agl-ft"] * FT
        if ship is not None and jj - k0 >= 0:
            deck = self.deck
            i_d = jj - k0
            g_d = _ramp(t + j * dt_sim, *_DECK_FADE)
            # deck under the aircraft: spot heave + pitch and roll times the distance
            h_deck = (deck.heave_m[i_d] + st.x * deck.pitch_rad[i_d]
                      - st.y * deck.roll_rad[i_d]) * g_d
            fdm["position/terrain-elevation-asl-ft"] = h_deck / FT
        gn = ge = gd = 0.0
        mom = (0.0, 0.0, 0.0)
        if jj >= 0 and j == 0:
            self.env_row[7] = self.s_air
        if self.field_ is not None and jj >= 0:
            gn, ge, gd, mom = self._gust(j, jj, t, st, h_now)
        fdm["atmosphere/gust-north-fps"] = gn / FT
        fdm["atmosphere/gust-east-fps"] = ge / FT
        fdm["atmosphere/gust-down-fps"] = gd / FT
        for name, m in zip(rotational.MOMENTS, mom, strict=True):
            fdm[f"external_reactions/{name}/magnitude-lbsft"] = m
        if not fdm.run():
            raise ScenarioError(f"JSBSim stopped at t={t:.2f}s")
        if jj >= 0:
            self.s_air += ds_air

    def _gust(self, j: int, jj: int, t: float, st: PilotState,
              h_now: float) -> tuple[float, float, float, tuple[float, ...]]:
        """The gust velocity (north, east, down [m/s]: turbulence, airwake mean and periodic
        parts) and gust moments [lbf ft] at step ``jj``; the gust rates into ``env_row``."""
        wake, ship, wod, dt_sim = self.wake, self.ship, self.wod, self.dt_sim
        mom: tuple[float, ...] = (0.0, 0.0, 0.0)
        fade = fade_in(t + j * dt_sim)
        gust = self.field_.at_distance(self.s_air)
        scale = fade
        if wake is not None:
            scale *= wake.intensity_at(h_now, st.y) / self.i_ref
        ned, omega_b = wind_to_body(gust, st.psi)
        gn, ge, gd = ned * scale
        omega_g = omega_b * scale
        if wake is not None:
            du, dw = wake.mean(wod, h_now)
            gn -= du * fade  # deficit: less air moving south
            gd += dw * fade
            if ship is not None and jj - self.k0 >= 0:
                # the ship's pitch the periodic part left the centre of pitch with
                x_c = ship.ship.spot_m[0] + st.x
                lag = int(round(wake.periodic_delay_s(wod, x_c) / dt_sim))
                up, wp = wake.periodic(wod, h_now,
                                       self.deck.pitch_rad[max(jj - self.k0 - lag, 0)], x_c)
                gn -= up * fade
                gd += wp * fade
        if self.deriv is not None:
            mom = tuple(self.deriv.gust_moment_lbsft(omega_g, self.env.rotational))
        if j == 0:
            self.env_row[4:7] = list(omega_g) if self.deriv is not None else [0.0] * 3
        return gn, ge, gd, mom

    def flight(self) -> _Flight:
        """What was flown and recorded, with the pilot's eye point relative to the c.g."""
        import jsbsim

        fdm, probes = self.fdm, self.probes
        arr = np.asarray(self.rows, dtype=float)
        n_row = len(_ROW)
        flight = _Flight(
            rate_hz=self.rate_hz, env=self.env, settings=self.settings,
            jsbsim_version=str(jsbsim.__version__), h_ground=self.h_ground,
            rows=arr[:, :n_row], phases=self.phases, touchdown=self.touchdown,
            g_local=float(np.linalg.norm(self.f_rest)), start_y=self.start_y,
            derivatives=self.deriv,
            probes={p: arr[:, n_row + i::len(probes)][:, :SIM_STEPS_PER_SAMPLE]
                    for i, p in enumerate(probes)},
            spot_xy=np.asarray(self.spot_xy, dtype=float).reshape(-1, 2), afcs=afcs_gains(fdm),
        )
        flight.r_pilot = np.array([  # structural frame (x aft, y right, z up, in) -> body [m]
            -(fdm["metrics/eyepoint-x-in"] - fdm["inertia/cg-x-in"]),
            fdm["metrics/eyepoint-y-in"] - fdm["inertia/cg-y-in"],
            -(fdm["metrics/eyepoint-z-in"] - fdm["inertia/cg-z-in"]),
        ]) * 0.0254
        return flight


def _deck_on_grid(ship: ShipMotion, t: np.ndarray) -> DeckMotion:
    """The spot's motion at times ``t``: evaluated at 20 Hz and interpolated linearly (the
    deck's encounter frequencies are below about 1 Hz), which keeps the sum of harmonics cheap."""
    coarse = np.arange(t[0], t[-1] + 0.1, 0.05)
    d = ship.deck(coarse)
    return DeckMotion(*(np.interp(t, coarse, getattr(d, f.name)) for f in fields(DeckMotion)))


def _check_state(
    v: list[float], st: PilotState, ref: Reference, t: float, airborne_task: bool,
    lim: dict[str, float],
) -> None:
    """Raise :class:`ScenarioError` when the aircraft has left the task at record time ``t``."""
    when = f"t={t:.2f}s" + (" (settling hover, before the record starts)" if t < 0 else "")
    if not all(math.isfinite(x) for x in v):
        bad = [p for p, x in zip(_STATE_PROPS, v, strict=False) if not math.isfinite(x)]
        raise ScenarioError(f"JSBSim state is not finite ({', '.join(bad[:3])}) at {when}")
    att = math.degrees(max(abs(st.phi), abs(st.theta)))
    if att > lim["attitude_deg"]:
        raise ScenarioError(
            f"attitude beyond {lim['attitude_deg']:.0f} deg (phi={math.degrees(st.phi):.1f}, "
            f"theta={math.degrees(st.theta):.1f} deg) at {when}"
        )
    if not airborne_task:
        return
    drift = math.hypot(st.x - ref.x, st.y - ref.y)
    if drift > lim["position_error_m"]:
        raise ScenarioError(
            f"drifted {drift:.1f} m from the intended position (limit "
            f"{lim['position_error_m']:.0f} m) at {when}"
        )
    dh = st.h - ref.h
    if abs(dh) > lim["height_error_m"]:
        raise ScenarioError(
            f"height {st.h:.1f} m is {dh:+.1f} m off the intended {ref.h:.1f} m (limit "
            f"{lim['height_error_m']:.0f} m) at {when}"
        )

