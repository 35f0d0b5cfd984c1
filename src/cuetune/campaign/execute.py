"""The work loop: fly and assess cases on an :class:`~cuetune.campaign.engine.Engine`.

One *work item* is a flight (to fly, or a record in hand) and the assessments to make on it.
On Dask the flight is one task and its assessments one task depending on it (so the record
stays on the worker that flew it); at most a few items per worker are in flight at once, so a
stop cancels little and memory stays bounded. Results come back to the client, whose callbacks
write them: a killed run loses only the items in flight. Lost workers' tasks are rerun by Dask
(their results were not yet delivered); a task that raises is retried ``retries`` times, then
reported in :attr:`Outcome.errors`.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ScenarioError
from ..mda.base import MotionDrive
from ..platform import Platform
from ..records import FlightRecord
from ..tuning import MotionTuningSet
from .cases import FlightCase
from .engine import Engine

#: ``progress(done, total)``: cases (flights and assessments) finished of those to run
Progress = Callable[[int, int], None]
#: work items in flight per worker
WINDOW_PER_WORKER = 3
#: how often the loop looks at the stop event [s]
POLL_S = 0.2


@dataclass(frozen=True)
class Failed:
    """A flight that left its task (:class:`~cuetune.errors.ScenarioError`): a result, not a
    crash; the same case fails again."""

    error: str


@dataclass(frozen=True)
class Job:
    """One assessment to make on a work item's record."""

    assess_hash: str
    mts: MotionTuningSet | MotionDrive
    mts_hash: str
    platform: Platform
    platform_hash: str
    axes: str | tuple[str, ...] | None


@dataclass
class WorkItem:
    """A flight (``case`` to fly, or ``record`` in hand) and the assessments on it."""

    flight_hash: str
    flight_inputs: dict[str, Any]
    case: FlightCase | None = None
    record: FlightRecord | None = None
    jobs: list[Job] = field(default_factory=list)

    @property
    def n_cases(self) -> int:
        return (1 if self.case is not None else 0) + len(self.jobs)


@dataclass
class Outcome:
    """What one pass of the work loop did."""

    flown: int = 0
    assessed: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False
    seconds: float = 0.0


# ---- the tasks (run in the workers; top-level so that they pickle by reference)
def fly_task(case: FlightCase) -> FlightRecord | Failed:
    """Fly ``case``; a departure from the task is returned as :class:`Failed`."""
    try:
        return case.fly()
    except ScenarioError as exc:
        return Failed(str(exc))


def assess_task(record: FlightRecord | Failed, flight_hash: str,
                flight_inputs: dict[str, Any], jobs: Sequence[Job]) -> list[dict[str, Any]]:
    """The rows (:func:`~cuetune.campaign.store.result_row`) of ``jobs`` on ``record``: an
    MTS assessed by :func:`cuetune.assess.assess`, a drive of another family by
    :func:`cuetune.mda.assess_drive` (the same chain and metrics)."""
    from ..assess import assess, prepare_record
    from ..mda.score import assess_drive
    from .store import result_row

    if isinstance(record, Failed):
        return []
    rows = []
    prepared: dict[str, Any] = {}
    for job in jobs:
        prep = prepared.get(job.platform_hash)
        if prep is None:
            prep = prepared[job.platform_hash] = prepare_record(record, job.platform)
        how = assess if isinstance(job.mts, MotionTuningSet) else assess_drive
        result = how(record, job.mts, job.platform, axes=_axes_arg(job.axes),  # type: ignore
                     signals=False, prepared=prep)
        rows.append(result_row(result, flight_hash, flight_inputs, job.assess_hash,
                               job.mts_hash, job.platform_hash))
    return rows


def optimise_task(records: Sequence[FlightRecord], start: MotionTuningSet, platform: Platform,
                  name: str, axes: str | tuple[str, ...] | None,
                  options: dict[str, Any]) -> tuple[MotionTuningSet, dict[str, Any]]:
    """:func:`cuetune.optimise.optimise` on ``records``: the best MTS (named ``name``) and a
    summary (evaluations, seconds)."""
    from ..optimise import optimise

    res = optimise(records, start=start, platform=platform, axes=_axes_arg(axes), name=name,
                   **options)
    return res.best, {"evaluations": int(res.evaluations), "seconds": float(res.seconds),
                      "records": [r.name for r in records]}


def run_one(engine: Engine, fn: Callable[..., Any], *args: Any,
            stop: threading.Event | None = None, retries: int = 1) -> Any:
    """``fn(*args)`` on the engine (in a worker, or here when serial); None when ``stop`` is
    set first (the task is then cancelled)."""
    if engine.serial:
        return fn(*args)
    from distributed import wait

    client = engine.start().client
    fut = client.submit(fn, *args, pure=False, retries=retries)
    try:
        while True:
            if stop is not None and stop.is_set():
                return None
            try:
                wait([fut], timeout=POLL_S)
            except TimeoutError:
                continue
            return fut.result()
    finally:
        if fut.status not in ("finished", "error"):
            fut.cancel()


def _axes_arg(axes: str | tuple[str, ...] | None) -> str | list[str] | None:
    return list(axes) if isinstance(axes, tuple) else axes


# ---- the loop
def execute(engine: Engine, items: Sequence[WorkItem], *,
            on_flight: Callable[[WorkItem, FlightRecord | Failed], None] | None = None,
            on_rows: Callable[[WorkItem, list[dict[str, Any]]], None] | None = None,
            progress: Progress | None = None, stop: threading.Event | None = None,
            retries: int = 1) -> Outcome:
    """Run every item; call ``on_flight`` with each record flown and ``on_rows`` with each
    item's assessment rows, in the client, as they finish.

    ``stop`` (e.g. set on Ctrl-C) cancels what is in flight and returns with
    :attr:`Outcome.interrupted`; so does a KeyboardInterrupt, which is then re-raised.
    """
    import time

    t0 = time.perf_counter()
    out = Outcome()
    total = sum(it.n_cases for it in items)
    counter = [0]

    def tick(n: int) -> None:
        counter[0] += n
        if progress is not None:
            progress(counter[0], total)

    if progress is not None:
        progress(0, total)
    if engine.serial:
        _serial(items, out, on_flight, on_rows, tick, stop)
    else:
        _dask(engine, items, out, on_flight, on_rows, tick, stop, retries)
    out.seconds = time.perf_counter() - t0
    return out


def _flown(item: WorkItem, result: FlightRecord | Failed, out: Outcome,
           on_flight: Callable[..., None] | None) -> None:
    out.flown += 1
    if isinstance(result, Failed):
        out.failed[item.flight_hash] = result.error
    if on_flight is not None:
        on_flight(item, result)


def _assessed(item: WorkItem, rows: list[dict[str, Any]], out: Outcome,
              on_rows: Callable[..., None] | None) -> None:
    out.assessed += len(rows)
    if on_rows is not None:
        on_rows(item, rows)


def _serial(items: Sequence[WorkItem], out: Outcome, on_flight: Any, on_rows: Any,
            tick: Callable[[int], None], stop: threading.Event | None) -> None:
    for item in items:
        if stop is not None and stop.is_set():
            out.interrupted = True
            return
        record: FlightRecord | Failed | None = item.record
        if item.case is not None:
            record = fly_task(item.case)
            _flown(item, record, out, on_flight)
            tick(1)
        if item.jobs:
            rows = assess_task(record, item.flight_hash, item.flight_inputs, item.jobs)
            _assessed(item, rows, out, on_rows)
            tick(len(item.jobs))


def _dask(engine: Engine, items: Sequence[WorkItem], out: Outcome, on_flight: Any,
          on_rows: Any, tick: Callable[[int], None], stop: threading.Event | None,
          retries: int) -> None:
    from distributed import wait

    client = engine.start().client
    queue = deque(items)
    # future -> (kind, item); an item is in flight until its last future is handled
    pending: dict[Any, tuple[str, WorkItem]] = {}
    open_items: dict[int, int] = {}
    window = max(2, WINDOW_PER_WORKER * max(1, engine.worker_count()))

    def submit(item: WorkItem) -> None:
        futs = 0
        source: Any = item.record
        if item.case is not None:
            source = client.submit(fly_task, item.case, pure=False, retries=retries,
                                   key=f"fly-{item.flight_hash[:16]}-{id(item)}")
            pending[source] = ("fly", item)
            futs += 1
        elif source is not None:
            source = client.scatter(source, hash=False)
        if item.jobs:
            fa = client.submit(assess_task, source, item.flight_hash, item.flight_inputs,
                               item.jobs, pure=False, retries=retries,
                               key=f"assess-{item.flight_hash[:16]}-{id(item)}")
            pending[fa] = ("assess", item)
            futs += 1
        open_items[id(item)] = futs

    def handled(item: WorkItem) -> None:
        open_items[id(item)] -= 1
        if open_items[id(item)] == 0:
            del open_items[id(item)]

    try:
        while queue or pending:
            if stop is not None and stop.is_set():
                out.interrupted = True
                break
            while queue and len(open_items) < window:
                submit(queue.popleft())
            try:
                done, _ = wait(list(pending), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            # flights first, so that a record is written before its assessments
            for fut in sorted(done, key=lambda f: pending[f][0] != "fly"):
                kind, item = pending.pop(fut)
                handled(item)
                if fut.status == "finished":
                    result = fut.result()
                    if kind == "fly":
                        _flown(item, result, out, on_flight)
                        tick(1)
                    else:
                        _assessed(item, result, out, on_rows)
                        tick(len(item.jobs))
                elif fut.status == "error":
                    exc = fut.exception()
                    out.errors.setdefault(item.flight_hash, f"{type(exc).__name__}: {exc}")
                fut.release()
    finally:
        if pending:
            client.cancel(list(pending))
            pending.clear()
