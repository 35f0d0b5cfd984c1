"""Shipped presets: TOML files under ``cuetune/data/<folder>``, or a user's file of the same form.

One reader for every kind that is "a preset name or a TOML path" (platforms, aircraft), so that
they all resolve and fail the same way: an existing file wins over a preset of the same name, an
unknown name lists the presets, and bad TOML names the file.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import CuetuneError


def list_presets(folder: str) -> list[str]:
    """Names of the presets shipped in ``cuetune/data/<folder>`` (sorted)."""
    d = resources.files("cuetune").joinpath("data", folder)
    if not d.is_dir():
        return []
    return sorted(p.name[: -len(".toml")] for p in d.iterdir() if p.name.endswith(".toml"))


def read_preset_or_file(source: str | Path, folder: str, kind: str,
                        error: type[CuetuneError]) -> tuple[dict[str, Any], str]:
    """The parsed TOML of a file path or of a preset in ``data/<folder>``, and its origin label.

    Parameters
    ----------
    source : a TOML path or a preset name
    folder : the preset folder under ``cuetune/data``
    kind : what it is, for messages (``"platform"``, ``"aircraft"``)
    error : the exception class raised, with a one-line message
    """
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise error(f"{path}: cannot read {kind} file ({exc})") from None
        origin = str(path)
    else:
        name = str(source)
        presets = list_presets(folder)
        if name not in presets:
            looks_like_path = path.suffix == ".toml" or len(path.parts) > 1
            what = f"{kind} file not found" if looks_like_path else f"unknown {kind} preset"
            raise error(f"{what}: {name!r}; known presets: {', '.join(presets) or '(none)'}")
        text = (resources.files("cuetune").joinpath("data", folder, f"{name}.toml")
                .read_text(encoding="utf-8"))
        origin = f"{name}.toml"
    try:
        return tomllib.loads(text), origin
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{origin}: invalid TOML ({exc})") from None


#: the kinds of preset, as ``cuetune presets`` names them, and their folders under ``data/``
PRESET_KINDS = {"mts": "mts", "platform": "platforms", "aircraft": "aircraft", "mda": "mda"}


def preset_text(name: str) -> tuple[str, str]:
    """The kind and the TOML text of the shipped preset ``name`` (``cuetune presets NAME``).

    Raises
    ------
    CuetuneError
        For an unknown name (listing the presets, with the nearest one), or a name shipped
        under two kinds (naming both).
    """
    import difflib

    found = [(kind, folder) for kind, folder in PRESET_KINDS.items()
             if name in list_presets(folder)]
    if not found:
        every = [n for folder in PRESET_KINDS.values() for n in list_presets(folder)]
        close = difflib.get_close_matches(name, every, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise CuetuneError(f"no preset named {name!r}{hint}; the presets are: "
                           + ", ".join(every))
    if len(found) > 1:
        raise CuetuneError(f"{name!r} is a preset of several kinds: "
                           + ", ".join(k for k, _ in found))
    kind, folder = found[0]
    text = resources.files("cuetune").joinpath("data", folder, f"{name}.toml").read_text(
        encoding="utf-8")
    return kind, text
