"""Run a sweep: compute what the store lacks (in-process or on Dask), then write the table.

On Dask the scenarios run in batches, one task each (:mod:`.batches`; ``client.map``: a
``submit`` per batch, with ``retries``; results taken with ``as_completed``). The client
writes each scenario's result to the store as soon as its batch returns, so the workers need
no shared file system and a run killed at any point keeps every result that reached the
client. A worker that dies mid-task has its tasks rescheduled by the scheduler (a batch that
kills ``distributed.scheduler.allowed-failures`` workers is run again one scenario per task,
and a single-scenario task that does is given up and reported as lost); a scenario that
fails by itself (diverges, bad parameter) is stored with its error like any other result.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa

import fuzzy_hdc_ros
from fuzzy_hdc_ros.errors import FuzzyHdcError
from fuzzy_hdc_ros.offline.sweep import batches
from fuzzy_hdc_ros.offline.sweep import table as tables
from fuzzy_hdc_ros.offline.sweep.bands import FORMATS, bands_path, check_writable, write_bands
from fuzzy_hdc_ros.offline.sweep.batches import Task, one_line
from fuzzy_hdc_ros.offline.sweep.keys import normalize
from fuzzy_hdc_ros.offline.sweep.scenario import VersionMismatch, run, run_task
from fuzzy_hdc_ros.offline.sweep.spec import Sweep
from fuzzy_hdc_ros.offline.sweep.store import Store, scenario_key

#: seconds: connecting to a scheduler, waiting for workers to come up
CONNECT_TIMEOUT = 60.0
#: seconds without any scenario finishing before the rest are given up (reported as lost)
DEFAULT_STALL_TIMEOUT = 3600.0
DEFAULT_RETRIES = 2
#: Dask settings of the local cluster (its scheduler, nannies and workers, also restarted
#: ones): no statistical profiler on the workers, slower event-loop ticks and system
#: monitor. They feed the dashboard (off here) and its diagnostics, and take CPU from the
#: scenarios
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


class SweepError(FuzzyHdcError):
    """The sweep could not run (no cluster, a worker with another version, ...)."""


@dataclass
class SweepResult:
    """What a run did: the table, the keys it computed, found in the store, or lost."""

    table: pa.Table
    computed: list[str] = field(default_factory=list)
    cached: list[str] = field(default_factory=list)
    lost: dict[str, str] = field(default_factory=dict)
    paths: dict[str, Path] = field(default_factory=dict)
    store: Store | None = None

    def counts(self) -> dict[str, int]:
        status = self.table.column("status").to_pylist()
        return {s: status.count(s) for s in dict.fromkeys(status)}


def default_workers() -> int:
    """One worker process per core this process may use."""
    from fuzzy_hdc_ros.host import usable_cores

    return usable_cores()


def _worker_setup_plugin(version: str, models: list[str], numba_cache_dir: str | None):
    """A WorkerPlugin (created here so that ``distributed`` is imported only when used)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class SweepWorkerSetup(WorkerPlugin):
        """On every worker, also those that join or restart later: check the package
        version, point numba's cache at ``numba_cache_dir`` (when given and the worker's
        environment has none) and load the compiled kernels of the sweep's models."""

        name = "fuzzy-hdc-sweep"
        idempotent = False

        async def setup(self, worker) -> None:
            if numba_cache_dir and "NUMBA_CACHE_DIR" not in os.environ:
                os.environ["NUMBA_CACHE_DIR"] = numba_cache_dir
            if fuzzy_hdc_ros.__version__ != version:
                raise VersionMismatch(
                    f"worker {worker.address} has fuzzy_hdc_ros {fuzzy_hdc_ros.__version__}, "
                    f"the client {version}"
                )
            # in a thread: compiling into an empty cache takes a while, and the worker's
            # event loop keeps answering the scheduler meanwhile
            await asyncio.get_running_loop().run_in_executor(None, self.warm_up)

        @staticmethod
        def warm_up() -> None:
            for model in models:
                warm = normalize({"model": model, "K": 3, "t_end": 0.0})
                run(warm | {"t_end": 10 * warm["dt"]})

    return SweepWorkerSetup()


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None,
    workers: int | None = None,
    numba_cache_dir: str | None = None,
    models: list[str] | None = None,
    local_config: Mapping[str, Any] | None = None,
) -> Iterator[Any]:
    """A ``distributed.Client``: on the cluster at ``scheduler`` (tcp://HOST:PORT), or on a
    new LocalCluster on loopback with ``workers`` processes of one thread each and the Dask
    settings ``local_config`` (default :data:`LOCAL_CLUSTER_CONFIG`; set in this process
    too, until the cluster is closed)."""
    import dask
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        try:
            if scheduler:
                client = stack.enter_context(Client(scheduler, timeout=CONNECT_TIMEOUT))
                client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
            else:
                n = workers or default_workers()
                env = {"NUMBA_CACHE_DIR": numba_cache_dir} if numba_cache_dir else {}
                config = LOCAL_CLUSTER_CONFIG if local_config is None else local_config
                # for as long as the cluster runs: a nanny restarts its worker with the
                # settings of this process at that moment
                stack.enter_context(dask.config.set(config))
                cluster = stack.enter_context(
                    LocalCluster(
                        n_workers=n,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,
                        # the scheduler's HTTP routes (health, metrics) listen even without
                        # the dashboard: on a free port, not on the dashboard's 8787
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                        silence_logs=logging.CRITICAL,
                        env=env,
                    )
                )
                client = stack.enter_context(Client(cluster, timeout=CONNECT_TIMEOUT))
                client.wait_for_workers(n, timeout=CONNECT_TIMEOUT)
            client.register_plugin(
                _worker_setup_plugin(fuzzy_hdc_ros.__version__, models or [], numba_cache_dir)
            )
        except (OSError, TimeoutError, RuntimeError) as exc:  # RuntimeError: no worker started
            where = scheduler or "a local cluster"
            raise SweepError(f"cannot start the sweep on {where}: {one_line(exc)}") from None
        except VersionMismatch as exc:
            raise SweepError(one_line(exc)) from None
        yield client


def _run_sequential(todo, task, version, on_result) -> None:
    for key, (scenario, bands) in todo.items():
        on_result(key, task(scenario, bands, version), None)


def _run_dask(todo, task, version, on_result, client, retries, stall_timeout, max_batch) -> None:
    """The scenarios in batches (:mod:`.batches`), one task each; every scenario's result
    handed to ``on_result`` as soon as its batch returns.

    A scenario whose task raised inside a larger batch, and every scenario of a larger batch
    that failed as a whole (its worker kept dying), runs again as a task of its own; a
    single-scenario task that fails is lost.
    """
    from distributed import as_completed

    slots = max(1, sum(client.nthreads().values()))
    batch = functools.partial(batches.run_batch, task)
    futures: dict[Any, list[str]] = {}
    lock = threading.Lock()
    pending: set[Any] = set()

    def submit(groups: list[list[str]], tries: int) -> list[Any]:
        submitted = client.map(
            batch,
            [[todo[k] for k in group] for group in groups],
            [version] * len(groups),
            key=[_task_key(group) for group in groups],
            pure=False,
            retries=tries,
        )  # client.submit for each batch, in one message
        futures.update(zip(submitted, groups, strict=True))
        with lock:
            pending.update(submitted)
        return submitted

    keys = list(todo)
    sizes = batches.batch_sizes(len(keys), slots, max_batch)
    first = submit(batches.split(keys, sizes), retries)
    last = [time.monotonic()]
    stop = threading.Event()
    stalled = threading.Event()

    def watchdog() -> None:
        while not stop.wait(1.0):
            if time.monotonic() - last[0] > stall_timeout:
                stalled.set()
                with lock:
                    rest = list(pending)
                client.cancel(rest)
                return

    watcher = threading.Thread(target=watchdog, name="sweep-stall-watchdog", daemon=True)
    watcher.start()
    try:
        # results are gathered by the client's event loop as tasks finish (with_results)
        done = as_completed(first, with_results=True, raise_errors=False)
        for fut, result in done:
            group = futures.pop(fut)
            with lock:
                pending.discard(fut)
            last[0] = time.monotonic()
            again: list[str] = []
            if fut.status == "finished":
                for key, (value, why) in zip(group, result, strict=True):
                    if why is not None and retries > 0 and not stalled.is_set():
                        again.append(key)  # its first try was in the batch
                    else:
                        on_result(key, value, why)
                tries = retries - 1
            elif len(group) > 1 and fut.status == "error" and not stalled.is_set():
                again, tries = group, retries  # e.g. KilledWorker: one of them may be why
            else:  # KilledWorker, cancelled, a worker's own error: nothing to store
                why = one_line(fut.exception() if fut.status == "error" else result)
                if stalled.is_set():
                    why = f"no scenario finished for {stall_timeout:g} s; given up ({why})"
                for key in group:
                    on_result(key, None, why)
            fut.release()
            if again:
                done.update(submit([[k] for k in again], tries))
    finally:
        stop.set()
        watcher.join(timeout=5.0)


def _task_key(group: list[str]) -> str:
    return f"fuzzy-hdc-{group[0]}" if len(group) == 1 else f"fuzzy-hdc-{group[0]}-{len(group)}"


def run_sweep(
    sweep: Sweep,
    results_dir: str | Path,
    *,
    store_dir: str | Path | None = None,
    client: Any = None,
    sequential: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    bands: str | None = None,
    csv: bool = False,
    progress: bool = True,
    retries: int = DEFAULT_RETRIES,
    stall_timeout: float = DEFAULT_STALL_TIMEOUT,
    max_batch: int = batches.MAX_BATCH,
    numba_cache_dir: str | None = None,
    task: Task = run_task,
    on_result: Callable[[str, Mapping[str, Any] | None], None] | None = None,
) -> SweepResult:
    """Compute the sweep's missing scenarios and write ``results.parquet`` (and
    ``results.csv``) in ``results_dir``.

    Runs in this process with ``sequential``, on ``client`` when given, else on a Dask
    cluster (``scheduler`` or a new local one; it is started only when something is
    missing). ``bands`` (``mcap`` or ``table``) also writes every scenario's full bands to
    ``results_dir/bands/KEY.mcap|csv``. ``task`` is the function each scenario runs
    through (:func:`.scenario.run_task`); ``on_result(key, result)`` is called after each
    stored result.
    """
    if not (isinstance(max_batch, int) and max_batch >= 1):
        raise SweepError(f"max_batch must be an integer >= 1, got {max_batch!r}")
    if bands is not None and bands not in FORMATS:
        raise SweepError(f"bands must be one of {', '.join(FORMATS)}, got {bands!r}")
    if bands is not None:
        check_writable(bands)
    results = Path(results_dir)
    results.mkdir(parents=True, exist_ok=True)
    store = Store(store_dir if store_dir is not None else results / "store")
    bands_dir = results / "bands"
    version = fuzzy_hdc_ros.__version__

    rows = {scenario_key(s) for s in sweep.scenarios}
    wanted = {k: (s, bands is not None and k in rows) for k, s in sweep.runs().items()}

    def done(key: str, want_bands: bool) -> bool:
        if not store.has(key):
            return False
        return not want_bands or bands_path(bands_dir, key, bands).exists()

    todo = {k: v for k, v in wanted.items() if not done(k, v[1])}
    out = SweepResult(table=pa.table({}), store=store)
    out.cached = [k for k in wanted if k not in todo]

    def handle(key: str, result: Mapping[str, Any] | None, why: str | None) -> None:
        scenario, want_bands = todo[key]
        if result is None:
            out.lost[key] = why or "lost"
        else:
            if want_bands:
                write_bands(bands_path(bands_dir, key, bands), scenario, result, bands)
            store.write(key, scenario, result)
            out.computed.append(key)
            if on_result is not None:
                on_result(key, result)
        if bar is not None:
            bar.update(1)

    bar = None
    with contextlib.ExitStack() as stack:
        if todo and not sequential and client is None:
            models = list(dict.fromkeys(s["model"] for s, _ in todo.values()))
            client = stack.enter_context(dask_client(scheduler, workers, numba_cache_dir, models))
        if progress and todo:
            from tqdm import tqdm

            bar = stack.enter_context(
                tqdm(total=len(todo), unit="scenario", desc="sweep", dynamic_ncols=True)
            )
            bar.set_postfix_str(f"{len(out.cached)} from the store", refresh=False)
        if todo and sequential:
            _run_sequential(todo, task, version, handle)
        elif todo:
            _run_dask(todo, task, version, handle, client, retries, stall_timeout, max_batch)

    band_files = None
    if bands is not None:
        band_files = {
            k: str(bands_path(bands_dir, k, bands).relative_to(results))
            for k in (scenario_key(s) for s in sweep.scenarios)
            if bands_path(bands_dir, k, bands).exists()
        }
    out.table = tables.build(
        sweep.scenarios,
        sweep.references,
        store,
        out.lost,
        band_files,
        sweep.extensions,
        sweep.metrics,
    )
    out.paths["parquet"] = tables.write_parquet(out.table, results / "results.parquet")
    if csv:
        out.paths["csv"] = tables.write_csv(out.table, results / "results.csv")
    return out
