"""What a result was made with: the versions of cuetune, Python and the packages it depends on.

Every result file (a study's ``metrics.json`` and report, an optimisation's ``--json``, a
campaign's manifest, the demo's ``validation.json``) carries :func:`versions`, so a number can be
traced to the code and libraries that computed it. ``constraints.txt`` at the repository's root
pins the tested versions that ``make test`` and ``make demo`` install (README, "Reproducible
installs").
"""

from __future__ import annotations

import platform as _platform
from importlib import metadata

from . import __version__

#: the distributions whose versions can change a result (numerics, the flight model, the solvers,
#: the log parsers, the engine of campaigns); the order is the one printed
RESULT_PACKAGES: tuple[str, ...] = (
    "numpy", "scipy", "numba", "llvmlite", "pandas", "pyarrow", "jsbsim", "cma", "clarabel",
    "daqp", "pyulog", "pymavlink", "dask", "distributed", "matplotlib",
)


def package_version(name: str) -> str:
    """The installed version of distribution ``name``, or ``"not installed"``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def versions() -> dict[str, str]:
    """cuetune's, Python's and every :data:`RESULT_PACKAGES` distribution's version.

    Read from the installed distributions' metadata (nothing is imported), so it is cheap and
    names what pip installed, which is what ``constraints.txt`` pins.
    """
    out = {"cuetune": __version__, "python": _platform.python_version()}
    out.update({name: package_version(name) for name in RESULT_PACKAGES})
    return out


def versions_line() -> str:
    """:func:`versions` as one line for a report: ``cuetune 0.3.0, python 3.11.7, numpy ...``."""
    return ", ".join(f"{k} {v}" for k, v in versions().items())
