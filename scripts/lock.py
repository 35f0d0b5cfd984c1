"""Write the constraints file of the versions installed in this environment (``make lock``).

Run by ``make lock`` in a fresh virtual environment into which ``.[test]`` was installed without
constraints, so the file pins the newest versions the index had that day, every one of them
tested by the ``make test`` that follows. cuetune itself and the installer's own tools are left
out (pip, setuptools and wheel build the package; they do not change a result).
"""

from __future__ import annotations

import re
import sys
from datetime import UTC, datetime
from importlib import metadata

SKIP = {"cuetune", "pip", "setuptools", "wheel"}


def canonical(name: str) -> str:
    """The distribution name normalised as PEP 503 does (``PyYAML`` -> ``pyyaml``)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def main() -> int:
    pins = {}
    for dist in metadata.distributions():
        name = canonical(dist.metadata["Name"])
        if name not in SKIP:
            pins[name] = dist.version
    stamp = datetime.now(UTC).strftime("%Y-%m-%d")
    print("# Tested versions of cuetune's dependencies (pip constraints file).")
    print(f"# Written by `make lock` on {stamp} with Python {sys.version.split()[0]};")
    print("# `make test` and `make demo` install exactly these (tests/test_lock.py checks).")
    print("# `make test-latest` tests against the newest versions instead.")
    for name in sorted(pins):
        print(f"{name}=={pins[name]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
