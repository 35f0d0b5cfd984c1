"""A cache on disk of deterministic computations that every new process would repeat.

A campaign's workers are fresh processes: without this, each one's first flight identifies the
rate derivatives (a settled JSBSim hover flown in four copies) and integrates the rotor-disc
turbulence spectra again, about 2 CPU s that the later flights of that process do not pay (their
results sit in an ``lru_cache``). With it, the first process on a machine computes them and
every later one reads them: the arrays are stored as they were computed (``.npz``, float64), so
a flight is bit-identical either way.

Where: ``$CUETUNE_CACHE_DIR`` if set (``off``, ``0`` or the empty string: no cache), else
``$XDG_CACHE_HOME/cuetune`` or ``~/.cache/cuetune``. Each entry is named by the SHA-256 of its
inputs and of a *fingerprint*: the source of the modules its result depends on, the versions of
cuetune, numpy, scipy and JSBSim, the Python version and the CPU's instruction-set features
(numpy's and libm's code paths depend on them), so a change to any of these makes new entries
instead of reusing old ones. An entry also holds its inputs, compared on reading. Writes go
to a temporary file beside the entry, renamed into place: concurrent writers (the workers of a
cluster) leave one whole file. An unreadable entry is recomputed and replaced; a cache folder
that cannot be written is skipped (the result is computed and returned, as without a cache).
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
import platform
import zipfile
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from .errors import CuetuneError
from .fileio import write_atomically

#: the environment variable that moves (or, with ``off``, disables) the cache
ENV = "CUETUNE_CACHE_DIR"
_OFF = {"", "0", "off", "none", "false", "no"}
_log = logging.getLogger(__name__)
_fingerprints: dict[tuple[str, ...], str] = {}
_warned: set[str] = set()


def cache_dir() -> Path | None:
    """The cache's folder (not created here), or None when ``CUETUNE_CACHE_DIR`` turns it off."""
    value = os.environ.get(ENV)
    if value is not None:
        return None if value.strip().lower() in _OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cuetune"


@functools.cache
def _package_version(name: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "none"


def _cpu_features() -> str:
    """numpy's table of the CPU features it found (the same table on the same CPU)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # numpy < 2
        try:
            from numpy.core._multiarray_umath import __cpu_features__ as feats
        except ImportError:
            return "unknown"
    return ",".join(sorted(k for k, on in feats.items() if on))


def fingerprint(sources: Iterable[str | Path]) -> str:
    """SHA-256 of the source files' names and contents, the versions of cuetune, numpy, scipy,
    JSBSim and Python, the machine and its CPU features (once per process and file list)."""
    key = tuple(sorted(str(Path(s).resolve()) for s in sources))
    if key not in _fingerprints:
        h = hashlib.sha256()
        for name in key:
            h.update(Path(name).name.encode())
            h.update(Path(name).read_bytes())
        for pkg in ("cuetune", "numpy", "scipy", "jsbsim"):
            h.update(f"{pkg}={_package_version(pkg)};".encode())
        h.update(f"{platform.python_version()};{platform.machine()};{_cpu_features()}"
                 .encode())
        _fingerprints[key] = h.hexdigest()
    return _fingerprints[key]


def _entry_path(root: Path, kind: str, tag: str) -> Path:
    """Where the entry of ``tag`` (its kind, fingerprint and inputs) lives."""
    return root / kind / f"{hashlib.sha256(tag.encode()).hexdigest()}.npz"


def _read(path: Path, tag: str) -> dict[str, np.ndarray] | None:
    """The arrays of the entry at ``path`` if it is whole and its tag matches, else None."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["__tag__"]) != tag:
                return None
            return {k: z[k] for k in z.files if k != "__tag__"}
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        _log.debug("cuetune cache: %s unreadable (%s); recomputing", path, exc)
        return None


def _write(path: Path, tag: str, arrays: dict[str, np.ndarray]) -> None:
    """Store ``arrays`` at ``path`` through a temporary file renamed into place
    (:func:`~cuetune.fileio.write_atomically`); a folder that cannot be written is reported
    once (logging) and skipped."""

    def save(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, __tag__=np.array(tag), **arrays)

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, save)
    except (OSError, CuetuneError) as exc:
        if str(path.parent) not in _warned:
            _warned.add(str(path.parent))
            _log.warning("cuetune cache: cannot write in %s (%s); computing without it "
                         "(set %s to another folder, or to 'off')", path.parent, exc, ENV)


def cached_arrays(kind: str, inputs: dict[str, object], sources: Iterable[str | Path],
                  compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """``compute()``'s arrays, read from the cache when an entry for ``inputs`` exists.

    Parameters
    ----------
    kind : the computation's name (a sub-folder of the cache)
    inputs : everything the result depends on besides the modules' code and the versions
        (JSON-serialisable; floats are written exactly)
    sources : the source files the result depends on (see :func:`fingerprint`)
    compute : makes the arrays (names without a leading ``__``) when there is no entry

    Returns
    -------
    dict
        Name → array, as ``compute`` returned them (the same bits).
    """
    root = cache_dir()
    if root is None:
        return compute()
    inputs_json = json.dumps(inputs, sort_keys=True, allow_nan=True)
    fp = fingerprint(sources)
    tag = f"{kind}\n{fp}\n{inputs_json}"
    path = _entry_path(root, kind, tag)
    got = _read(path, tag)
    if got is not None:
        return got
    arrays = {k: np.asarray(v) for k, v in compute().items()}
    _write(path, tag, arrays)
    return arrays
