"""Motion Tuning Set (MTS): the coefficients of the Classical Washout Algorithm.

An MTS holds one filter per channel:

* translational high-pass (surge, sway, heave) on specific force, and rotational high-pass
  (roll, pitch, yaw) on Euler-angle rates, both ``k s²/(s² + 2ζωn s + ωn²) · s/(s + ωb)``;
  ``ωb = 0`` gives the 2nd-order form;
* tilt-coordination low-pass (pitch from surge, roll from sway) ``k ωn²/(s² + 2ζωn s + ωn²)``
  on body specific force, then a tilt rate limit and an optional tilt acceleration limit;
* optional input limiters before the filters.

The 16 *tuned* coefficients are the ``k`` and ``wn`` of the 8 channels (:data:`TUNED_NAMES`);
damping, ``wb``, limiters and tilt limits are fixed settings unless an optimisation frees them.
Frequencies are in rad/s everywhere (DESIGN.md §2). The TOML file::

    name = "baseline"
    [translational]
    surge = { k = 0.5, wn = 1.0, zeta = 1.0, wb = 0.1 }
    ...
    [tilt]
    pitch = { k = 0.5, wn = 2.0, zeta = 1.0 }   # from surge
    roll  = { k = 0.5, wn = 2.0, zeta = 1.0 }   # from sway
    rate_limit_deg_s = 3.0
    [limits]                                    # optional, per axis, before the filters
    surge = { kind = "smooth", level_m_s2 = 4.0 }
    roll  = { kind = "hard", level_deg_s = 20.0 }
    [bounds]                                    # optional optimiser bounds per coefficient
    "surge.k" = [0.1, 1.0]
"""

from __future__ import annotations

import difflib
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Literal, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .errors import TuningError
from .fileio import write_text_atomically

TRANSLATIONAL = ("surge", "sway", "heave")
ROTATIONAL = ("roll", "pitch", "yaw")
TILT = ("tilt_pitch", "tilt_roll")
#: channel order used by parameter vectors and the compiled kernel
CHANNELS = TRANSLATIONAL + ROTATIONAL + TILT
#: per-channel slots in the parameter vector
CH_K, CH_WN, CH_ZETA, CH_WB = 0, 1, 2, 3
N_CH_SLOTS = 4
P_TILT_RATE = len(CHANNELS) * N_CH_SLOTS  # rad/s, 0 = no rate limit
P_TILT_ACCEL = P_TILT_RATE + 1  # rad/s², 0 = no acceleration limit
P_LIM_LEVEL = P_TILT_ACCEL + 1  # 6 levels (SI), surge..yaw
P_LIM_KIND = P_LIM_LEVEL + 6  # 6 kinds: 0 none, 1 hard, 2 smooth
N_PARAMS = P_LIM_KIND + 6
LIMITER_KINDS = {"none": 0, "hard": 1, "smooth": 2}

#: the 16 tuned coefficients, in vector order
TUNED_NAMES = tuple(f"{c}.{p}" for c in CHANNELS for p in ("k", "wn"))
TUNED_INDEX = np.array(
    [i * N_CH_SLOTS + (CH_K if p == "k" else CH_WN) for i in range(len(CHANNELS)) for p in "kw"]
)
#: default optimiser bounds (k dimensionless, wn rad/s); each is argued in :data:`BOUND_REASONS`
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    **{f"{c}.k": (0.05, 1.0) for c in TRANSLATIONAL + ROTATIONAL},
    **{f"{c}.wn": (0.1, 5.0) for c in TRANSLATIONAL},
    **{f"{c}.wn": (0.05, 5.0) for c in ROTATIONAL},
    **{f"{c}.k": (0.0, 1.0) for c in TILT},
    **{f"{c}.wn": (0.5, 10.0) for c in TILT},
}
#: why each default bound is where it is (the physics or the source), by coefficient group;
#: the numbers are checked by tests/test_bounds.py
BOUND_REASONS: dict[str, str] = {
    "k upper 1.0": (
        "a high-pass or tilt gain of 1 reproduces the aircraft's motion 1:1; above 1 the "
        "simulator cues more than the aircraft flew (Sinacori's and Schroeder's gain axes end "
        "at 1)"),
    "high-pass k lower 0.05": (
        "below 5 % the channel's strongest cue is a twentieth of the aircraft's: a k at this "
        "bound means the optimiser switched the channel off, which is worth a look"),
    "tilt k lower 0.0": "0 switches tilt coordination off, a legitimate design",
    "translational wn lower 0.1 rad/s": (
        "a specific-force step a through k s^2/(s + wn)^2 settles at a displacement k a / wn^2 "
        "before the 3rd-order term returns it: at 0.1 rad/s a step of 0.05 m/s^2, under the "
        "0.07 m/s^2 surge threshold, already needs 5 m, ten times a short-stroke hexapod's"),
    "rotational wn lower 0.05 rad/s": (
        "a rate step r through k s^2/(s + wn)^2 peaks at an angle k r / (e wn): at 0.05 rad/s "
        "a 3 deg/s step at k = 1 needs 22 deg, the Heliflight-R's whole roll envelope (23 deg)"),
    "high-pass wn upper 5 rad/s": (
        "at 5 rad/s the critically damped 2nd-order high-pass passes 1/26 = 3.8 % at 1 rad/s, "
        "the frequency Sinacori's and Schroeder's criteria judge: the channel is off for the "
        "task"),
    "tilt wn lower 0.5 rad/s": (
        "a critically damped low-pass at 0.5 rad/s reaches 90 % of a sustained force after "
        "7.8 s (3.89 / wn), longer than the manoeuvres it is meant to sustain"),
    "tilt wn upper 10 rad/s": (
        "the tilt is rate limited (3 deg/s, below the canal threshold); a critically damped "
        "low-pass answers a tilt step of A with a peak rate A wn / e, so at 10 rad/s any step "
        "above 3 e / 10 = 0.82 deg meets the rate limit, which then sets the tilt, not the "
        "filter"),
}
_LIMIT_UNITS = {
    "surge": "level_m_s2", "sway": "level_m_s2", "heave": "level_m_s2",
    "roll": "level_deg_s", "pitch": "level_deg_s", "yaw": "level_deg_s",
}


class _Strict(BaseModel):
    # allow_inf_nan=False: inf or nan in any number of an MTS file (a limiter's rate limit...)
    # is refused when the file is read, not met as a traceback in the loop
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class HighPass(_Strict):
    """``k s²/(s² + 2ζωn s + ωn²) · s/(s + ωb)``; ``wn``, ``wb`` in rad/s."""

    k: float = Field(ge=0.0, le=10.0)
    wn: float = Field(gt=0.0, le=100.0)
    zeta: float = Field(default=1.0, gt=0.0, le=10.0)
    wb: float = Field(default=0.0, ge=0.0, le=100.0)


class LowPass(_Strict):
    """``k ωn²/(s² + 2ζωn s + ωn²)``; ``wn`` in rad/s."""

    k: float = Field(ge=0.0, le=10.0)
    wn: float = Field(gt=0.0, le=100.0)
    zeta: float = Field(default=1.0, gt=0.0, le=10.0)


class Translational(_Strict):
    surge: HighPass
    sway: HighPass
    heave: HighPass


class Rotational(_Strict):
    roll: HighPass
    pitch: HighPass
    yaw: HighPass


class Tilt(_Strict):
    pitch: LowPass
    roll: LowPass
    rate_limit_deg_s: float = Field(default=0.0, ge=0.0)
    accel_limit_deg_s2: float = Field(default=0.0, ge=0.0)


class Limiter(_Strict):
    """An input limiter: ``hard`` clips at ``level``, ``smooth`` is ``level·tanh(x/level)``.

    Translational levels are on the specific-force increment from 1 g level, ``f + (0,0,g)``
    [m/s²]; rotational levels on the body rate [deg/s].
    """

    kind: Literal["hard", "smooth", "none"] = "hard"
    level_m_s2: float | None = Field(default=None, gt=0.0)
    level_deg_s: float | None = Field(default=None, gt=0.0)


class Limits(_Strict):
    enabled: bool = True
    surge: Limiter | None = None
    sway: Limiter | None = None
    heave: Limiter | None = None
    roll: Limiter | None = None
    pitch: Limiter | None = None
    yaw: Limiter | None = None


class MotionTuningSet(_Strict):
    """A Motion Tuning Set: 8 channel filters, tilt limits, input limiters, optimiser bounds."""

    name: str = "mts"
    description: str = ""
    translational: Translational
    rotational: Rotational
    tilt: Tilt
    limits: Limits = Limits()
    bounds: dict[str, tuple[float, float]] = Field(default_factory=dict)

    @field_validator("bounds")
    @classmethod
    def _check_bounds(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for key, (lo, hi) in v.items():
            if key not in TUNED_NAMES:
                raise ValueError(f"unknown coefficient {key!r} in bounds; known: {TUNED_NAMES}")
            if not lo <= hi:
                raise ValueError(f"bounds of {key!r}: min {lo} > max {hi}")
            if key.endswith(".wn") and lo <= 0:
                raise ValueError(f"bounds of {key!r}: a frequency bound must be > 0")
        return v

    # ----- channel access -------------------------------------------------------------------
    def channel(self, name: str) -> HighPass | LowPass:
        """The filter of channel ``name`` (one of :data:`CHANNELS`)."""
        if name in TRANSLATIONAL:
            return getattr(self.translational, name)
        if name in ROTATIONAL:
            return getattr(self.rotational, name)
        if name in TILT:
            return getattr(self.tilt, name.removeprefix("tilt_"))
        raise TuningError(f"unknown channel {name!r}; channels are {', '.join(CHANNELS)}")

    @property
    def nonlinear(self) -> bool:
        """Whether any nonlinearity (input limiter, tilt rate or acceleration limit) is on."""
        return bool(
            self.tilt.rate_limit_deg_s > 0
            or self.tilt.accel_limit_deg_s2 > 0
            or np.any(self.to_params()[P_LIM_KIND:] > 0)
        )

    def linear(self) -> MotionTuningSet:
        """A copy with every nonlinearity switched off (limiters, tilt rate/accel limits)."""
        tilt = self.tilt.model_copy(update={"rate_limit_deg_s": 0.0, "accel_limit_deg_s2": 0.0})
        limits = self.limits.model_copy(update={"enabled": False})
        return self.model_copy(update={"tilt": tilt, "limits": limits})

    # ----- vectors for the kernel and the optimiser -----------------------------------------
    def to_params(self) -> np.ndarray:
        """The full parameter vector of length :data:`N_PARAMS` used by the compiled kernel."""
        v = np.zeros(N_PARAMS)
        for i, c in enumerate(CHANNELS):
            ch = self.channel(c)
            v[i * N_CH_SLOTS + CH_K] = ch.k
            v[i * N_CH_SLOTS + CH_WN] = ch.wn
            v[i * N_CH_SLOTS + CH_ZETA] = ch.zeta
            v[i * N_CH_SLOTS + CH_WB] = getattr(ch, "wb", 0.0)
        v[P_TILT_RATE] = math.radians(self.tilt.rate_limit_deg_s)
        v[P_TILT_ACCEL] = math.radians(self.tilt.accel_limit_deg_s2)
        if self.limits.enabled:
            for j, axis in enumerate(TRANSLATIONAL + ROTATIONAL):
                lim: Limiter | None = getattr(self.limits, axis)
                if lim is None or lim.kind == "none":
                    continue
                level = lim.level_m_s2 if j < 3 else lim.level_deg_s
                if level is None:
                    raise TuningError(
                        f"limits.{axis}: give {_LIMIT_UNITS[axis]} for a {lim.kind} limiter"
                    )
                v[P_LIM_LEVEL + j] = level if j < 3 else math.radians(level)
                v[P_LIM_KIND + j] = LIMITER_KINDS[lim.kind]
        return v

    def tuned_vector(self) -> np.ndarray:
        """The 16 tuned coefficients (``k``, ``wn`` per channel) in :data:`TUNED_NAMES` order."""
        return self.to_params()[TUNED_INDEX]

    def with_tuned(self, values: np.ndarray | dict[str, float], name: str | None = None
                   ) -> MotionTuningSet:
        """A copy with some tuned coefficients replaced (vector of 16, or ``{"surge.k": ...}``)."""
        if not isinstance(values, dict):
            arr = np.asarray(values, dtype=float)
            if arr.shape != (len(TUNED_NAMES),):
                raise TuningError(f"expected {len(TUNED_NAMES)} tuned values, got {arr.shape}")
            values = dict(zip(TUNED_NAMES, arr.tolist(), strict=True))
        data = self.model_dump()
        for key, val in values.items():
            if key not in TUNED_NAMES:
                raise TuningError(f"unknown coefficient {key!r}; known: {', '.join(TUNED_NAMES)}")
            chan, coef = key.split(".")
            if chan in TRANSLATIONAL:
                data["translational"][chan][coef] = float(val)
            elif chan in ROTATIONAL:
                data["rotational"][chan][coef] = float(val)
            else:
                data["tilt"][chan.removeprefix("tilt_")][coef] = float(val)
        if name is not None:
            data["name"] = name
        return _validate(data, f"MTS {self.name!r}")

    def tuned_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper optimiser bounds of the 16 tuned coefficients."""
        lo = np.array([self.bounds.get(n, DEFAULT_BOUNDS[n])[0] for n in TUNED_NAMES])
        hi = np.array([self.bounds.get(n, DEFAULT_BOUNDS[n])[1] for n in TUNED_NAMES])
        return lo, hi

    # ----- files ----------------------------------------------------------------------------
    def to_toml(self) -> str:
        """The MTS as TOML text, in the documented file shape (loads back identically)."""
        lines = [f"name = {_q(self.name)}"]
        if self.description:
            lines.append(f"description = {_q(self.description)}")
        lines.append("\n[translational]   # k s^2/(s^2 + 2 zeta wn s + wn^2) * s/(s + wb), rad/s")
        for c in TRANSLATIONAL:
            lines.append(f"{c:<5} = {_hp(getattr(self.translational, c))}")
        lines.append("\n[rotational]      # same form on Euler-angle rates; wb = 0: 2nd order")
        for c in ROTATIONAL:
            lines.append(f"{c:<5} = {_hp(getattr(self.rotational, c))}")
        lines.append("\n[tilt]            # k wn^2/(s^2 + 2 zeta wn s + wn^2), body specific force")
        for c, src in (("pitch", "surge"), ("roll", "sway")):
            lp = getattr(self.tilt, c)
            lines.append(
                f"{c:<5} = {{ k = {_f(lp.k)}, wn = {_f(lp.wn)}, zeta = {_f(lp.zeta)} }}"
                f"   # from {src}"
            )
        lines.append(f"rate_limit_deg_s = {_f(self.tilt.rate_limit_deg_s)}")
        if self.tilt.accel_limit_deg_s2:
            lines.append(f"accel_limit_deg_s2 = {_f(self.tilt.accel_limit_deg_s2)}")
        lim_lines = []
        for axis in TRANSLATIONAL + ROTATIONAL:
            lim = getattr(self.limits, axis)
            if lim is not None:
                parts = [f"kind = {_q(lim.kind)}"]
                for key in ("level_m_s2", "level_deg_s"):
                    if getattr(lim, key) is not None:
                        parts.append(f"{key} = {_f(getattr(lim, key))}")
                lim_lines.append(f"{axis} = {{ {', '.join(parts)} }}")
        if lim_lines or not self.limits.enabled:
            lines.append("\n[limits]")
            lines.append(f"enabled = {str(self.limits.enabled).lower()}")
            lines.extend(lim_lines)
        if self.bounds:
            lines.append("\n[bounds]")
            for key, (lo, hi) in self.bounds.items():
                lines.append(f'"{key}" = [{_f(lo)}, {_f(hi)}]')
        return "\n".join(lines) + "\n"

    def save(self, path: str | Path) -> Path:
        """Write the MTS as TOML (via a temporary file, so nothing is half-written)."""
        return write_text_atomically(path, self.to_toml())


def _f(x: float) -> str:
    """Shortest text that reads back to the same float."""
    return repr(float(x))


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _hp(h: HighPass) -> str:
    return f"{{ k = {_f(h.k)}, wn = {_f(h.wn)}, zeta = {_f(h.zeta)}, wb = {_f(h.wb)} }}"


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The model class of the table at ``loc`` inside an MTS file (None if not a table)."""
    model: type[BaseModel] = MotionTuningSet
    for part in loc:
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        ann = field.annotation
        nxt = next((a for a in (ann, *get_args(ann))
                    if isinstance(a, type) and issubclass(a, BaseModel)), None)
        if nxt is None:
            return None
        model = nxt
    return model


def _validate(data: dict, where: str) -> MotionTuningSet:
    try:
        return MotionTuningSet.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        # a typo ("wm", "serge") is also a missing key: name the unknown key, not the missing one
        err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"]
        if err["type"] == "missing":
            msg = "missing (every channel needs its filter)"
        elif err["type"] == "extra_forbidden":
            key = str(err["loc"][-1])
            model = _model_at(tuple(err["loc"][:-1]))
            allowed = list(model.model_fields) if model is not None else []
            msg = f"unknown key {key!r}"
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
            if close:
                msg += f" (did you mean {close[0]!r}?)"
            if allowed:
                msg += f"; allowed: {', '.join(allowed)}"
        raise TuningError(f"{where}: {loc}: {msg}") from None


def _preset_dir():
    return resources.files("cuetune") / "data" / "mts"


def list_mts_presets() -> list[str]:
    """Names of the MTS presets shipped with cuetune."""
    return sorted(p.name.removesuffix(".toml") for p in _preset_dir().iterdir()
                  if p.name.endswith(".toml"))


def load_mts(source: str | Path | MotionTuningSet) -> MotionTuningSet:
    """Load an MTS from a TOML file path or a preset name (see :func:`list_mts_presets`).

    Raises
    ------
    TuningError
        For a missing or unreadable file, a TOML syntax error, a missing channel, a negative or
        zero frequency, an unknown key or an unknown preset; the message names file and key.
    """
    if isinstance(source, MotionTuningSet):
        return source
    path = Path(source)
    if path.suffix.lower() != ".toml" and not path.exists():
        name = str(source)
        if name not in list_mts_presets():
            raise TuningError(
                f"unknown MTS preset {name!r}; presets: {', '.join(list_mts_presets())} "
                "(or give a .toml file)"
            )
        text = (_preset_dir() / f"{name}.toml").read_text()
        where = f"preset {name!r}"
    else:
        if not path.is_file():
            raise TuningError(f"{path}: MTS file not found")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise TuningError(f"{path}: cannot read MTS file ({exc})") from None
        where = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TuningError(f"{where}: not valid TOML ({exc})") from None
    family = data.pop("family", "cwa")
    if family != "cwa":
        raise TuningError(
            f"{where}: family = {family!r}: this is not a classical washout MTS, and this "
            "takes only those (family absent or \"cwa\"); in Python load it with "
            "cuetune.mda.load_drive; assess, optimise --family, ladder, study, tune, drive, "
            "bound --mts, sinacori, omct and campaigns take every family (docs/mda.md)")
    data.setdefault("name", path.stem if path.suffix else str(source))
    return _validate(data, where)


def load_bounds(path: str | Path) -> dict[str, tuple[float, float]]:
    """Optimiser bounds per coefficient from a TOML file (``--bounds FILE``).

    The file holds ``"surge.k" = [0.1, 0.8]`` lines, at the top level or in a ``[bounds]``
    table (so an MTS file's own table can be reused); ``k`` dimensionless, ``wn`` in rad/s.
    Unnamed coefficients keep the start MTS's bounds or :data:`DEFAULT_BOUNDS`.

    Raises
    ------
    TuningError
        Missing or unreadable file, bad TOML, an unknown coefficient (with the closest name),
        a pair that is not two finite numbers, ``min > max`` or a frequency bound ``<= 0``.
    """
    path = Path(path)
    if not path.is_file():
        raise TuningError(f"{path}: bounds file not found")
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise TuningError(f"{path}: cannot read bounds file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise TuningError(f"{path}: not valid TOML ({exc})") from None
    table = data.get("bounds", data) if isinstance(data.get("bounds"), dict) else data
    out: dict[str, tuple[float, float]] = {}
    for key, pair in table.items():
        if key not in TUNED_NAMES:
            near = difflib.get_close_matches(str(key), TUNED_NAMES, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise TuningError(f"{path}: unknown coefficient {key!r}{hint}; known: "
                              f"{', '.join(TUNED_NAMES)}")
        ok = (isinstance(pair, list) and len(pair) == 2
              and all(isinstance(v, int | float) and not isinstance(v, bool) for v in pair))
        if not ok or not all(math.isfinite(float(v)) for v in pair):
            raise TuningError(f"{path}: {key} = {pair!r}: give two finite numbers [min, max]")
        lo, hi = float(pair[0]), float(pair[1])
        if lo > hi:
            raise TuningError(f"{path}: {key}: min {lo:g} > max {hi:g}")
        if key.endswith(".wn") and lo <= 0:
            raise TuningError(f"{path}: {key}: a frequency bound must be > 0 rad/s")
        if key.endswith(".k") and lo < 0:
            raise TuningError(f"{path}: {key}: a gain bound must be >= 0")
        out[key] = (lo, hi)
    if not out:
        raise TuningError(f"{path}: no bounds in the file (write \"surge.k\" = [0.1, 0.8])")
    return out
