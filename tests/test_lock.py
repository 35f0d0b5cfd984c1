"""Reproducible installs (issue 23): the environment holds exactly the locked versions.

``make test`` installs ``.[test]`` with ``-c constraints.txt``; this checks every pin against
what is installed, and that the lock covers every distribution cuetune and its test extra need,
so that a package the index moved, or a dependency added to pyproject.toml and not locked, is
seen. ``make test-latest`` deselects it (marker ``lock``): there the versions differ by intent.
"""

from __future__ import annotations

import re
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from cuetune.provenance import RESULT_PACKAGES, versions

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "constraints.txt"

pytestmark = pytest.mark.lock


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _pins() -> dict[str, str]:
    pins = {}
    for k, line in enumerate(LOCK.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)", line)
        assert m, f"constraints.txt line {k}: {line!r} is not NAME==VERSION"
        pins[_canonical(m.group(1))] = m.group(2)
    return pins


def _requirement_names(dist: str, extras: tuple[str, ...] = ()) -> set[str]:
    """The distributions ``dist`` requires here (markers evaluated, with the given extras)."""
    names = set()
    for text in metadata.requires(dist) or []:
        req = Requirement(text)
        if req.marker is not None and not any(
                req.marker.evaluate({"extra": e}) for e in ("", *extras)):
            continue
        names.add(_canonical(req.name))
    return names


def test_every_pin_is_installed_at_its_version() -> None:
    pins = _pins()
    assert len(pins) > 20, "constraints.txt looks empty"
    wrong = {}
    for name, version in pins.items():
        try:
            got = metadata.version(name)
        except metadata.PackageNotFoundError:
            got = "not installed"
        if got != version:
            wrong[name] = (version, got)
    assert not wrong, ("installed versions differ from constraints.txt (locked, installed): "
                       f"{wrong}; run `make clean test` to reinstall the lock, or `make lock` "
                       "to refresh it")


def test_the_lock_covers_cuetune_and_its_test_extra_transitively() -> None:
    pins = _pins()
    todo = list(_requirement_names("cuetune", ("test",)))
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(_requirement_names(name))
    missing = sorted(seen - set(pins) - {"cuetune", "pip", "setuptools", "wheel"})
    assert not missing, f"required but not locked in constraints.txt: {missing}; run `make lock`"


def test_results_name_the_locked_versions() -> None:
    from physics_util import multisine_record

    from cuetune.assess import assess

    pins, got = _pins(), versions()
    assert set(RESULT_PACKAGES) <= set(got)
    for name in RESULT_PACKAGES:
        assert got[name] == pins[_canonical(name)], name
    # an assessment's JSON (assess --json) carries them
    d = assess(multisine_record(3.0), signals=False).to_dict()
    assert d["versions"] == got

