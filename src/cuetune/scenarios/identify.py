"""Identification of the AH-1S's rate derivatives by perturbation (:func:`rate_derivatives`), from
the settled calm hover of :func:`settled_hover`."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np

from ..diskcache import cached_arrays
from ..errors import ScenarioError
from . import rotational
from .fdm import (
    _AFCS,
    _STATE_PROPS,
    _TRIM,
    FT,
    SIM_STEPS_PER_SAMPLE,
    _apply_controls,
    _new_fdm,
    _perceived,
    _start,
)
from .pilot import PilotModel, PilotSettings, Reference
from .tasks import Settler


def settled_hover(wind_kt: float, rate_hz: float, copies: int = 1,
                  afcs: dict[str, float] | None = None) -> list[Any]:
    """``copies`` FDMs flown in lock-step from the skids to the settled hover in calm air in a
    ``wind_kt`` headwind (the pilot model acts on the first and its controls go to all), with
    the AFCS engaged (``afcs``: gains changed, as for :func:`~cuetune.scenarios.fdm._start`).
    Raises :class:`ScenarioError` if the aircraft is not airborne at the end."""
    dt_rec = 1.0 / rate_hz
    fdms = [_new_fdm(0, dt_rec / SIM_STEPS_PER_SAMPLE) for _ in range(copies)]
    for f in fdms:
        _start(f, wind_kt, afcs)
    a = fdms[0]
    h_ground = a["position/h-agl-ft"] * FT
    pilot = PilotModel(PilotSettings(), dt_rec, _TRIM)
    settle = Settler(rate_hz, h_ground, 0.0)
    ref = Reference(h=h_ground)
    for k in range(settle.n_pre):
        st = _perceived([a[p] for p in _STATE_PROPS], 0.0)
        settle.reference(k, ref)
        if k >= settle.i_spin:
            pilot.hold_integrators = a["forces/fbz-gear-lbs"] != 0.0
            c = pilot.step(st, ref)
            for f in fdms:
                _apply_controls(f, c)
        for _ in range(SIM_STEPS_PER_SAMPLE):
            for f in fdms:
                f.run()
    if a["forces/fbz-gear-lbs"] != 0.0:
        raise ScenarioError("settling hover: the AH-1S is not airborne")
    return fdms


#: the files the identification's result depends on (the disk cache's fingerprint)
SOURCES = tuple(sorted(Path(__file__).parent.glob("*.py")))
_FIELDS = ("moment", "gust", "flapping", "flapping_gust")


@functools.lru_cache(maxsize=32)
def rate_derivatives(wind_kt: float, rate_hz: float = 100.0) -> rotational.RateDerivatives:
    """:func:`identify_rate_derivatives`, once per process and condition, and read from the
    disk cache (:mod:`cuetune.diskcache`) when another process has identified them (the same
    bits: a flight is bit-identical either way)."""

    def compute() -> dict[str, np.ndarray]:
        d = identify_rate_derivatives(wind_kt, rate_hz)
        return {**{f: getattr(d, f) for f in _FIELDS}, "wind_kt": np.array(d.wind_kt)}

    got = cached_arrays("rate_derivatives", {"wind_kt": float(wind_kt),
                                             "rate_hz": float(rate_hz)}, SOURCES, compute)
    return rotational.RateDerivatives(**{f: got[f] for f in _FIELDS},
                                      wind_kt=float(got["wind_kt"]))


def identify_rate_derivatives(wind_kt: float,
                              rate_hz: float = 100.0) -> rotational.RateDerivatives:
    """The AH-1S's aerodynamic rate derivatives in a calm hover in a ``wind_kt`` headwind.

    Identified by perturbation (:mod:`cuetune.scenarios.rotational`): four copies of the same
    flight are flown in lock-step to the settled hover; with the AFCS off, one JSBSim step of
    an external moment about x, y or z gives copies 1-3 a rate difference ``d omega_j`` from
    copy 0 (about 0.01 rad/s) at the next step, where the differences of the aerodynamic and rotor
    moments (``moments/{l,m,n}-aero-lbsft`` airframe, ``-prop-lbsft`` rotors) and of the main
    rotor's flapping (``a1-rad``, ``b1-rad``) give the derivatives by solving against the three
    ``d omega``; :meth:`~cuetune.scenarios.rotational.RateDerivatives.from_parts` keeps the
    aerodynamic part of the rotor's (the gyroscopic part answers the body's rotation only).
    """
    dt = 1.0 / rate_hz / SIM_STEPS_PER_SAMPLE
    fdms = settled_hover(wind_kt, rate_hz, copies=4)
    a = fdms[0]
    inertia = [a[f"inertia/i{c}-slugs_ft2"] for c in ("xx", "yy", "zz")]
    for f in fdms:
        for ch in _AFCS:
            f[f"ap/afcs/{ch}-channel-active-norm"] = 0.0
    # one step with a moment impulse on copies 1-3 (0.01 rad/s over the step)
    for j, f in enumerate(fdms[1:]):
        f[f"external_reactions/{rotational.MOMENTS[j]}/magnitude-lbsft"] = (
            inertia[j] * 0.01 / dt)
    for f in fdms:
        f.run()
    for j, f in enumerate(fdms[1:]):
        f[f"external_reactions/{rotational.MOMENTS[j]}/magnitude-lbsft"] = 0.0
    # JSBSim integrates first and then evaluates the forces: after the next step the rates
    # differ and the moments read are those at the perturbed rates
    for f in fdms:
        f.run()
    rates = np.array([[f[f"velocities/{c}-rad_sec"] for c in "pqr"] for f in fdms])

    def moments(f: Any, kind: str) -> np.ndarray:
        return np.array([f[f"moments/{c}-{kind}-lbsft"] for c in "lmn"]) * rotational.LBFFT

    def flaps(f: Any) -> np.ndarray:
        return np.array([f["propulsion/engine[0]/a1-rad"], f["propulsion/engine[0]/b1-rad"]])

    inv = np.linalg.inv((rates[1:] - rates[0]).T)  # columns: the three perturbations

    def deriv(get: Any) -> np.ndarray:
        return np.stack([get(f) - get(a) for f in fdms[1:]], axis=1) @ inv

    return rotational.RateDerivatives.from_parts(
        airframe=deriv(lambda f: moments(f, "aero")), rotor=deriv(lambda f: moments(f, "prop")),
        flapping=deriv(flaps), wind_kt=float(wind_kt))
