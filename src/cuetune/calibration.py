"""Calibration split: a tuned MTS scaled down until flights the optimiser never saw stay inside.

An MTS tuned on training flights fits their peaks (docs/robust.md), so the worst-case
constraint over the training flights does not bound the next flight. Calibration restores a
bound from flights held apart for it. The tuned MTS's translational, rotational and tilt gains
``k`` are multiplied by one factor ``s`` in ``(0, 1]`` (the motion engineer's "global motion
gain"), and ``s`` is the largest value for which every one of ``M`` calibration flights keeps
every envelope limit and actuator stroke at or below ``1 - margin``.

Why it holds on the next flight (split conformal reasoning). For a flight ``i`` let ``s_i`` be
the largest scale at which flight ``i`` is inside, and inside at every smaller scale as well;
it depends on the tuned MTS and on that flight only, because the MTS was tuned without the
calibration flights. The calibrated scale is ``s = min_i s_i``. If the ``M`` calibration flights
and a new flight of the task are exchangeable (the same task and conditions, different
turbulence), the new flight's ``s_new`` is the strict minimum of the ``M + 1`` values with
probability at most ``1 / (M + 1)``, and only then does it leave ``1 - margin`` at ``s``. So
``P(new flight beyond 1 - margin) <= 1 / (M + 1)`` (``exceedance_bound``; with 19 calibration
flights 5 %), beyond the limits themselves rarer still. The scale is found on a grid of
:data:`GRID` equal steps from 0 to 1 (every grid point below ``s`` is checked, so a use that
is not monotone in ``s`` is seen), then refined by bisection inside the last step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from . import kernel as K
from .assess import prepare_record
from .errors import CuetuneError
from .metrics import summarise_sums, worst_margin
from .optimise import DEFAULT_MARGIN
from .platform import Platform, load_platform
from .records import FlightRecord
from .tuning import TUNED_INDEX, TUNED_NAMES, MotionTuningSet, load_mts

#: equal steps of the gain scale from 0 to 1 checked before the bisection
GRID = 64
#: bisection steps inside the last feasible grid step (resolution ``1 / (GRID 2^BISECT)``)
BISECT = 8
#: the gains the calibration scales: every channel's ``k`` (high-pass and tilt)
GAIN_NAMES: tuple[str, ...] = tuple(n for n in TUNED_NAMES if n.endswith(".k"))
#: their slots in the kernel's parameter vector
_GAIN_SLOTS = TUNED_INDEX[[TUNED_NAMES.index(n) for n in GAIN_NAMES]]


@dataclass(frozen=True)
class Calibration:
    """A tuned MTS and its calibrated copy (see :func:`calibrate`).

    Attributes
    ----------
    mts : the calibrated MTS, every gain ``k`` times ``gain_scale``
    tuned : the MTS as given
    gain_scale : the factor ``s`` in ``(0, 1]``; 1 when the tuned MTS is already inside
    limit : ``1 - margin``, the fraction of every limit each calibration flight keeps to
    flights : the calibration flights' names
    use_tuned : each flight's peak use of its most-used limit at ``s = 1`` (fraction)
    use : the same at ``gain_scale`` (fraction)
    """

    mts: MotionTuningSet
    tuned: MotionTuningSet
    gain_scale: float
    limit: float
    flights: tuple[str, ...]
    use_tuned: np.ndarray
    use: np.ndarray

    @property
    def exceedance_bound(self) -> float:
        """``1 / (M + 1)``: the chance that a new exchangeable flight goes beyond ``limit``."""
        return 1.0 / (len(self.flights) + 1)

    def table(self) -> pd.DataFrame:
        """Per calibration flight: its peak limit use [%] as tuned and as calibrated."""
        return pd.DataFrame({"flight": list(self.flights),
                             "use_tuned_percent": 100.0 * self.use_tuned,
                             "use_percent": 100.0 * self.use})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (uses in percent of the limit)."""
        return {"mts": self.mts.name, "gain_scale": self.gain_scale,
                "limit_percent": 100.0 * self.limit, "flights": len(self.flights),
                "exceedance_bound": self.exceedance_bound,
                "worst_use_tuned_percent": float(100.0 * self.use_tuned.max()),
                "worst_use_percent": float(100.0 * self.use.max()),
                "worst_flight": self.flights[int(np.argmax(self.use))]}


@dataclass(frozen=True)
class CalibrationFlights:
    """Calibration flights prepared once on a platform (:func:`prepare_calibration`)."""

    preps: tuple[K.Prepared, ...]
    names: tuple[str, ...]
    platform: Platform


def prepare_calibration(records: Sequence[FlightRecord], platform: Platform | str
                        = "heliflight-r") -> CalibrationFlights:
    """Prepare the calibration flights once, for calibrating several MTSs on them."""
    if not records:
        raise CuetuneError("calibrate: give at least one calibration flight")
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    return CalibrationFlights(preps=tuple(prepare_record(r, plat) for r in records),
                              names=tuple(r.name for r in records), platform=plat)


def flight_uses(mts: MotionTuningSet, flights: CalibrationFlights, scales: np.ndarray
                ) -> np.ndarray:
    """Peak use ``(R, P)`` of the most-used limit (envelope or stroke, a fraction of it) of
    every flight with ``mts``'s gains times each of ``scales`` ``(P,)``."""
    params = np.tile(mts.to_params(), (len(scales), 1))
    params[:, _GAIN_SLOTS] *= np.asarray(scales, dtype=float)[:, None]
    return np.array([worst_margin(summarise_sums(K.evaluate_batch(params, prep), prep, None))
                     for prep in flights.preps])


def largest_inside_scale(uses: np.ndarray, scales: np.ndarray, limit: float) -> int:
    """Index of the largest grid scale at which, and at every smaller one, each flight's use
    ``uses`` ``(R, P)`` (the scales ``(P,)`` ascending, the first 0) is at most ``limit``."""
    inside = np.all(uses <= limit, axis=0)
    if not inside[0]:
        raise CuetuneError("calibration: the platform is beyond its limits with every gain at "
                           "0 (the neutral pose itself); check the platform file")
    bad = np.flatnonzero(~inside)
    return int(bad[0] - 1) if bad.size else len(scales) - 1


def calibrated_scale(uses_at: Callable[[np.ndarray], np.ndarray], limit: float
                     ) -> tuple[float, np.ndarray, np.ndarray]:
    """The largest gain scale in ``[0, 1]`` at which, and at every grid scale below, every
    flight's use is at most ``limit``.

    ``uses_at(scales)`` gives the flights' uses ``(R, P)`` at scales ``(P,)``. The scale is
    found on :data:`GRID` equal steps from 0 (:func:`largest_inside_scale`), then by
    :data:`BISECT` bisection steps inside the step where some flight first goes beyond.
    Returns the scale, the uses ``(R,)`` at scale 1 and the uses at the scale.
    """
    grid = np.linspace(0.0, 1.0, GRID + 1)
    uses = uses_at(grid)
    j = largest_inside_scale(uses, grid, limit)
    if j == GRID:
        return 1.0, uses[:, -1].copy(), uses[:, -1].copy()
    lo, hi, at_lo = grid[j], grid[j + 1], uses[:, j].copy()  # inside at lo, beyond at hi
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        u = uses_at(np.array([mid]))[:, 0]
        if np.all(u <= limit):
            lo, at_lo = mid, u
        else:
            hi = mid
    return float(lo), uses[:, -1].copy(), at_lo


def calibrate(mts: MotionTuningSet | str,
              records: Sequence[FlightRecord] | CalibrationFlights,
              platform: Platform | str = "heliflight-r", margin: float = DEFAULT_MARGIN,
              name: str | None = None) -> Calibration:
    """Scale a tuned MTS's gains so that every calibration flight stays inside.

    Parameters
    ----------
    mts : the tuned MTS (an object, a preset name or a file)
    records : the calibration flights: the same task as the training flights, never shown to
        the optimiser (the bound of the module's docstring needs that); or the flights
        prepared once by :func:`prepare_calibration`
    platform : the platform whose envelope and actuator stroke hold (ignored when ``records``
        are prepared)
    margin : every limit is held at ``1 - margin`` of its value on each calibration flight
    name : the calibrated MTS's name (default: the tuned MTS's)

    Returns
    -------
    Calibration
        The calibrated MTS, its gain scale and every flight's limit use before and after.
    """
    tuned = load_mts(mts)
    if not 0.0 <= margin < 1.0:
        raise CuetuneError(f"margin {margin} must be in [0, 1) (a fraction of each limit)")
    flights = (records if isinstance(records, CalibrationFlights)
               else prepare_calibration(records, platform))
    limit = 1.0 - margin
    s, use_tuned, at_s = calibrated_scale(lambda sc: flight_uses(tuned, flights, sc), limit)
    if s <= 0.0:
        raise CuetuneError(
            f"calibration: MTS {tuned.name!r} leaves the limits on some calibration flight "
            f"at any gain above 0 (beyond already at {1 / GRID:.3g} of its gains); the flights "
            "are outside what this platform can follow, or belong to another task")
    gains = tuned.tuned_vector()[[TUNED_NAMES.index(n) for n in GAIN_NAMES]]
    out = tuned.with_tuned(dict(zip(GAIN_NAMES, (s * gains).tolist(), strict=True)),
                           name=name or tuned.name)
    return Calibration(mts=out, tuned=tuned, gain_scale=s, limit=limit,
                       flights=flights.names,
                       use_tuned=use_tuned, use=at_s)
