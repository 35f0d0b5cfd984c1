"""Run a campaign: plan its cases, skip those already stored, fly and assess the rest.

Entry points:

* :func:`run_campaign` ``(spec, out_dir, ...)``: the whole campaign into a Parquet dataset
  (:mod:`~cuetune.campaign.store`), resumable;
* :func:`fly_cases` ``(cases, ...)``: the records of a list of :class:`FlightCase` s through the
  same engine (cached in ``out_dir`` when given);
* :func:`assess_cases` ``(records, mts_list, platform, ...)``: one row per (record, MTS).

Each takes ``engine=`` (an open :class:`~cuetune.campaign.engine.Engine`, reused across calls)
or ``scheduler=``/``workers=`` (an engine opened and closed for the call: ``None`` a
LocalCluster sized to the cores, ``"serial"`` this process, ``"tcp://HOST:PORT"`` a running
Dask scheduler).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import CuetuneError
from ..fileio import write_text_atomically
from ..mda.base import MotionDrive
from ..mda.registry import load_mts_or_drive
from ..platform import Platform, load_platform
from ..provenance import versions as _versions
from ..records import FlightRecord
from ..tuning import MotionTuningSet, load_mts
from .cases import AssessCase, FlightCase, axes_key, content_hash, flight_cases, mts_hash
from .engine import CONNECT_TIMEOUT_S, Engine
from .execute import Failed, Job, Outcome, Progress, WorkItem, execute
from .spec import CampaignError, CampaignSpec
from .store import Store


# ---- the plan: every case of a campaign, checked before anything runs
@dataclass
class Plan:
    """Every case of a campaign, its MTSs and platform loaded (so a bad name fails first).

    ``rows`` lists ``(group, flight_hash, assess_hash)`` in the campaign's order (a flight
    or assessment shared by two groups is run once and listed in both).
    """

    spec: CampaignSpec
    platform: Platform
    flights: dict[str, FlightCase]
    assessments: dict[str, AssessCase]
    mts: dict[str, MotionTuningSet | MotionDrive]
    rows: list[tuple[str, str, str]]
    flight_groups: dict[str, list[str]]
    #: group → its flight hashes, in order
    group_flights: dict[str, list[str]] = field(default_factory=dict)
    #: group → the start MTS of its ``[group.optimise]``
    optimise_start: dict[str, MotionTuningSet] = field(default_factory=dict)


def plan_campaign(spec: CampaignSpec) -> Plan:
    """Expand the spec into cases; load every MTS and the platform.

    Raises
    ------
    CampaignError
        An MTS or the platform cannot be loaded (group and name said).
    """
    try:
        platform = load_platform(spec.resolve(spec.platform))
    except Exception as exc:  # a CuetuneError, but name the key
        raise CampaignError(f"{spec.source}: platform: {exc}") from None
    flights: dict[str, FlightCase] = {}
    assessments: dict[str, AssessCase] = {}
    mts_by_hash: dict[str, MotionTuningSet | MotionDrive] = {}
    rows: list[tuple[str, str, str]] = []
    flight_groups: dict[str, list[str]] = {}
    group_flights: dict[str, list[str]] = {}
    optimise_start: dict[str, MotionTuningSet] = {}
    for gname, group in zip(spec.group_names(), spec.groups, strict=True):
        if group.optimise is not None:
            try:
                optimise_start[gname] = load_mts(spec.resolve(group.optimise.start))
            except Exception as exc:
                raise CampaignError(f"{spec.source}: group {gname}: optimise.start: {exc}"
                                    ) from None
        mts_list = []
        for ref in group.mts:
            try:
                mts_list.append(load_mts_or_drive(spec.resolve(ref)))
            except Exception as exc:
                raise CampaignError(f"{spec.source}: group {gname}: mts {ref!r}: {exc}") from None
        for m in mts_list:
            mts_by_hash[mts_hash(m)] = m
        group_flights[gname] = []
        for case in flight_cases(group):
            fh = case.hash
            group_flights[gname].append(fh)
            flights.setdefault(fh, case)
            flight_groups.setdefault(fh, [])
            if gname not in flight_groups[fh]:
                flight_groups[fh].append(gname)
            for m in mts_list:
                ac = AssessCase(case, m, platform, axes_key(group.axes))
                assessments.setdefault(ac.hash, ac)
                rows.append((gname, fh, ac.hash))
    return Plan(spec, platform, flights, assessments, mts_by_hash, rows, flight_groups,
                group_flights, optimise_start)


# ---- results
@dataclass
class CampaignResult:
    """What :func:`run_campaign` did and found.

    Attributes
    ----------
    table : DataFrame
        One row per (group, flight, MTS) stored, with a ``group`` column first (see
        :func:`~cuetune.campaign.store.assessment_row` for the others).
    out_dir, manifest_path : where the dataset and its manifest are
    flown, assessed : flights flown and assessments made by this run
    reused_flights, reused_assessments : found in ``out_dir`` and not redone
    failed : flight hash → why the aircraft left its task (stored; not re-flown)
    errors : flight hash → an unexpected error (not stored; a rerun tries again)
    interrupted : the run was stopped (stop event, Ctrl-C, SIGTERM) before the end
    missing : assessment hashes of the plan not in the dataset (their flights failed, errored
        or were not reached)
    """

    table: pd.DataFrame
    out_dir: Path
    manifest_path: Path
    flown: int = 0
    assessed: int = 0
    reused_flights: int = 0
    reused_assessments: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False
    missing: list[str] = field(default_factory=list)
    seconds: float = 0.0
    engine: str = ""
    #: group → its ``[group.optimise]`` outcome: ``mts`` (name), ``hash``, ``file``,
    #: ``reused`` (found in ``out_dir``), ``evaluations``, ``seconds``, ``records``
    optimised: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Every planned assessment is stored (failed flights aside)."""
        return not self.missing and not self.interrupted and not self.errors


def versions() -> dict[str, str]:
    """Versions of what the results depend on (:func:`cuetune.provenance.versions`)."""
    return _versions()


@contextlib.contextmanager
def _engine(engine: Engine | None, scheduler: str | None, workers: int | None,
            timeout_s: float) -> Iterator[Engine]:
    if engine is not None:
        yield engine.start()
        return
    eng = Engine(scheduler, workers, timeout_s=timeout_s)
    try:
        yield eng.start()
    finally:
        eng.close()


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def run_campaign(spec: CampaignSpec, out_dir: str | Path, scheduler: str | None = None,
                 workers: int | None = None, progress: Progress | None = None,
                 stop: threading.Event | None = None, *, engine: Engine | None = None,
                 timeout_s: float = CONNECT_TIMEOUT_S, retries: int = 1) -> CampaignResult:
    """Fly and assess every case of ``spec`` not yet in ``out_dir``.

    Parameters
    ----------
    spec : the campaign (:func:`~cuetune.campaign.spec.load_campaign`)
    out_dir : the dataset's folder (made if missing; its parent must exist)
    scheduler, workers : where to run (see :class:`~cuetune.campaign.engine.Engine`)
    progress : ``progress(done, total)`` as cases finish (flights and assessments)
    stop : set it (Ctrl-C, SIGTERM) to stop: what finished is kept, the rest is cancelled
    engine : an open engine to use instead (not closed)
    timeout_s : how long a scheduler address may take to answer [s]
    retries : reruns of a task that raised (a lost worker's tasks are rerun regardless)

    Returns
    -------
    CampaignResult

    Raises
    ------
    CampaignError, CuetuneError
        A bad MTS or platform, an unusable ``out_dir`` or an unreachable scheduler; then
        nothing is written.
    """
    plan = plan_campaign(spec)
    store = Store(out_dir)
    store.check_writable()
    with _engine(engine, scheduler, workers, timeout_s) as eng:
        described = eng.describe()
        store.create()
        for h, m in plan.mts.items():
            store.save_mts(m, h)
        items = _work_items(plan, store)
        started = _now()
        _write_manifest(plan, store, described, started, None)
        outcome = Outcome()
        optimised: dict[str, dict[str, Any]] = {}

        base = [0]  # cases of the earlier phases, so that the progress only goes up

        def phase_progress(done: int, total: int) -> None:
            if progress is not None:
                progress(base[0] + done, base[0] + total)

        def run_items(work: list[WorkItem]) -> None:
            got = execute(
                eng, work, on_flight=lambda it, rec: _save_flight(store, it, rec),
                on_rows=lambda it, rows: [store.save_assessment(r) for r in rows],
                progress=phase_progress, stop=stop, retries=retries)
            base[0] += sum(it.n_cases for it in work)
            outcome.flown += got.flown
            outcome.assessed += got.assessed
            outcome.failed.update(got.failed)
            outcome.errors.update(got.errors)
            outcome.interrupted |= got.interrupted
            outcome.seconds += got.seconds

        try:
            run_items(items)
            if plan.optimise_start and not outcome.interrupted:
                # phase 2: tune each group's MTS on its flights, then assess it on them
                optimised = _optimise_groups(plan, store, eng, stop, retries, outcome)
                if not outcome.interrupted:
                    run_items(_work_items(plan, store))
        except BaseException:
            outcome.interrupted = True
            _write_manifest(plan, store, described, started, outcome, optimised)
            raise
        manifest = _write_manifest(plan, store, described, started, outcome, optimised)
    return CampaignResult(
        table=campaign_table(plan, store), out_dir=store.root, manifest_path=manifest,
        flown=outcome.flown, assessed=outcome.assessed,
        reused_flights=sum(store.has_flight(h) for h in plan.flights) - outcome.flown,
        reused_assessments=sum(store.has_assessment(h) for h in plan.assessments)
        - outcome.assessed,
        failed={h: store.failure(h) or "" for h in plan.flights if store.failure(h)},
        errors=dict(outcome.errors), interrupted=outcome.interrupted,
        missing=[h for h in plan.assessments if not store.has_assessment(h)],
        seconds=outcome.seconds, engine=described, optimised=optimised)


def _optimise_groups(plan: Plan, store: Store, eng: Engine, stop: threading.Event | None,
                     retries: int, outcome: Outcome) -> dict[str, dict[str, Any]]:
    """Tune each ``[group.optimise]`` on the group's flights (once: the tuned MTS is stored
    under ``optimised/<hash>.toml``, its hash covering the flights, the start MTS, the
    platform, the axes and every option) and add its assessments to the plan."""
    from .cases import platform_hash
    from .execute import optimise_task, run_one

    done: dict[str, dict[str, Any]] = {}
    ph = platform_hash(plan.platform)
    (store.root / "optimised").mkdir(exist_ok=True)
    for gname, group in zip(plan.spec.group_names(), plan.spec.groups, strict=True):
        opt = group.optimise
        if opt is None:
            continue
        start = plan.optimise_start[gname]
        flown = [h for h in plan.group_flights[gname] if store.flight_path(h).is_file()]
        if not flown:
            outcome.errors[f"optimise:{gname}"] = "no flight of the group was flown"
            continue
        name = opt.name or f"{gname}-optimised"
        options = opt.model_dump(exclude={"start", "name"})
        axes = axes_key(group.axes)
        oh = content_hash("optimise", {"flights": flown, "start": mts_hash(start),
                                       "platform": ph, "axes": axes, "options": options,
                                       "name": name})
        path = store.root / "optimised" / f"{oh}.toml"
        info_path = path.with_suffix(".json")
        if path.is_file() and info_path.is_file():
            best = load_mts(path)
            info = {**json.loads(info_path.read_text(encoding="utf-8")), "reused": True}
        else:
            records = [store.load_flight(h) for h in flown]
            try:
                got = run_one(eng, optimise_task, records, start, plan.platform, name, axes,
                              options, stop=stop, retries=retries)
            except CuetuneError as exc:
                outcome.errors[f"optimise:{gname}"] = str(exc)
                continue
            if got is None:
                outcome.interrupted = True
                break
            best, info = got
            write_text_atomically(path, best.to_toml())
            write_text_atomically(info_path, json.dumps(info, indent=1))
            info = {**info, "reused": False}
        done[gname] = {"mts": best.name, "hash": oh, "file": f"optimised/{oh}.toml", **info}
        mh = mts_hash(best)
        plan.mts[mh] = best
        for fh in plan.group_flights[gname]:
            ac = AssessCase(plan.flights[fh], best, plan.platform, axes)
            plan.assessments.setdefault(ac.hash, ac)
            plan.rows.append((gname, fh, ac.hash))
        store.save_mts(best, mh)
    return done


def _save_flight(store: Store, item: WorkItem, result: FlightRecord | Failed) -> None:
    assert item.case is not None
    if isinstance(result, Failed):
        store.save_failure(item.case, result.error)
    else:
        store.save_flight(item.case, result)


def _jobs(cases: Sequence[AssessCase]) -> list[Job]:
    return [Job(c.hash, c.mts, c.mts_hash, c.platform, c.platform_hash, c.axes) for c in cases]


def _work_items(plan: Plan, store: Store) -> list[WorkItem]:
    """One item per flight that must be flown or has assessments missing."""
    todo: dict[str, list[AssessCase]] = {h: [] for h in plan.flights}
    for ah, ac in plan.assessments.items():
        if not store.has_assessment(ah):
            todo[ac.flight.hash].append(ac)
    items = []
    for fh, case in plan.flights.items():
        jobs = _jobs(todo[fh])
        if not store.has_flight(fh):
            items.append(WorkItem(fh, case.inputs, case=case, jobs=jobs))
        elif jobs and store.failure(fh) is None:
            items.append(WorkItem(fh, case.inputs, record=store.load_flight(fh), jobs=jobs))
    return items


def campaign_table(plan: Plan, store: Store) -> pd.DataFrame:
    """The stored rows of the plan, with the group as first column, in the plan's order."""
    stored = store.load_assessments(list(dict.fromkeys(h for _, _, h in plan.rows)))
    if stored.empty:
        return stored
    by_hash = stored.set_index("assess_hash", drop=False)
    keep = [(g, h) for g, _, h in plan.rows if h in by_hash.index]
    table = by_hash.loc[[h for _, h in keep]].reset_index(drop=True)
    table.insert(0, "group", [g for g, _ in keep])
    return table


def _write_manifest(plan: Plan, store: Store, engine: str, started: str,
                    outcome: Outcome | None,
                    optimised: dict[str, dict[str, Any]] | None = None) -> Path:
    flights = []
    for fh, case in plan.flights.items():
        failure = store.failure(fh)
        status = ("failed" if failure is not None else "done" if store.has_flight(fh)
                  else "error" if outcome is not None and fh in outcome.errors else "missing")
        entry: dict[str, Any] = {"hash": fh, "groups": plan.flight_groups[fh],
                                 "label": case.label, "inputs": case.inputs, "status": status}
        if failure is not None:
            entry["error"] = failure
        elif status == "error" and outcome is not None:
            entry["error"] = outcome.errors[fh]
        flights.append(entry)
    assessments = [{"hash": ah, "flight": ac.flight.hash, "mts": ac.mts.name,
                    "mts_hash": ac.mts_hash, "platform_hash": ac.platform_hash,
                    "axes": ac.axes, "status": "done" if store.has_assessment(ah) else "missing"}
                   for ah, ac in plan.assessments.items()]
    manifest = {
        "campaign": plan.spec.name,
        "format": 1,
        "versions": versions(),
        "spec": plan.spec.model_dump(mode="json", by_alias=True),
        "platform": {"name": plan.platform.name,
                     "hash": next(iter(plan.assessments.values())).platform_hash
                     if plan.assessments else None},
        "mts": [{"name": m.name, "hash": h, "file": f"mts/{h}.toml"}
                for h, m in plan.mts.items()],
        "run": {
            "engine": engine, "started": started, "updated": _now(),
            "finished": outcome is not None and not outcome.interrupted,
            "interrupted": outcome is not None and outcome.interrupted,
            "flown": 0 if outcome is None else outcome.flown,
            "assessed": 0 if outcome is None else outcome.assessed,
            "seconds": 0.0 if outcome is None else round(outcome.seconds, 3),
        },
        "counts": {
            "flights": len(flights),
            "flights_done": sum(f["status"] == "done" for f in flights),
            "flights_failed": sum(f["status"] == "failed" for f in flights),
            "assessments": len(assessments),
            "assessments_done": sum(a["status"] == "done" for a in assessments),
        },
        "optimised": optimised or {},
        "flights": flights,
        "assessments": assessments,
    }
    return store.write_manifest(manifest)


# ---- building blocks for other tools (robust tuning's training and validation sets)
def fly_cases(cases: Sequence[FlightCase], *, engine: Engine | None = None,
              scheduler: str | None = None, workers: int | None = None,
              out_dir: str | Path | None = None, progress: Progress | None = None,
              stop: threading.Event | None = None, on_failure: str = "raise",
              timeout_s: float = CONNECT_TIMEOUT_S) -> list[FlightRecord | None]:
    """The records of ``cases``, in order, flown on the engine.

    Parameters
    ----------
    cases : the flights (:meth:`FlightCase.make` or :func:`~cuetune.campaign.cases.
        flight_cases`); a case given twice is flown once
    engine, scheduler, workers : where to fly (see the module docstring)
    out_dir : a campaign folder used as a cache: stored flights are read, new ones written
    progress, stop : as for :func:`run_campaign`; when stopped, the cases not flown are None
    on_failure : ``"raise"`` (a :class:`CampaignError` naming the flights that left their
        task) or ``"skip"`` (None in their place)
    """
    if on_failure not in ("raise", "skip"):
        raise CampaignError(f"on_failure must be 'raise' or 'skip', got {on_failure!r}")
    store = Store(out_dir) if out_dir is not None else None
    unique = {c.hash: c for c in cases}
    got: dict[str, FlightRecord | Failed] = {}
    if store is not None:
        store.check_writable()
        for h in unique:
            failure = store.failure(h)
            if failure is not None:
                got[h] = Failed(failure)
            elif store.has_flight(h):
                got[h] = store.load_flight(h)
    items = [WorkItem(h, c.inputs, case=c) for h, c in unique.items() if h not in got]

    def on_flight(item: WorkItem, rec: FlightRecord | Failed) -> None:
        got[item.flight_hash] = rec
        if store is not None:
            _save_flight(store, item, rec)

    with _engine(engine, scheduler, workers, timeout_s) as eng:
        if store is not None:
            store.create()
        outcome = execute(eng, items, on_flight=on_flight, progress=progress, stop=stop)
    if outcome.errors:
        h, msg = next(iter(outcome.errors.items()))
        raise CampaignError(f"{len(outcome.errors)} flight(s) raised; {unique[h].label}: {msg}")
    failed = [unique[h].label for h, r in got.items() if isinstance(r, Failed)]
    if failed and on_failure == "raise":
        first = next(r for r in got.values() if isinstance(r, Failed))
        raise CampaignError(f"{len(failed)} flight(s) left their task ({', '.join(failed)}); "
                            f"first: {first.error}")
    out: list[FlightRecord | None] = []
    for c in cases:
        r = got.get(c.hash)
        out.append(r if isinstance(r, FlightRecord) else None)
    return out


def record_hash(record: FlightRecord) -> str:
    """The flight hash of a record: its campaign hash if the campaign flew it, else a hash of
    its samples and metadata."""
    meta = record.meta.get("campaign_flight")
    if isinstance(meta, dict) and "hash" in meta:
        return str(meta["hash"])
    return content_hash("record", {"t": record.t, "f_cg": record.f_cg, "omega": record.omega,
                                   "omega_dot": record.omega_dot, "name": record.name,
                                   "pilot_offset_m": record.pilot_offset_m})


def assess_cases(records: Sequence[FlightRecord],
                 mts_list: Sequence[MotionTuningSet | MotionDrive | str | Path],
                 platform: Platform | str | Path = "heliflight-r",
                 axes: str | Sequence[str] | None = None, *, engine: Engine | None = None,
                 scheduler: str | None = None, workers: int | None = None,
                 progress: Progress | None = None, stop: threading.Event | None = None,
                 timeout_s: float = CONNECT_TIMEOUT_S) -> pd.DataFrame:
    """One row per (record, MTS), record-major, with the columns of
    :func:`~cuetune.campaign.store.result_row` (case inputs from the records' campaign
    metadata where they have it)."""
    from .cases import platform_hash

    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    ph = platform_hash(plat)
    loaded = [load_mts_or_drive(m) for m in mts_list]
    ax = axes_key(axes)
    items = []
    order: list[str] = []
    for rec in records:
        fh = record_hash(rec)
        inputs = dict(rec.meta.get("campaign_flight") or {})
        inputs.pop("hash", None)
        jobs = []
        for m in loaded:
            mh = mts_hash(m)
            ah = content_hash("assess", {"flight": fh, "mts": mh, "platform": ph, "axes": ax})
            jobs.append(Job(ah, m, mh, plat, ph, ax))
            order.append(ah)
        items.append(WorkItem(fh, inputs, record=rec, jobs=jobs))
    rows: dict[str, dict[str, Any]] = {}

    def on_rows(_item: WorkItem, got: list[dict[str, Any]]) -> None:
        for r in got:
            rows[r["assess_hash"]] = r

    with _engine(engine, scheduler, workers, timeout_s) as eng:
        outcome = execute(eng, items, on_rows=on_rows, progress=progress, stop=stop)
    if outcome.errors:
        msg = next(iter(outcome.errors.values()))
        raise CampaignError(f"{len(outcome.errors)} assessment task(s) raised: {msg}")
    return pd.DataFrame([rows[h] for h in order if h in rows])
