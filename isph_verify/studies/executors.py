"""Where cases run: this process, local worker processes, or a Dask cluster.

Every executor yields ``(tag, result)`` pairs as cases finish, where ``result`` is the dict of
``compute``. BLAS/OpenMP threads are 1 per case everywhere (the variables below are set before
numpy loads in every worker; the CLI sets them for this process), so a case gives the same bits
on every executor. Dask is imported only when a Dask executor is asked for.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import time
import traceback
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import InputError
from ..threads import per_worker
from .cases import Output
from .store import check_arrays, to_jsonable

THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
# a case whose worker process dies this many times is recorded as failed (out of memory?)
MAX_WORKER_DEATHS = 2


def thread_env() -> dict[str, str | None]:
    """The thread variables as this process sees them."""
    return {v: os.environ.get(v) for v in THREAD_VARS}


def force_single_thread_env() -> list[str]:
    """Set the thread variables to 1 (inherited by workers); returns the ones overridden."""
    changed = [f"{v}={os.environ[v]}" for v in THREAD_VARS if os.environ.get(v, "1") != "1"]
    for v in THREAD_VARS:
        os.environ[v] = "1"
    return changed


def _set_worker_threads(count: int) -> None:
    """Worker initialiser: this worker's solver threads (before any solve reads them)."""
    from ..threads import ENV

    os.environ[ENV] = str(count)


def physical_memory_gb() -> float | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e9
    except (ValueError, OSError, AttributeError):
        return None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return (
        f"{exc.__class__.__name__}: {text.splitlines()[0][:200]}"
        if text
        else exc.__class__.__name__
    )


def compute(fn, params: dict) -> dict:
    """Run one producer call and check its output (runs in the worker).

    Returns
    -------
    dict
        ``{"ok": True, "record", "arrays", "seconds", "host", "threads"}`` or
        ``{"ok": False, "error", "detail", "seconds", "host"}``; a producer's exception or a
        non-finite/non-JSON output is a failed case, never a crash of the study.
    """
    t0 = time.perf_counter()
    host = socket.gethostname()
    try:
        out = fn(dict(params))
        if isinstance(out, dict):
            out = Output(out)
        if not isinstance(out, Output) or not isinstance(out.record, dict):
            raise TypeError(f"producer returned {type(out).__name__}, expected Output or dict")
        if "engine" in out.record:
            raise ValueError("producer record must not have an 'engine' key (the stamp's)")
        record = to_jsonable(out.record)
        arrays = check_arrays(out.arrays)
    except Exception as exc:  # noqa: BLE001 - a producer failure is a finding, not a crash
        return {
            "ok": False,
            "error": _first_line(exc),
            "detail": traceback.format_exc(),
            "seconds": time.perf_counter() - t0,
            "host": host,
        }
    return {
        "ok": True,
        "record": record,
        "arrays": arrays,
        "seconds": time.perf_counter() - t0,
        "host": host,
        "threads": thread_env(),
    }


class Serial:
    """In this process, one case after another, each with one BLAS/OpenMP thread."""

    name = "serial"
    workers = 1
    starts_in_order = True  # the progress bar may announce each case as it starts

    def __init__(self):
        self.warnings = []
        bad = [f"{v}={os.environ[v]}" for v in THREAD_VARS if os.environ.get(v, "1") != "1"]
        if bad:
            self.warnings.append(
                f"serial executor: {', '.join(bad)} set; results may differ in "
                "the last bits from the other executors"
            )

    def memory_limit_gb(self) -> float | None:
        return physical_memory_gb()

    def map(self, tasks, on_start=None):
        from threadpoolctl import threadpool_limits

        for tag, fn, params in tasks:
            if on_start is not None:
                on_start(tag)
            # one BLAS/OpenMP thread per case here too, whatever this process was started
            # with (the CLI sets the variables, a Python caller may not): the other executors'
            # workers have one, and a threaded BLAS adds its partial sums in another order
            with threadpool_limits(limits=1):
                res = compute(fn, params)
            yield tag, res

    def close(self):
        pass


class Processes:
    """``jobs`` local worker processes (spawn context: a fresh interpreter that reads the
    thread variables before numpy loads). A dead worker breaks the pool: it is restarted and
    the unfinished cases are resubmitted, up to ``MAX_WORKER_DEATHS`` times each."""

    name = "processes"
    starts_in_order = False

    def __init__(self, jobs: int):
        self.workers = jobs
        self.warnings = [
            f"--jobs: overriding {c} in the workers" for c in force_single_thread_env()
        ]
        self._ctx = multiprocessing.get_context("spawn")
        self._pool = None

    def _new_pool(self):
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(
            self.workers,
            mp_context=self._ctx,
            initializer=_set_worker_threads,
            initargs=(per_worker(self.workers),),
        )

    def memory_limit_gb(self) -> float | None:
        total = physical_memory_gb()
        return None if total is None else total / self.workers

    def map(self, tasks, on_start=None):
        if self._pool is None:
            self._new_pool()
        deaths: dict = {}
        pending = {
            self._pool.submit(compute, fn, params): (tag, fn, params) for tag, fn, params in tasks
        }
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = []
            for fut in done:
                tag, fn, params = pending.pop(fut)
                try:
                    yield tag, fut.result()
                except BrokenProcessPool:
                    broken.append((tag, fn, params))
            if broken:  # every unfinished case of the broken pool comes back here
                for fut in list(pending):
                    broken.append(pending.pop(fut))
                self._new_pool()
                for tag, fn, params in broken:
                    deaths[tag] = deaths.get(tag, 0) + 1
                    if deaths[tag] >= MAX_WORKER_DEATHS:
                        yield (
                            tag,
                            {
                                "ok": False,
                                "seconds": 0.0,
                                "host": "",
                                "error": f"worker process died {deaths[tag]} times while "
                                "running this case (out of memory?)",
                                "detail": "",
                            },
                        )
                    else:
                        pending[self._pool.submit(compute, fn, params)] = (tag, fn, params)

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise InputError(
            "dask executor: dask is not installed; pip install 'isph-verify[dask]'"
        ) from None
    return distributed


class Dask:
    """A Dask cluster: ``LocalCluster(n_workers)`` started here, an existing scheduler at
    ``address``, or a given ``client``. Worker loss reschedules the case (Dask retries a task
    whose worker died up to ``distributed.scheduler.allowed-failures`` times)."""

    name = "dask"
    starts_in_order = False

    def __init__(self, n_workers: int | None = None, address: str | None = None, client=None):
        distributed = _import_distributed()
        import dask

        self.warnings = []
        self._cluster = None
        self._own_client = client is None
        if client is not None:
            self.client = client
        elif address is not None:
            try:
                self.client = distributed.Client(address, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(
                    f"--scheduler: cannot connect to {address[:80]!r} ({exc.__class__.__name__})"
                ) from None
        else:
            force_single_thread_env()
            env = {f"distributed.nanny.pre-spawn-environ.{v}": "1" for v in THREAD_VARS}
            from ..threads import ENV

            # (n_workers None: Dask starts one worker per core)
            per = per_worker(n_workers) if n_workers else 1
            env[f"distributed.nanny.pre-spawn-environ.{ENV}"] = str(per)
            import logging

            with dask.config.set(env):
                self._cluster = distributed.LocalCluster(
                    n_workers=n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            self.client = distributed.Client(self._cluster)
        seen = self.client.run(thread_env)
        bad = sorted({f"{k}={v}" for env_ in seen.values() for k, v in env_.items() if v != "1"})
        if bad:
            self.warnings.append(
                f"dask workers have {', '.join(bad)}: start them with "
                "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 "
                "for results bit-identical with the other executors"
            )
        self.workers = max(len(seen), 1)

    def memory_limit_gb(self) -> float | None:
        limits = [
            w.get("memory_limit") or 0 for w in self.client.scheduler_info()["workers"].values()
        ]
        limits = [m for m in limits if m > 0]
        return min(limits) / 1e9 if limits else None

    def map(self, tasks, on_start=None):
        distributed = _import_distributed()
        futs = {}
        for rank, (tag, fn, params) in enumerate(tasks):
            fut = self.client.submit(
                compute,
                fn,
                params,
                priority=len(tasks) - rank,
                pure=False,
                key=f"case-{tag}-{uuid.uuid4().hex[:8]}",
            )
            futs[fut] = tag
        for fut in distributed.as_completed(list(futs)):
            tag = futs.pop(fut)
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, cancelled, ...
                res = {
                    "ok": False,
                    "error": f"dask: {_first_line(exc)}",
                    "detail": traceback.format_exc(),
                    "seconds": 0.0,
                    "host": "",
                }
            fut.release()
            yield tag, res

    def close(self):
        if self._own_client:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(
    jobs: int | None = None, dask_local: int | None = None, scheduler: str | None = None
):
    """The executor for the CLI flags (at most one of them given)."""
    if scheduler is not None:
        return Dask(address=scheduler)
    if dask_local is not None:
        return Dask(n_workers=dask_local)
    if jobs is not None and jobs > 1:
        return Processes(jobs)
    return Serial()
