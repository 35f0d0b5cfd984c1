"""The release: one version everywhere (issue 23)."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import cuetune

ROOT = Path(__file__).resolve().parents[1]


def test_one_version_everywhere() -> None:
    """pyproject.toml, cuetune.__version__, the installed metadata and the CHANGELOG's newest
    entry name the same version (campaign hashes include it: a new version re-flies)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    newest = re.search(r"^## (\S+)", (ROOT / "CHANGELOG.md").read_text(), re.M).group(1)
    assert project == cuetune.__version__ == metadata.version("cuetune") == newest
