"""The seed paper's Phase I (pre-validation) on JSBSim data: ``cuetune demo --phase 1``.

For each of the three land-based tasks (:mod:`cuetune.scenarios.ads33`: Superslide, Lateral
reposition, Pirouette):

1. fly it (seed ``seed``) and write the record;
2. derive a dominant-axis ladder of four MTSs from :data:`START_MTS` (only the channels of the
   record's ``dominant_axes`` move, :func:`cuetune.optimise.ladder` with ``free="dominant"``,
   ``axes="dominant"``): the VMPE is the mean RMSE of the dominant axes (Eqn 10 or 11);
3. tabulate the VMPE per rung, place the rungs on the Sinacori chart (the seed's Fig. 10) and,
   when a ratings file is given, plot the VMPE against the pilots' Overall Motion Fidelity
   Ratings (OMFR, Fig. 11) with the bands of the rating scale (:data:`OMFR_BANDS`).

Everything goes to ``out_dir/phase1/``: ``records/``, ``mts/<task>/``, ``phase1.json``,
figures (PNG) and ``report.html`` (self-contained), drawn and built by
:mod:`cuetune.report.phase1` (this module computes).

Ratings: a CSV with ``condition,mts,rating,scale`` (as for ``cuetune study``), ``condition`` a
task name (``superslide``, ``lateral-reposition``, ``pirouette``), ``mts`` a rung name
(``benign`` ... ``optimised``), ``scale`` ``OMFR``.

The Jones Motion Rating Scale (the seed's Fig. 8, after Jones et al., AHS Forum 73, 2017) is
only a figure in the seed; its text could not be retrieved. :data:`OMFR_BANDS` are therefore
an assumption with the structure of the Cooper-Harper-like fidelity scales used at Liverpool
(1-10, three levels and a worst category); replace them with the published bands.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .criteria.sinacori import sinacori
from .errors import CuetuneError
from .fileio import write_text_atomically
from .optimise import LADDER_TOLERANCE, ladder
from .records import FlightRecord, _jsonable
from .report import phase1 as report_phase1
from .report.phase1 import Phase1Facts
from .report.phase1 import table_cell as table_cell  # re-exported: cuetune.phase1.table_cell
from .scenarios import ads33
from .tuning import MotionTuningSet

#: the start of every Phase I ladder: the baseline with a heave gain that keeps the platform
#: inside its limits on the Superslide (see the preset's description)
START_MTS = "heliflight-r-phase1"
PLATFORM = "heliflight-r"
RUNGS = 4
#: OMFR bands (lowest rating, highest rating, label); an assumption, see the module docstring
OMFR_BANDS: tuple[tuple[float, float, str], ...] = (
    (1.0, 3.5, "Level 1: motion representative"),
    (3.5, 6.5, "Level 2: deficiencies, improvement warranted"),
    (6.5, 9.5, "Level 3: not representative, improvement required"),
    (9.5, 10.0, "motion detrimental"),
)
OMFR_BANDS_SOURCE = ("assumed (Cooper-Harper-like 1-10 structure); the seed shows the Jones "
                     "scale only as its Fig. 8")


@dataclass
class TaskResult:
    """One task of Phase I: its record, ladder and table."""

    task: str
    record: FlightRecord
    record_path: Path
    mts: list[MotionTuningSet]
    mts_paths: list[Path]
    table: pd.DataFrame
    sinacori: dict[str, dict[str, dict[str, Any]]]
    ratings: pd.DataFrame | None = None


@dataclass
class Phase1Result:
    """What Phase I made."""

    tasks: list[TaskResult]
    report: Path
    json_path: Path
    figures: dict[str, Path] = field(default_factory=dict)

    def headline(self) -> pd.DataFrame:
        """VMPE per task (rows) and rung (columns), in each task's unit."""
        rows = {}
        for tr in self.tasks:
            unit = tr.table["objective_unit"].iloc[0]
            rows[f"{tr.task} [{unit}]"] = dict(zip(tr.table["name"], tr.table["objective"],
                                                   strict=True))
        return pd.DataFrame(rows).T


def read_ratings(path: str | Path) -> pd.DataFrame:
    """Read an OMFR ratings CSV (``condition,mts,rating,scale``; see the module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise CuetuneError(f"{p}: ratings file not found")
    try:
        df = pd.read_csv(p)
    except Exception as exc:  # noqa: BLE001 - any parse failure is a bad file
        raise CuetuneError(f"{p}: not a readable CSV ({exc})") from None
    need = {"condition", "mts", "rating"}
    if not need <= set(df.columns):
        raise CuetuneError(f"{p}: needs the columns condition, mts, rating (and scale); has "
                           f"{', '.join(map(str, df.columns))}")
    if "scale" in df.columns:
        bad = df[df["scale"].astype(str).str.upper() != "OMFR"]
        if len(bad):
            raise CuetuneError(f"{p}: row {int(bad.index[0]) + 2}: scale {bad['scale'].iloc[0]!r};"
                               " Phase I ratings are OMFR")
    r = pd.to_numeric(df["rating"], errors="coerce")
    lo, hi = OMFR_BANDS[0][0], OMFR_BANDS[-1][1]
    bad = ~((r >= lo) & (r <= hi))
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise CuetuneError(f"{p}: row {i + 2}: rating {df['rating'].iloc[i]!r} is not a number "
                           f"in {lo:g}-{hi:g}")
    unknown = sorted(set(df["condition"].astype(str)) - set(ads33.TASKS))
    if unknown:
        raise CuetuneError(f"{p}: unknown task(s) {', '.join(unknown)}; the conditions are "
                           f"{', '.join(ads33.TASKS)}")
    return pd.DataFrame({"condition": df["condition"].astype(str), "mts": df["mts"].astype(str),
                         "rating": r.astype(float)})


def run_phase1(out_dir: str | Path = "demo-out", seed: int = 0, budget: int = 1500,
               ratings: str | Path | pd.DataFrame | None = None,
               say: Callable[[str], None] | None = None,
               phase2_link: str | None = None,
               records: dict[str, FlightRecord] | None = None) -> Phase1Result:
    """Run Phase I into ``out_dir/phase1`` (see the module docstring).

    Parameters
    ----------
    out_dir : folder of the demo; Phase I writes into its ``phase1`` subfolder
    seed : scenario and optimiser seed
    budget : MTS evaluations of each task's optimisation (the ladder's top rung)
    ratings : OMFR ratings (CSV path or DataFrame ``condition, mts, rating``), optional
    say : progress messages
    phase2_link : relative link to a Phase II report to show at the top, optional
    records : records to use instead of flying, by task name (each must carry
        ``meta["dominant_axes"]``; e.g. one's own simulator's records of these tasks)
    """
    say = say or (lambda _m: None)
    rat = read_ratings(ratings) if isinstance(ratings, str | Path) else ratings
    out = Path(out_dir) / "phase1"
    if out.exists() and not out.is_dir():
        raise CuetuneError(f"{out}: exists and is not a folder")
    (out / "records").mkdir(parents=True, exist_ok=True)
    results: list[TaskResult] = []
    for task in (list(records) if records else ads33.TASKS):
        if records:
            rec = records[task]
        else:
            say(f"Phase I: flying the AH-1S {task} (JSBSim, seed {seed})")
            rec = ads33.fly_task(task, seed=seed)
        rpath = rec.save(out / "records" / f"{rec.name}.parquet")
        say(f"Phase I: dominant-axis ladder on {task} ({', '.join(rec.meta['dominant_axes'])})")
        sets, table, _ = ladder([rec], START_MTS, PLATFORM, rungs=RUNGS, budget=budget,
                                seed=seed, free="dominant", axes="dominant")
        (out / "mts" / task).mkdir(parents=True, exist_ok=True)
        mpaths = [m.save(out / "mts" / task / f"{m.name}.toml") for m in sets]
        sin = {m.name: {ch: p._asdict() for ch, p in sinacori(m).items()} for m in sets}
        for ch in ("roll", "pitch", "yaw", "surge", "sway", "heave"):
            table[f"sinacori_{ch}_region"] = [sin[m.name][ch]["region"] for m in sets]
        sub = None
        if rat is not None:
            sub = rat[rat["condition"] == task]
            names = {m.name for m in sets}
            bad = sorted(set(sub["mts"]) - names)
            if bad:
                raise CuetuneError(f"ratings: {task}: unknown MTS {', '.join(bad)}; the rungs "
                                   f"are {', '.join(m.name for m in sets)}")
            mean = sub.groupby("mts")["rating"].mean()
            table["omfr_mean"] = [float(mean.get(m.name, math.nan)) for m in sets]
        results.append(TaskResult(task, rec, rpath, sets, mpaths, table, sin, sub))
    say("Phase I: figures and report")
    figs = _figures(results, out)
    jpath = write_text_atomically(out / "phase1.json", json.dumps(_json(results), indent=2))
    report = write_text_atomically(out / "report.html", _html(results, figs, phase2_link))
    return Phase1Result(results, report, jpath, figs)


# --------------------------------------------------------------------------------------------
def _json(results: list[TaskResult]) -> dict[str, Any]:
    return {
        "phase": 1, "start_mts": START_MTS, "platform": PLATFORM,
        "ladder_tolerance": LADDER_TOLERANCE,
        "omfr_bands": [list(b) for b in OMFR_BANDS], "omfr_bands_source": OMFR_BANDS_SOURCE,
        "tasks": [{
            "task": tr.task, "record": str(tr.record_path.name),
            "dominant_axes": tr.record.meta["dominant_axes"],
            "task_standard": _jsonable(tr.record.meta["task_standard"]),
            "vmpe_kind": str(tr.table["vmpe_kind"].iloc[0]),
            "vmpe_unit": str(tr.table["objective_unit"].iloc[0]),
            "rungs": _jsonable(tr.table.to_dict(orient="records")),
            "sinacori": _jsonable(tr.sinacori),
        } for tr in results],
    }


def _facts() -> Phase1Facts:
    """What the report says about the ladders (the constants above)."""
    return Phase1Facts(rungs=RUNGS, start_mts=START_MTS, platform=PLATFORM,
                       ladder_tolerance=LADDER_TOLERANCE, bands=OMFR_BANDS,
                       bands_source=OMFR_BANDS_SOURCE)


def _figures(results: list[TaskResult], out: Path) -> dict[str, Path]:
    """The Phase I figures, drawn by :func:`cuetune.report.phase1.figures`."""
    return report_phase1.figures(results, out, _facts())


def _html(results: list[TaskResult], figs: dict[str, Path], phase2: str | None) -> str:
    """The stand-alone Phase I report (:func:`cuetune.report.phase1.page_html`)."""
    return report_phase1.page_html(results, figs, phase2, _facts())


def section_html(results: list[TaskResult], figs: dict[str, Path]) -> str:
    """The Phase I results as an HTML fragment (figures embedded), for a page or a report:
    :func:`cuetune.report.phase1.section_html` with this module's ladder facts."""
    return report_phase1.section_html(results, figs, _facts())
