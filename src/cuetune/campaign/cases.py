"""Cases: a flight (:class:`FlightCase`) and the assessment of one MTS on it (:class:`AssessCase`).

Each case is a pure function of its inputs and is named by a content hash: the SHA-256 of a
canonical JSON of the inputs (sorted keys, floats by ``repr``) and the cuetune version
(:data:`CASE_FORMAT` too, so that a change of what a case stores invalidates old parts). A
flight's hash covers the scenario, the grid point, the seed and every scenario option (with its
default filled in); an assessment's hash covers the flight's hash, the MTS's content (every
coefficient, not its file name; for a motion drive of another family its family, name,
parameters and settings, :func:`mts_hash`), the platform's content and the VMPE's axes. So
changing only the MTSs (or one weight of a drive) re-assesses without re-flying, and changing
the cuetune version redoes everything.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .. import __version__
from ..mda.base import MotionDrive
from ..platform import Platform
from ..records import FlightRecord
from ..tuning import MotionTuningSet
from .spec import SCENARIOS, CampaignError, GroupSpec, _pydantic_line

#: version of what a case stores; bump when the part files change shape
CASE_FORMAT = 1


def canonical(obj: Any) -> Any:
    """``obj`` as plain JSON types, deterministically (dataclasses, pydantic models, numpy)."""
    if isinstance(obj, dict):
        return {str(k): canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, list | tuple):
        return [canonical(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [canonical(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        return canonical(obj.item())
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        # repr round-trips every float; -0.0 and 0.0 are the same input
        return repr(obj + 0.0) if math.isfinite(obj) else repr(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if hasattr(obj, "model_dump"):
        return canonical(obj.model_dump())
    raise TypeError(f"cannot hash a {type(obj).__name__}")


def content_hash(kind: str, payload: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of ``payload``, the kind and the cuetune version."""
    text = json.dumps({"kind": kind, "cuetune": __version__, "format": CASE_FORMAT,
                       "inputs": canonical(payload)}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


#: what a campaign assesses: a classical MTS or a motion drive of another family
Assessed = MotionTuningSet | MotionDrive


def mts_hash(mts: Assessed) -> str:
    """Content hash of an MTS: every setting and its name (which the results show).

    A drive of another family (:mod:`cuetune.mda`) hashes its family, name, parameters and
    settings, with the content of any file a setting names (not its search bounds, which do
    not change an assessment). A CWA drive hashes
    as its MTS, so that a CWA's hash is the same however it was loaded.
    """
    if isinstance(mts, MotionDrive):
        if mts.FAMILY == "cwa":
            return content_hash("mts", mts.mts)  # type: ignore[attr-defined]
        return content_hash("mda", {"family": mts.FAMILY, "name": mts.name,
                                    "parameters": mts.values, "settings": mts.settings,
                                    "files": _setting_files(mts.settings)})
    return content_hash("mts", mts)


def _setting_files(settings: dict[str, Any]) -> dict[str, str]:
    """SHA-256 of every file a drive's settings name by path (an MPC's fitted predictor): a
    file refitted under the same name is a changed drive."""
    out = {}
    for key, value in settings.items():
        if isinstance(value, str) and value and Path(value).is_file():
            out[key] = hashlib.sha256(Path(value).read_bytes()).hexdigest()
    return out


def platform_hash(platform: Platform) -> str:
    """Content hash of a platform's envelope, hexapod and head position."""
    return content_hash("platform", platform)


@dataclass(frozen=True)
class FlightCase:
    """One flight: a scenario at one grid point with one seed.

    Attributes
    ----------
    scenario : a key of :data:`~cuetune.campaign.spec.SCENARIOS`
    wind_kt : wind over the deck / mean headwind [kt], None where the scenario has no wind axis
    azimuth_deg : wind-over-deck azimuth [deg] (0 headwind), None where it has none
    sea_state : NATO sea state 3-6, None where the scenario has none
    seed : the flight's random seed
    options_json : the scenario's options, every default filled in, as canonical JSON (so
        that the case is hashable; see :attr:`options`)
    """

    scenario: str
    wind_kt: float | None
    azimuth_deg: float | None
    sea_state: int | None
    seed: int
    options_json: str = "{}"

    @classmethod
    def make(cls, scenario: str, seed: int, wind_kt: float | None = None,
             azimuth_deg: float | None = None, sea_state: int | None = None,
             **options: Any) -> FlightCase:
        """A case with the scenario's options checked and their defaults filled in.

        ``FlightCase.make("hover", seed=3, wind_kt=20, duration_s=10)``.
        """
        info = SCENARIOS.get(scenario)
        if info is None:
            raise CampaignError(f"unknown scenario {scenario!r}; known: {', '.join(SCENARIOS)}")
        given = {"wind_kt": wind_kt, "azimuth_deg": azimuth_deg, "sea_state": sea_state}
        for axis, value in given.items():
            if value is not None and axis not in info.axes:
                raise CampaignError(f"{scenario}: has no {axis} axis")
        try:
            group = GroupSpec.model_validate({
                "scenario": scenario, "seeds": [seed], "mts": ["heliflight-r-baseline"],
                "options": options, **{a: [v] for a, v in given.items() if v is not None},
            })
        except ValidationError as exc:
            raise CampaignError(f"{scenario}: {_pydantic_line(exc)}") from None
        return flight_cases(group)[0]

    @property
    def options(self) -> dict[str, Any]:
        """The scenario's options (a fresh dict)."""
        return json.loads(self.options_json)

    @property
    def inputs(self) -> dict[str, Any]:
        """Everything the flight is a function of (what its hash covers)."""
        return {"scenario": self.scenario, "wind_kt": self.wind_kt,
                "azimuth_deg": self.azimuth_deg, "sea_state": self.sea_state,
                "seed": self.seed, "options": self.options}

    @property
    def hash(self) -> str:
        """The flight's content hash (names its part file)."""
        return content_hash("flight", self.inputs)

    @property
    def label(self) -> str:
        """A short readable name: ``deck-landing 35kt az0 ss4 s2``."""
        parts = [self.scenario]
        if self.wind_kt is not None:
            parts.append(f"{self.wind_kt:g}kt")
        if self.azimuth_deg is not None:
            parts.append(f"az{self.azimuth_deg:g}")
        if self.sea_state is not None:
            parts.append(f"ss{self.sea_state}")
        parts.append(f"s{self.seed}")
        return " ".join(parts)

    def fly(self) -> FlightRecord:
        """Fly the case (JSBSim) and return its record; ``meta["campaign_flight"]`` holds the
        hash and inputs.

        Raises
        ------
        ScenarioError
            When the aircraft leaves the task (deterministic: the same case fails again).
        """
        opts = self.options
        if self.scenario == "deck-landing":
            from ..scenarios import deck_landing

            rec = deck_landing(
                wind_kt=float(self.wind_kt), seed=self.seed, sea_state=int(self.sea_state),
                wind_azimuth_deg=float(self.azimuth_deg), ship=opts["ship"],
                ship_speed_kt=opts["ship_speed_kt"], wave_heading_deg=opts["wave_heading_deg"],
                rate_hz=opts["rate_hz"], rotational_gusts=opts["rotational_gusts"],
                afcs=opts["afcs"] or None)
        elif self.scenario == "hover":
            from ..scenarios import hover

            rec = hover(severity=opts["severity"], seed=self.seed,
                        duration_s=opts["duration_s"], wind_kt=float(self.wind_kt),
                        rate_hz=opts["rate_hz"], rotational_gusts=opts["rotational_gusts"],
                        afcs=opts["afcs"] or None)
        else:
            from ..scenarios.ads33 import fly_task

            kwargs = dict(opts)
            if self.sea_state is not None:
                kwargs["sea_state"] = int(self.sea_state)
            rec = fly_task(self.scenario, seed=self.seed, **kwargs)
        rec.meta["campaign_flight"] = {"hash": self.hash, **self.inputs}
        return rec


@dataclass(frozen=True)
class AssessCase:
    """One MTS (or motion drive of any family) assessed on one flight on one platform.

    Attributes
    ----------
    flight : the flight
    mts : the Motion Tuning Set, or a :class:`cuetune.mda.MotionDrive`
    platform : the platform
    axes : the VMPE's axes (None: all six; ``"dominant"``; or a tuple of axis names)
    """

    flight: FlightCase
    mts: Assessed
    platform: Platform = field(compare=False)
    axes: str | tuple[str, ...] | None = None

    @property
    def mts_hash(self) -> str:
        """Content hash of the MTS."""
        return mts_hash(self.mts)

    @property
    def platform_hash(self) -> str:
        """Content hash of the platform."""
        return platform_hash(self.platform)

    @property
    def hash(self) -> str:
        """The assessment's content hash: flight hash + MTS hash + platform hash + axes."""
        return content_hash("assess", {"flight": self.flight.hash, "mts": self.mts_hash,
                                       "platform": self.platform_hash, "axes": self.axes})


def flight_cases(group: GroupSpec) -> list[FlightCase]:
    """Every flight of a group: the product of its axes and seeds (wind outermost, seed
    innermost)."""
    opts = json.dumps(group.scenario_options, sort_keys=True, separators=(",", ":"))
    out = []
    for wind, az, ss, seed in itertools.product(
            group.axis_values("wind_kt"), group.axis_values("azimuth_deg"),
            group.axis_values("sea_state"), group.seed_list):
        out.append(FlightCase(
            scenario=group.scenario,
            wind_kt=None if wind is None else float(wind),
            azimuth_deg=None if az is None else float(az),
            sea_state=None if ss is None else int(ss),
            seed=int(seed), options_json=opts))
    return out


def axes_key(axes: str | Iterable[str] | None) -> str | tuple[str, ...] | None:
    """The VMPE axes in hashable form."""
    if axes is None or isinstance(axes, str):
        return axes
    return tuple(axes)
