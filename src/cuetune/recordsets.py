"""Sets of flight records named on a command line: files, globs, folders and campaigns.

``--train`` and ``--validate`` (and the records of ``optimise``/``ladder``) take any mix of

* a record file (any format :func:`cuetune.records.load_record` reads);
* a glob, ``flights/deck-*-s1?.parquet`` (quoted, so that the shell leaves it alone);
* a folder: every ``.parquet``/``.csv``/``.mat``/``.ulg``/``.bin`` file in it, sorted by name;
* a campaign folder (one with ``manifest.json`` or a ``flights/`` folder, written by ``cuetune
  campaign`` or :func:`cuetune.campaign.fly_cases`): its flights.

An item that names nothing is an error, never an empty set; a record named twice is an error
(it would weigh twice in the mean and the limit statistic).
"""

from __future__ import annotations

import glob
from collections.abc import Iterable
from pathlib import Path

from .errors import CuetuneError

#: file endings a folder's records may have
RECORD_SUFFIXES = (".parquet", ".csv", ".mat", ".ulg", ".bin", ".log", ".txt")
_GLOB_CHARS = set("*?[")


def _campaign_flights(folder: Path) -> list[Path]:
    """The flight files of a campaign folder (``flights/*.parquet``), by name."""
    files = sorted((folder / "flights").glob("*.parquet"))
    if not files:
        raise CuetuneError(f"{folder}: a campaign folder with no flights yet; run "
                           f"`cuetune campaign` on it first")
    return files


def _folder_records(folder: Path) -> list[Path]:
    if (folder / "manifest.json").is_file() or (folder / "flights").is_dir():
        return _campaign_flights(folder)
    files = sorted(p for p in folder.iterdir()
                   if p.is_file() and p.suffix.lower() in RECORD_SUFFIXES)
    if not files:
        raise CuetuneError(f"{folder}: no record files in this folder (looked for "
                           f"{', '.join(RECORD_SUFFIXES)})")
    return files


def expand_record_paths(items: Iterable[str | Path], what: str = "records") -> list[Path]:
    """The record files named by ``items`` (files, globs, folders, campaign folders), in order.

    Raises
    ------
    CuetuneError
        An item that matches no file, a folder with no records, or a file named twice.
    """
    out: list[Path] = []
    for item in items:
        text = str(item)
        path = Path(text)
        if path.is_dir():
            out.extend(_folder_records(path))
        elif path.is_file():
            out.append(path)
        elif _GLOB_CHARS & set(text):
            hits = sorted(Path(p) for p in glob.glob(text, recursive=True))
            files = [p for p in hits if p.is_file()]
            if not files:
                raise CuetuneError(f"{what}: {text!r} matches no file")
            out.extend(files)
        else:
            raise CuetuneError(f"{what}: {text}: no such file or folder")
    seen: dict[Path, Path] = {}
    for p in out:
        key = p.resolve()
        if key in seen:
            raise CuetuneError(f"{what}: {p} is named twice (it would count twice); name "
                               "each record once")
        seen[key] = p
    return out


def disjoint(train: Iterable[Path], validate: Iterable[Path], second: str = "validation",
             first: str = "training") -> None:
    """Refuse a record named in two of the sets (training, calibration, validation): a
    validation or calibration flight must be one the optimiser never saw."""
    common = {p.resolve() for p in train} & {p.resolve() for p in validate}
    if common:
        first_path = sorted(common)[0]
        raise CuetuneError(f"{first_path} is both a {first} and a {second} record; {second} "
                           "flights must be flights the optimiser never saw")
