"""The families and their files: ``family = "..."`` in a TOML file picks the class.

Each family lives in its own module of :mod:`cuetune.mda` that defines ``DRIVE``, its
:class:`cuetune.mda.base.MotionDrive` subclass; :data:`FAMILY_MODULES` maps the family name to
that module (imported on first use). A file without ``family`` is a classical MTS.
Family presets live in ``cuetune/data/mda/`` (the CWA's stay in ``data/mts/``).
"""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path
from typing import Any

from ..errors import TuningError
from ..presets import list_presets
from .base import MotionDrive

#: family name -> module of cuetune.mda that defines ``DRIVE``
FAMILY_MODULES = {
    "cwa": "cuetune.mda.cwa",
    "optimal": "cuetune.mda.optimal",
    "adaptive": "cuetune.mda.adaptive",
    "mpc": "cuetune.mda.mpc",
}
FAMILIES = tuple(FAMILY_MODULES)
PRESET_FOLDER = "mda"


def family_class(family: str) -> type[MotionDrive]:
    """The :class:`MotionDrive` subclass of ``family``.

    Raises
    ------
    TuningError
        Unknown family (listing the known ones) or one not built into this installation.
    """
    mod = FAMILY_MODULES.get(family)
    if mod is None:
        raise TuningError(f"unknown MDA family {family!r}; families: {', '.join(FAMILIES)}")
    try:
        return importlib.import_module(mod).DRIVE
    except ModuleNotFoundError as exc:
        if exc.name == mod:
            raise TuningError(f"MDA family {family!r} is not available in this "
                              "installation") from None
        raise


def list_drive_presets() -> list[str]:
    """Names of the shipped non-CWA family presets (``cuetune/data/mda``)."""
    return list_presets(PRESET_FOLDER)


def drive_from_dict(data: dict[str, Any], where: str, default_name: str = "") -> MotionDrive:
    """Build a drive from the parsed TOML of its file (see :mod:`cuetune.mda.base`)."""
    data = dict(data)
    family = data.pop("family", "cwa")
    if not isinstance(family, str):
        raise TuningError(f"{where}: family = {family!r}: give one of {', '.join(FAMILIES)}")
    cls = family_class(family)
    if family == "cwa":
        return cls.from_mts_dict(data, where, default_name)  # type: ignore[attr-defined]
    allowed = ("name", "description", "parameters", "bounds", "settings")
    for key in data:
        if key not in allowed:
            raise TuningError(f"{where}: unknown key {key!r} in a {family!r} file; allowed: "
                              f"family, {', '.join(allowed)}")
    for key in ("parameters", "bounds", "settings"):
        if not isinstance(data.get(key, {}), dict):
            raise TuningError(f"{where}: {key} must be a table ([{key}])")
    return cls(data.get("parameters", {}), name=str(data.get("name", default_name)),
               description=str(data.get("description", "")), bounds=data.get("bounds", {}),
               settings=data.get("settings", {}), where=where)


def load_drive(source: str | Path | Any) -> MotionDrive:
    """A drive from a TOML file, a family preset (``data/mda``), a CWA preset, or an MTS.

    A :class:`MotionDrive` is returned as it is; a
    :class:`cuetune.tuning.MotionTuningSet` is wrapped in the CWA family.

    Raises
    ------
    TuningError
        Missing or unreadable file, bad TOML, an unknown family, key, parameter or preset.
    """
    from ..tuning import MotionTuningSet, list_mts_presets

    if isinstance(source, MotionDrive):
        return source
    if isinstance(source, MotionTuningSet):
        return family_class("cwa")(mts=source)  # type: ignore[call-arg]
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise TuningError(f"{path}: cannot read MDA file ({exc})") from None
        where, name = str(path), path.stem
    elif str(source) in list_drive_presets():
        from importlib import resources

        name = str(source)
        text = resources.files("cuetune").joinpath("data", PRESET_FOLDER,
                                                   f"{name}.toml").read_text(encoding="utf-8")
        where = f"preset {name!r}"
    elif str(source) in list_mts_presets() or path.suffix.lower() != ".toml":
        if str(source) not in list_mts_presets():
            every = list_mts_presets() + list_drive_presets()
            raise TuningError(f"unknown MTS or MDA preset {str(source)!r}; presets: "
                              f"{', '.join(every)} (or give a .toml file)")
        return family_class("cwa")(mts=source)  # type: ignore[call-arg]
    else:
        raise TuningError(f"{path}: MTS/MDA file not found")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TuningError(f"{where}: not valid TOML ({exc})") from None
    if path.is_file():
        data = _settings_beside(data, path.parent)
    return drive_from_dict(data, where, name)


def _settings_beside(data: dict, folder: Path) -> dict:
    """A string setting naming a file by a relative path (an MPC's ``predictor``, an adaptive
    washout's ``mts``) means the file beside the drive file, as an include would, wherever the
    command runs: such a path is made absolute when that file exists there."""
    settings = data.get("settings")
    if not isinstance(settings, dict):
        return data
    fixed = {k: str(folder / v) if isinstance(v, str) and v and not Path(v).is_absolute()
             and (folder / v).is_file() else v for k, v in settings.items()}
    return {**data, "settings": fixed}


def load_mts_or_drive(source: str | Path | Any) -> Any:
    """What a command that took an MTS now takes: a CWA file, preset or MTS as the
    :class:`cuetune.tuning.MotionTuningSet` that :func:`cuetune.tuning.load_mts` reads (the
    kernel's path, its numbers unchanged), a file or preset of any other family as its
    :class:`MotionDrive` (:func:`load_drive`).

    Raises
    ------
    TuningError
        As :func:`load_drive`.
    """
    from ..tuning import MotionTuningSet, list_mts_presets, load_mts

    if isinstance(source, MotionTuningSet):
        return source
    if isinstance(source, str | Path) and not Path(source).is_file() and str(source) not in (
            list_mts_presets() + list_drive_presets()) and Path(source).suffix != ".toml":
        every = list_mts_presets() + list_drive_presets()
        raise TuningError(f"unknown MTS preset {str(source)!r} (nor a motion drive family's); "
                          f"presets: {', '.join(every)} (or give a .toml file)")
    drive = load_drive(source)
    if drive.FAMILY != "cwa":
        return drive
    if isinstance(source, MotionDrive):
        return source.mts  # type: ignore[attr-defined]
    return load_mts(source)


__all__ = ["FAMILIES", "FAMILY_MODULES", "drive_from_dict", "family_class",
           "list_drive_presets", "load_drive", "load_mts_or_drive"]
