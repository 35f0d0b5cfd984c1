"""docs/architecture.md's import rules, checked on the source: each layer imports only layers
at or below it; nothing imports the CLI; only the report imports matplotlib."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "cuetune"

#: the layers of docs/architecture.md, bottom first (top-level module or package names)
LAYERS = [
    {"errors", "fileio", "presets", "provenance"},
    {"frames", "tuning", "perception", "aircraft", "io"},
    {"records", "platform", "washout", "kernel", "metrics", "record_options", "cli_options",
     "phases", "recordsets"},
    {"assess"},
    {"optimise", "criteria", "trial", "study", "scenarios", "validation", "calibration"},
    {"ocp", "drive", "tuner", "campaign", "mda"},
    {"report"},
    {"demo", "phase1"},
    {"cli"},
]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> dict[str, Path]:
    out = {}
    for p in SRC.rglob("*.py"):
        parts = p.relative_to(SRC.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path) -> set[str]:
    """The cuetune modules (dotted) that the file imports."""
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("cuetune"):
                continue
            if node.module:
                found.add(mod)
            found.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("cuetune"))
    return found


def _top(dotted: str) -> str | None:
    parts = dotted.split(".")
    return parts[1] if len(parts) > 1 else None


MODULES = _modules()


def test_every_top_level_name_has_a_layer():
    tops = {_top(m) for m in MODULES} - {None, "data"}
    assert tops <= set(LAYER), sorted(tops - set(LAYER))


@pytest.mark.parametrize("name", sorted(m for m in MODULES if _top(m)))
def test_imports_point_down(name):
    own = _top(name)
    for dotted in _imports(name, MODULES[name]):
        while dotted not in MODULES and "." in dotted:
            dotted = dotted.rsplit(".", 1)[0]  # an imported name, not a module
        other = _top(dotted)
        if other is None or other == own:
            continue
        assert LAYER[other] <= LAYER[own], (
            f"{name} (layer {LAYER[own]}) imports {dotted} (layer {LAYER[other]})")


def test_only_the_report_imports_matplotlib():
    users = {m for m, p in MODULES.items()
             if "import matplotlib" in p.read_text() or "from matplotlib" in p.read_text()}
    assert users and all(_top(m) == "report" for m in users), sorted(users)
