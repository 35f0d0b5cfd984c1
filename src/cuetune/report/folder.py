"""The study folder: the one layer above the study (which computes) and the report (which draws).

:mod:`cuetune.study` loads and assesses a study and gives a :class:`~cuetune.study.StudyResult`
and its :func:`~cuetune.study.metrics_json`; :mod:`cuetune.report.figures` and
:mod:`cuetune.report.html` draw from them. :func:`write_study` puts it all in a folder
(``report.html`` self-contained, ``figures/*.png|svg``, ``metrics.csv``, ``metrics.json``,
``signals/<condition>__<mts>.parquet``), written into a temporary folder beside the output folder
and moved into place at the end; :func:`run_study_cli` is what ``cuetune study`` does.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from .. import __version__
from ..errors import CuetuneError
from ..record_options import RecordOptions
from ..study import Progress, StudyResult, metrics_json, slug, study_spec

#: the file that marks a folder as written by :func:`write_study` (safe to replace)
MARKER = ".cuetune-study"


def check_out_dir(out_dir: Path) -> None:
    """Fail before any work unless ``out_dir`` may be (re)written.

    Raises
    ------
    CuetuneError
        ``out_dir`` is a file, a non-empty folder without the cuetune marker, or its parent
        folder does not exist.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise CuetuneError(f"{out_dir}: exists and is a file; give a folder for the study")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / MARKER).is_file():
        raise CuetuneError(f"{out_dir}: folder is not empty and not a cuetune study folder; "
                           "give a new or empty folder")
    if not out_dir.parent.is_dir():
        raise CuetuneError(f"{out_dir.parent}: folder does not exist")


def _write_contents(result: StudyResult, tmp: Path, command_line: str | None) -> None:
    from . import figures as F
    from .html import render_report

    (tmp / "figures").mkdir()
    (tmp / "signals").mkdir()
    result.metrics.to_csv(tmp / "metrics.csv", index=False, float_format="%.10g")
    mj = metrics_json(result)
    (tmp / "metrics.json").write_text(json.dumps(mj, indent=2, ensure_ascii=False) + "\n",
                                      encoding="utf-8")
    for (cond, lab), a in result.assessments.items():
        a.signals.to_parquet(tmp / "signals" / f"{slug(cond)}__{slug(lab)}.parquet", index=False)
    figs = F.study_figures(result)
    for fig in figs:
        F.save_figure(fig, tmp / "figures" / fig.key)
    html = render_report(result, figs, mj, command_line=command_line)
    (tmp / "report.html").write_text(html, encoding="utf-8")
    (tmp / MARKER).write_text(json.dumps({"cuetune_version": __version__,
                                          "created": result.created}) + "\n")


def write_study(result: StudyResult, out_dir: str | Path, command_line: str | None = None
                ) -> Path:
    """Write the report, figures, metrics and signals of a study into ``out_dir``.

    Everything is written into a temporary folder beside ``out_dir`` and moved into place at
    the end, so a failure leaves ``out_dir`` as it was. An existing cuetune study folder (one
    with a ``.cuetune-study`` marker) or an empty folder is replaced.

    Parameters
    ----------
    result : StudyResult
    out_dir : folder to write
    command_line : str, optional
        Shown in the report's provenance.

    Returns
    -------
    Path
        ``out_dir / "report.html"``.

    Raises
    ------
    CuetuneError
        ``out_dir`` is a file, a non-empty folder not written by cuetune, or its parent folder
        does not exist.
    """
    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    tmp = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.", suffix=".part"))
    old: Path | None = None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; a report folder is not
        _write_contents(result, tmp, command_line)
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.",
                                        suffix=".old"))
            os.rmdir(old)
            os.replace(out_dir, old)
        try:
            os.replace(tmp, out_dir)
        except BaseException:
            if old is not None:  # put the previous study back
                os.replace(old, out_dir)
                old = None
            raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and old.exists():
            shutil.rmtree(old, ignore_errors=True)
    return out_dir / "report.html"


def run_study_cli(study_toml: Path | None, records: list[str], mts: list[str], platform: str,
                  out_dir: Path, ratings: Path | None, axes: list[str] | None,
                  command_line: str, progress: Progress | None = None,
                  record_options: RecordOptions | None = None,
                  warn: Callable[[str], None] | None = None,
                  bound: bool = False) -> StudyResult:
    """What ``cuetune study [STUDY.toml] [--record ...] [--mts ...] --out DIR`` does.

    Checks ``out_dir``, builds the study with :func:`cuetune.study.study_spec` (see there for
    ``study_toml``, ``records``, ``mts``, ``platform``, ``ratings``, ``axes``,
    ``record_options`` and ``warn``), assesses it and writes the folder with
    :func:`write_study`; ``command_line`` goes into the report. ``bound``: also compute each
    condition's achievable optimum and certified lower bound of the VMPE
    (:func:`cuetune.study.add_bounds`) for the VMPE figure.

    Returns
    -------
    StudyResult

    Raises
    ------
    CuetuneError
        Any bad input; checked before anything is computed, and nothing is written then.
    """
    out_dir = Path(out_dir)
    check_out_dir(out_dir)
    spec = study_spec(study_toml, records, mts, platform, ratings, axes,
                      record_options=record_options, warn=warn)
    result = spec.run(progress)
    if bound:
        from ..study import add_bounds

        add_bounds(result, warn=warn)
    write_study(result, out_dir, command_line=command_line)
    return result
