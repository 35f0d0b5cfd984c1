"""The main job on the embedded default (``make demo``): the seed paper's Phase II, validated.

1. Fly JSBSim's AH-1S deck-landing task (MTE 1-3) on the campaign engine (a Dask
   ``LocalCluster`` sized to the cores, :mod:`cuetune.campaign`): a **training** set
   (:data:`TRAIN_WINDS_KT` × :data:`TRAIN_SEEDS` seeds) and a **validation** set of other seeds
   (:data:`VALIDATION_WINDS_KT` × :data:`VALIDATION_SEEDS` seeds, seeds from
   :data:`VALIDATION_SEED_OFFSET`, so no validation flight is a training flight), cached in
   ``campaign/`` so that a rerun flies nothing again.
2. Derive a ladder of four Motion Tuning Sets from ``heliflight-r-baseline`` to the optimum on
   the training flights: mean VMPE over them, every limit at most 95 % used on every one of them
   (the worst case, :func:`cuetune.optimise.limit_statistic`): benign, intermediate,
   responsive, optimised.
3. Calibrate every rung on a third set of flights, the **calibration** set
   (:data:`CALIBRATION_WINDS_KT` × :data:`CALIBRATION_SEEDS` seeds from
   :data:`CALIBRATION_SEED_OFFSET`), which the optimiser never saw: its gains are scaled until
   each calibration flight keeps 95 % of every limit (:mod:`cuetune.calibration`), so that a new
   flight goes beyond with probability at most ``1/(M + 1)``.
4. Score every rung on every validation flight (:mod:`cuetune.validation`): VMPE mean and
   spread, the share of flights inside every limit, the worst stroke and envelope use.
5. Write the study of one validation flight per training wind (figures, metrics, signals) and
   append the validation section: the per-condition table and the fidelity envelope
   (:mod:`cuetune.report.validation`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .calibration import Calibration, calibrate, prepare_calibration
from .errors import CuetuneError
from .mda.score import drive_flight_table
from .optimise import OptimiseResult, ladder, optimise
from .provenance import versions
from .records import FlightRecord
from .report.folder import write_study
from .study import StudyResult, run_study
from .validation import Validation, exceedance_probability, flight_table, summarise

TRAIN_WINDS_KT = (25.0, 35.0, 45.0)
#: training seeds per wind (seeds ``seed + 0 .. seed + TRAIN_SEEDS - 1``): 21 flights (an MTS
#: chosen without them would be exceeded by a new flight with probability 1/22 < 5 %; a tuned
#: one fits them, which the validation flights measure)
TRAIN_SEEDS = 7
VALIDATION_WINDS_KT = (25.0, 30.0, 35.0, 40.0, 45.0)
#: validation seeds per wind (seeds ``seed + VALIDATION_SEED_OFFSET + 0 ..``): 20 flights
VALIDATION_SEEDS = 4
VALIDATION_SEED_OFFSET = 1000
#: the calibration flights cover the validation set's conditions (exchangeable with them):
#: 4 seeds per wind, 20 flights, so a new flight goes beyond 95 % of a limit with probability
#: at most 1/21 = 4.8 %
CALIBRATION_WINDS_KT = VALIDATION_WINDS_KT
CALIBRATION_SEEDS = 4
CALIBRATION_SEED_OFFSET = 500
#: the optimiser's budget (MTS evaluations, each on every training flight)
DEMO_BUDGET = 4000
#: motion drive presets beyond the CWA, tuned outside the demo on its training flights (each
#: preset's description names the command) and assessed here on the validation flights only
DEMO_DRIVES = ("heliflight-r-mpc-tuned", "heliflight-r-optimal-tuned")
#: what the demo's report says about its records
DEMO_NOTE = ("The records are pilot-model runs (JSBSim's AH-1S flown by cuetune's pilot model): "
             "the ladder is tuned on the training flights and judged here on validation flights "
             "of other seeds that the optimiser never saw, one per training wind in the figures "
             "below and all of them in the validation section at the end. Each run is replayed "
             "through every MTS, so the trajectory and control-activity figures describe the "
             "task as flown by the model, not a flight trial with each MTS (see docs/trial.md).")

Say = Callable[[str], None]
FlyProgress = Callable[[int, int], None]


@dataclass
class DemoResult:
    """What the demo made: flights, the ladder, its validation, the study and the report."""

    training: list[FlightRecord]
    validation_records: list[FlightRecord]
    record_paths: list[Path]
    mts_paths: list[Path]
    ladder_table: pd.DataFrame
    optimisation: OptimiseResult | None
    validation: Validation
    conditions: pd.DataFrame
    study: StudyResult
    report: Path
    skipped: list[str]
    #: the calibration flights and each rung's calibration on them (in the ladder's order)
    calibration_records: list[FlightRecord] = field(default_factory=list)
    calibrations: list[Calibration] = field(default_factory=list)

    def headline(self) -> pd.DataFrame:
        """Validation VMPE [%] per MTS (rows) and wind (columns), with mean, spread, training
        mean and flights inside every limit (``"20/20"``)."""
        from .report.validation import condition_table

        vf = self.validation.validation_flights
        cond = condition_table(vf, self.conditions)
        tab = cond.pivot(index="mts", columns="wind_kt", values="vmpe_mean")
        order = list(self.validation.validation["mts"])
        tab = tab.loc[order]
        tab.columns = [f"{w:g} kt" for w in tab.columns]
        s = self.validation.validation.set_index("mts").loc[order]
        t = self.validation.training.set_index("mts").reindex(order)  # a preset: none
        tab["mean"] = s["vmpe_mean"]
        tab["± std"] = s["vmpe_std"]
        tab["training mean"] = t["vmpe_mean"]
        tab["inside limits"] = [f"{int(a)}/{int(b)}" for a, b in zip(s["inside_count"],
                                                                     s["flights"], strict=True)]
        return tab

    def correlation(self) -> pd.DataFrame:
        """Validation mean correlation per MTS and wind."""
        from .report.validation import condition_table

        cond = condition_table(self.validation.validation_flights, self.conditions)
        tab = cond.pivot(index="mts", columns="wind_kt", values="correlation_mean")
        tab = tab.loc[list(self.validation.validation["mts"])]
        tab.columns = [f"{w:g} kt" for w in tab.columns]
        tab["mean"] = self.validation.validation.set_index("mts").loc[
            tab.index, "correlation_mean"]
        return tab


def demo_cases(seed: int = 0, train_seeds: int = TRAIN_SEEDS,
               validation_seeds: int = VALIDATION_SEEDS,
               calibration_seeds: int = CALIBRATION_SEEDS) -> tuple[list, list, list]:
    """The demo's training, calibration and validation flights as campaign cases (disjoint
    seeds: training from ``seed``, calibration from ``seed + CALIBRATION_SEED_OFFSET``,
    validation from ``seed + VALIDATION_SEED_OFFSET``)."""
    from .campaign import FlightCase

    if not 1 <= train_seeds <= CALIBRATION_SEED_OFFSET:
        raise CuetuneError(f"training seeds per wind must be 1-{CALIBRATION_SEED_OFFSET}")
    if not 1 <= calibration_seeds <= VALIDATION_SEED_OFFSET - CALIBRATION_SEED_OFFSET:
        raise CuetuneError("calibration seeds per wind must be 1-"
                           f"{VALIDATION_SEED_OFFSET - CALIBRATION_SEED_OFFSET}")
    if validation_seeds < 1:
        raise CuetuneError("validation seeds per wind must be at least 1")
    train = [FlightCase.make("deck-landing", seed=seed + s, wind_kt=w)
             for w in TRAIN_WINDS_KT for s in range(train_seeds)]
    cal = [FlightCase.make("deck-landing", seed=seed + CALIBRATION_SEED_OFFSET + s, wind_kt=w)
           for w in CALIBRATION_WINDS_KT for s in range(calibration_seeds)]
    val = [FlightCase.make("deck-landing", seed=seed + VALIDATION_SEED_OFFSET + s, wind_kt=w)
           for w in VALIDATION_WINDS_KT for s in range(validation_seeds)]
    return train, cal, val


def _save_copies(records: list[FlightRecord], folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    return [r.save(folder / f"{r.name}.parquet") for r in records]


def _condition(rec: FlightRecord) -> dict[str, object]:
    """A deck landing's wind and azimuth, from its metadata (else from its name)."""
    meta = rec.meta or {}
    wind = meta.get("wind_kt")
    if wind is None:
        m = re.search(r"(\d+(?:\.\d+)?)kt", rec.name)
        wind = float(m.group(1)) if m else float("nan")
    return {"record": rec.name, "wind_kt": float(wind),
            "azimuth_deg": float(meta.get("wind_from_deg", 0.0) or 0.0)}


def _fly(cases: list, out: Path, workers: int | None, scheduler: str | None,
         fly_progress: FlyProgress | None) -> list[FlightRecord | None]:
    from .campaign import fly_cases

    return fly_cases(cases, out_dir=out / "campaign", workers=workers, scheduler=scheduler,
                     progress=fly_progress, on_failure="skip")


def run_demo(out_dir: str | Path = "demo-out", seed: int = 0, budget: int = DEMO_BUDGET,
             say: Say | None = None,
             progress: Callable[[int, int, float, bool], None] | None = None,
             workers: int | None = None, scheduler: str | None = None,
             train_seeds: int = TRAIN_SEEDS, validation_seeds: int = VALIDATION_SEEDS,
             fly_progress: FlyProgress | None = None,
             calibration_seeds: int = CALIBRATION_SEEDS,
             drives: tuple[str, ...] = DEMO_DRIVES) -> DemoResult:
    """Run the demo into ``out_dir`` (campaign/, records/, mts/, report/); returns what it made.

    ``workers``/``scheduler`` choose where the flights are flown (a ``LocalCluster`` sized to
    the cores by default, see :class:`cuetune.campaign.Engine`). ``drives``: family presets
    (:data:`DEMO_DRIVES`) scored on the validation flights beside the ladder (no training or
    calibration numbers: they were tuned outside the demo).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise CuetuneError(f"{out}: exists and is not a folder")
    if not isinstance(budget, int) or budget < 1:
        raise CuetuneError(f"budget must be a positive number of evaluations, got {budget!r}")
    (out / "mts").mkdir(parents=True, exist_ok=True)
    say = say or (lambda _m: None)
    train_cases, cal_cases, val_cases = demo_cases(seed, train_seeds, validation_seeds,
                                                   calibration_seeds)
    cases = train_cases + cal_cases + val_cases
    say(f"flying {len(train_cases)} training, {len(cal_cases)} calibration and "
        f"{len(val_cases)} validation deck landings (JSBSim AH-1S, winds "
        f"{', '.join(f'{w:g}' for w in VALIDATION_WINDS_KT)} kt; cached in "
        f"{out / 'campaign'})")
    flown = _fly(cases, out, workers, scheduler, fly_progress)
    skipped = [f"{c.inputs}" for c, r in zip(cases, flown, strict=True) if r is None]
    n_t, n_c = len(train_cases), len(cal_cases)
    train = [r for r in flown[:n_t] if r is not None]
    cal = [r for r in flown[n_t:n_t + n_c] if r is not None]
    val = [r for r in flown[n_t + n_c:] if r is not None]
    if len(train) < 2 or not cal or not val:
        raise CuetuneError(f"too few flights stayed in their task ({len(train)} training, "
                           f"{len(cal)} calibration, {len(val)} validation)")
    paths = (_save_copies(train, out / "records" / "train")
             + _save_copies(cal, out / "records" / "calibration")
             + _save_copies(val, out / "records" / "validation"))
    say(f"deriving the ladder benign -> optimised on the {len(train)} training flights (mean "
        f"VMPE; every limit within 95 % on every one of them)")
    opt = optimise(train, "heliflight-r-baseline", "heliflight-r", budget=budget, seed=seed,
                   progress=progress, name="optimum")
    # kept before the ladder is built: an optimisation is the slow part, never lost
    opt.best.save(out / "mts" / "optimum.toml")
    tuned, table, _ = ladder(train, "heliflight-r-baseline", "heliflight-r", rungs=4,
                             optimum=opt.best)
    say(f"calibrating every rung on the {len(cal)} calibration flights (its gains scaled until "
        f"each keeps 95 % of every limit)")
    prepared = prepare_calibration(cal, "heliflight-r")
    calibrations = [calibrate(m, prepared) for m in tuned]
    sets = [c.mts for c in calibrations]
    mts_paths = [m.save(out / "mts" / f"{m.name}.toml") for m in sets]
    say(f"scoring every MTS on the {len(val)} validation flights")
    tf = flight_table(sets, train, "heliflight-r")
    vf = flight_table(sets, val, "heliflight-r")
    if drives:
        say(f"scoring the presets {', '.join(drives)} on the {len(val)} validation flights "
            "(tuned outside the demo, not calibrated: the MPC keeps its limits by its margin)")
        vf = pd.concat([vf, drive_flight_table(drives, val, "heliflight-r",
                                               workers=_drive_workers(workers))],
                       ignore_index=True)
    validation = Validation(training=summarise(tf), validation=summarise(vf),
                            training_flights=tf, validation_flights=vf)
    as_tuned = summarise(flight_table(tuned, val, "heliflight-r"))
    conditions = pd.DataFrame([_condition(r) for r in val])
    shown = [next(r for r in val if _condition(r)["wind_kt"] == w) for w in TRAIN_WINDS_KT
             if any(_condition(r)["wind_kt"] == w for r in val)]
    say("assessing every MTS on one validation flight per training wind, writing the report")
    study = run_study(shown, sets, "heliflight-r",
                      record_labels=[f"{_condition(r)['wind_kt']:g} kt (validation, "
                                     f"s{r.meta.get('seed', '?')})" for r in shown],
                      mts_labels=[m.name for m in sets],
                      name="AH-1S deck landing (JSBSim), Heliflight-R: Phase II ladder, "
                           "validated on held-out flights",
                      record_sources=[out / "records" / "validation" / f"{r.name}.parquet"
                                      for r in shown],
                      mts_sources=[str(p) for p in mts_paths], description=DEMO_NOTE)
    report = write_study(study, out / "report", command_line="cuetune demo")
    _append_validation(report, validation, conditions, len(train), skipped,
                       opt.bounds_table() if opt is not None else None,
                       calibration_frame(calibrations, as_tuned, validation.validation))
    return DemoResult(training=train, validation_records=val, record_paths=paths,
                      mts_paths=mts_paths, ladder_table=table, optimisation=opt,
                      validation=validation, conditions=conditions, study=study, report=report,
                      skipped=skipped, calibration_records=cal, calibrations=calibrations)


def _drive_workers(workers: int | None) -> int:
    """Processes for the drives' validation runs: the flights' workers, else the cores."""
    import os

    return max(1, workers or len(os.sched_getaffinity(0)))


def calibration_frame(calibrations: list[Calibration], as_tuned: pd.DataFrame,
                      calibrated: pd.DataFrame) -> pd.DataFrame:
    """Per rung: its gain scale, the calibration flights' worst limit use and the validation
    numbers as tuned and as calibrated (:func:`cuetune.validation.summarise` frames)."""
    t, c = as_tuned.set_index("mts"), calibrated.set_index("mts")
    rows = []
    for cal in calibrations:
        name = cal.mts.name
        rows.append({"mts": name, "gain_scale": cal.gain_scale,
                     "calibration_flights": len(cal.flights),
                     "calibration_worst_use_tuned_percent": 100 * float(cal.use_tuned.max()),
                     "calibration_worst_use_percent": 100 * float(cal.use.max()),
                     "exceedance_bound": cal.exceedance_bound,
                     "validation_vmpe_tuned": float(t.loc[name, "vmpe_mean"]),
                     "validation_vmpe": float(c.loc[name, "vmpe_mean"]),
                     "validation_inside_tuned": int(t.loc[name, "inside_count"]),
                     "validation_inside": int(c.loc[name, "inside_count"]),
                     "validation_flights": int(c.loc[name, "flights"])})
    return pd.DataFrame(rows)


def _append_validation(report: Path, val: Validation, conditions: pd.DataFrame,
                       n_train: int, skipped: list[str],
                       bounds: pd.DataFrame | None = None,
                       calibration: pd.DataFrame | None = None) -> None:
    """The validation section of the report, and its numbers beside it (CSV, JSON)."""
    from .fileio import save_frame, write_text_atomically
    from .report.figures import save_figure
    from .report.html import _figure_html, append_section
    from .report.validation import (
        bounds_html,
        calibration_html,
        condition_table,
        fidelity_envelope_figure,
        validation_html,
    )

    folder = report.parent
    cond = condition_table(val.validation_flights, conditions)
    fig = fidelity_envelope_figure(cond, list(val.validation["mts"]))
    save_figure(fig, folder / "figures" / fig.key)
    note = (f"Tuned on {n_train} training flights (mean VMPE, every limit at most 95 % used on "
            f"each). For an MTS chosen without them a new flight of the task would exceed the "
            f"worst training use with probability 1/(N+1) = "
            f"{exceedance_probability(n_train):.3f}, but the optimiser chose this one with them, "
            f"so each rung is then calibrated on flights it never saw (below), and only "
            f"flights neither step saw tell: the validation flights are other seeds, at the "
            f"training winds and between them.")
    if skipped:
        note += f" {len(skipped)} flight(s) left their task in JSBSim and are not used."
    fragment = validation_html(val.validation, val.training, cond, _figure_html(fig), note)
    if calibration is not None:
        fragment += calibration_html(calibration)
    if bounds is not None:
        fragment += bounds_html(bounds)
    append_section(report, fragment, "validation", "Validation on held-out flights")
    save_frame(val.validation_flights, folder / "validation_flights.csv")
    save_frame(cond, folder / "validation_conditions.csv")
    payload = {"mts": val.to_dict(),
               "calibration": None if calibration is None
               else calibration.to_dict(orient="records"),
               "versions": versions()}
    write_text_atomically(folder / "validation.json",
                          json.dumps(payload, indent=2, default=float) + "\n")
