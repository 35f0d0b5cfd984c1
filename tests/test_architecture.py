"""docs/architecture.md's import rules, checked on the source: each layer imports only layers
at or below it, and no two packages import each other, even round a circle; nothing imports
the CLI; only the report imports matplotlib or builds HTML. The layers are read from the
document's own table, and its tables must name every module the code has."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "cuetune"
DOC = ROOT / "docs" / "architecture.md"


def _doc_tables(heading: str) -> list[list[list[str]]]:
    """The tables under ``## heading`` in docs/architecture.md: rows of cells, headers left out."""
    text = DOC.read_text(encoding="utf-8")
    part = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    tables: list[list[list[str]]] = []
    rows: list[list[str]] = []
    for line in part.splitlines() + [""]:
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif rows:
            tables.append(rows[2:])  # after the header and the |---| line
            rows = []
    return tables


def _names(cell: str) -> list[str]:
    """The module or package names written in backticks in a cell (``pkg/`` → ``pkg``)."""
    return [m.rstrip("/") for m in re.findall(r"`([A-Za-z_][A-Za-z0-9_]*/?)`", cell)]


def _doc_layers() -> list[set[str]]:
    """The layers of docs/architecture.md's "Layers" table, bottom first."""
    layers = []
    for i, (layer, cell) in enumerate(_doc_tables("Layers: who may import whom")[0]):
        assert layer.split()[0] == str(i), f"docs/architecture.md: layer row {layer!r} out of order"
        layers.append(set(_names(cell)))
    return layers


#: the layers of docs/architecture.md, bottom first (top-level module or package names)
LAYERS = _doc_layers()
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


def _module_of(dotted: str) -> str:
    while dotted not in MODULES and "." in dotted:
        dotted = dotted.rsplit(".", 1)[0]  # an imported name, not a module
    return dotted


def _package_graph() -> dict[str, set[str]]:
    """Top-level name → the other top-level names it imports."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        own = _top(name)
        if own is None:
            continue
        for dotted in _imports(name, path):
            other = _top(_module_of(dotted))
            if other is not None and other != own:
                graph.setdefault(own, set()).add(other)
    return graph


def test_every_top_level_name_has_a_layer():
    tops = {_top(m) for m in MODULES} - {None, "data"}
    assert tops <= set(LAYER), sorted(tops - set(LAYER))


def test_the_doc_layers_name_only_what_exists():
    tops = {_top(m) for m in MODULES} - {None, "data"}
    assert set(LAYER) <= tops, sorted(set(LAYER) - tops)
    assert sum(len(names) for names in LAYERS) == len(LAYER), "a name in two layers"


@pytest.mark.parametrize("name", sorted(m for m in MODULES if _top(m)))
def test_imports_point_down(name):
    own = _top(name)
    for dotted in _imports(name, MODULES[name]):
        dotted = _module_of(dotted)
        other = _top(dotted)
        if other is None or other == own:
            continue
        assert LAYER[other] <= LAYER[own], (
            f"{name} (layer {LAYER[own]}) imports {dotted} (layer {LAYER[other]})")


def test_no_circle_between_packages():
    """Within a layer too, the imports between top-level names run one way (no cycle)."""
    graph = _package_graph()
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            assert state.get(nxt) != 1, "import circle: " + " -> ".join(
                path[path.index(nxt):] + [node, nxt] if nxt in path else path + [node, nxt])
            if nxt not in state:
                visit(nxt, path + [node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])


def test_the_doc_names_every_module():
    """Every top-level module is in the "Top level" table, every package's modules in its row
    of the "Packages" table."""
    top_table, package_table = _doc_tables("Packages and modules")[:2]
    listed = {n for row in top_table for n in _names(row[0])}
    missing = sorted({p.stem for p in SRC.glob("*.py")} - listed)
    assert not missing, f"docs/architecture.md's top-level table lacks {missing}"
    rows = {_names(row[0])[0]: set(_names(row[1])) for row in package_table}
    packages = {p.parent.name for p in SRC.glob("*/__init__.py")}
    assert packages <= set(rows), sorted(packages - set(rows))
    for pkg in sorted(packages):
        code = {p.stem for p in (SRC / pkg).glob("*.py") if not p.stem.startswith("__")}
        lacking = sorted(code - rows[pkg])
        assert not lacking, f"docs/architecture.md's {pkg}/ row lacks {lacking}"


def test_only_the_report_imports_matplotlib():
    users = {m for m, p in MODULES.items()
             if "import matplotlib" in p.read_text() or "from matplotlib" in p.read_text()}
    assert users and all(_top(m) == "report" for m in users), sorted(users)


#: an HTML element's opening tag
_HTML_TAG = re.compile(r"<(?:!doctype|html|head|body|table|tr|td|th|div|p|h[1-6]|img|ul|li|"
                       r"code|style|span|b|a)(?:\s[^<>]*)?>", re.IGNORECASE)


def _strings(path: Path) -> list[str]:
    """The string constants of a module, f-strings' literal parts included."""
    return [n.value for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Constant) and isinstance(n.value, str)]


def test_only_the_report_builds_html():
    builders = {m for m, p in MODULES.items()
                if any(_HTML_TAG.search(s) for s in _strings(p))}
    assert builders and all(_top(m) == "report" for m in builders), sorted(
        m for m in builders if _top(m) != "report")
