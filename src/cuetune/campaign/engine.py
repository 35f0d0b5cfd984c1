"""Where campaign cases run: this process, a Dask ``LocalCluster``, or a running Dask cluster.

:class:`Engine` is a context manager::

    with Engine() as eng:                       # LocalCluster, one process per core
        ...
    with Engine("tcp://10.0.0.5:8786") as eng:  # a running scheduler (dask-jobqueue, k8s, SSH)
    with Engine("serial") as eng:               # no Dask: in this process, one case at a time

The workers of a running cluster must have the same cuetune installed (its version is in every
case hash, so a mismatch shows as an error, not as mixed results). Results come back to the
client, which writes every part file: the workers need not share the client's disk.

Each worker process loads the compiled kernel from numba's cache on start
(:class:`WarmUp`), so that the first assessment does not pay for it inside the progress bar.
"""

from __future__ import annotations

import logging
import os
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import CuetuneError

#: how long to wait for a running scheduler to answer [s]
CONNECT_TIMEOUT_S = 10.0

#: Dask settings of the LocalCluster (its scheduler and nannies run in this process, its
#: workers get them from their nanny), none of which changes a result. Dask's defaults wake
#: every server up 50 times a second (``tick``), read its memory 10 times (``memory``) and the
#: system's counters twice (``system-monitor``), and sample each worker's stacks every 10 ms
#: (``profile``, in the worker's event loop, taking the GIL from the flight 100 times a second):
#: on this machine, with nothing to do, 3.4 % of a core in the client and 2.0 % in each worker
#: (3.5 % with the profiler), 0.9 % and 0.35 % with these (``benchmarks/bench_campaign.py``,
#: docs/campaign.md). A blocked event loop is then noticed within a second, not 20 ms, and a
#: worker's memory is checked every second. ``MALLOC_TRIM_THRESHOLD_``, which Dask sets to
#: 64 kB before it spawns a worker, is left unset, as in any other process: with it, glibc
#: hands freed memory back at once, and a hover took about 3,000 page faults instead of 900.
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}


def warm_up() -> float:
    """Load the kernel (numba's on-disk cache, compiling only if it is missing), JSBSim's
    Python module and the scenarios' modules in this process; returns the seconds it took."""
    import time

    t0 = time.perf_counter()
    import jsbsim  # noqa: F401
    import numpy as np

    from .. import kernel as K
    from .. import scenarios  # noqa: F401 - the flights' modules (imported, not run)
    from ..assess import prepare_record
    from ..platform import load_platform
    from ..records import FlightRecord
    from ..tuning import load_mts

    # the compiled loops themselves (a record at rest has no VMPE to assess, and needs none)
    n = 200
    rec = FlightRecord(t=np.arange(n) * 0.01, f_cg=np.tile([0.0, 0.0, -9.80665], (n, 1)),
                       omega=np.zeros((n, 3)), omega_dot=np.zeros((n, 3)), name="warm-up")
    prep = prepare_record(rec, load_platform("heliflight-r"))
    params = load_mts("heliflight-r-baseline").to_params()
    K.evaluate_batch(params[None, :], prep)
    K.run(params, prep)
    return time.perf_counter() - t0


class WarmUp(WorkerPlugin):
    """A Dask worker plugin that runs :func:`warm_up` in every worker as it starts (also in
    the workers a nanny restarts after a crash)."""

    name = "cuetune-warm-up"

    def setup(self, worker: Any) -> None:
        worker.cuetune_warm_up_s = warm_up()


class IgnoreSigint(WorkerPlugin):
    """Local workers ignore SIGINT: a Ctrl-C in the terminal reaches the whole process group,
    and it is the client's to handle (stop, keep what finished); a worker would otherwise die
    with a KeyboardInterrupt in the middle of a case. Not used for a running cluster's
    workers, whose Ctrl-C is their owner's."""

    name = "cuetune-ignore-sigint"

    def setup(self, worker: Any) -> None:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


class Engine:
    """A place to run cases: ``"serial"``, a ``LocalCluster`` (None) or a scheduler address.

    Parameters
    ----------
    scheduler : None (a ``LocalCluster`` of ``workers`` processes, one thread each),
        ``"serial"`` (this process, no Dask) or a Dask scheduler address (``tcp://host:8786``)
    workers : number of worker processes of the LocalCluster (default: the machine's cores);
        not used with a scheduler address
    timeout_s : how long to wait for a scheduler address to answer [s]
    warm : warm every worker up (:class:`WarmUp`) before the first case

    Raises
    ------
    CuetuneError
        ``workers`` < 1, or the scheduler cannot be reached within ``timeout_s``.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 timeout_s: float = CONNECT_TIMEOUT_S, warm: bool = True) -> None:
        if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                    or workers < 1):
            raise CuetuneError(f"--workers must be a whole number >= 1, got {workers!r}")
        if scheduler is not None and workers is not None and scheduler != "serial":
            raise CuetuneError("--workers sizes a local cluster; a running scheduler "
                               f"({scheduler}) has its own workers")
        self.scheduler = scheduler
        self.n_workers = workers
        self.timeout_s = float(timeout_s)
        self.warm = warm
        self.client: Any = None
        self.cluster: Any = None

    # ---- lifecycle
    def __enter__(self) -> Engine:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def serial(self) -> bool:
        return self.scheduler == "serial"

    def start(self) -> Engine:
        """Start the LocalCluster or connect to the scheduler (idempotent)."""
        if self.serial or self.client is not None:
            if self.serial and self.warm:
                warm_up()
            return self
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            import dask

            n = int(self.n_workers or os.cpu_count() or 1)
            # the scheduler and the nannies read it when they are made, and the nannies pass
            # it on to the workers (also to those they restart); a running cluster keeps its
            # owner's settings
            with dask.config.set(LOCAL_CLUSTER_CONFIG):
                self.cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=":0",  # a free port: no clash with a running cluster
                    silence_logs=logging.ERROR,
                    # one numba thread and one kernel thread (cuetune.kernel.THREADS) per
                    # worker: the workers are the parallelism (an optimisation group's batches
                    # would otherwise run two kernel threads in each of the workers)
                    env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                         "CUETUNE_THREADS": "1"})
            self.client = Client(self.cluster, timeout=self.timeout_s)
        else:
            address = str(self.scheduler)
            if "://" not in address:
                raise CuetuneError(f"--scheduler {address!r}: give an address like "
                                   "tcp://HOST:8786")
            try:
                self.client = Client(address, timeout=self.timeout_s)
            except (OSError, TimeoutError) as exc:
                raise CuetuneError(
                    f"--scheduler {address}: no Dask scheduler answered within "
                    f"{self.timeout_s:g} s ({type(exc).__name__}); start one with `dask "
                    "scheduler` and `dask worker ADDRESS`, or leave --scheduler out for a "
                    "local cluster") from None
        if self.cluster is not None:
            self.client.register_plugin(IgnoreSigint())
        if self.warm:
            self.client.register_plugin(WarmUp())
        return self

    def close(self) -> None:
        """Close the client (and the LocalCluster it started); safe to call twice."""
        client, cluster = self.client, self.cluster
        self.client = self.cluster = None
        if client is not None:
            try:
                client.close(timeout=self.timeout_s)
            except Exception:  # noqa: BLE001 - closing after a lost scheduler must not mask
                pass
        if cluster is not None:
            try:
                cluster.close(timeout=self.timeout_s)
            except Exception:  # noqa: BLE001
                pass

    # ---- what it is
    def worker_count(self) -> int:
        """Workers now connected (1 for serial)."""
        if self.serial:
            return 1
        self.start()
        return len(self.client.scheduler_info(n_workers=-1)["workers"])

    def worker_pids(self) -> list[int]:
        """Process ids of the workers (for tests that kill one)."""
        if self.serial:
            return [os.getpid()]
        return [int(p) for p in self.client.run(os.getpid).values()]

    def describe(self) -> str:
        """``serial``, ``LocalCluster of 2 workers`` or ``tcp://... (4 workers)``."""
        if self.serial:
            return "serial (this process)"
        n = self.worker_count()
        if self.scheduler is None:
            return f"LocalCluster of {n} worker process{'es' if n != 1 else ''}"
        return f"{self.scheduler} ({n} worker{'s' if n != 1 else ''})"
