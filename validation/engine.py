"""One way to run many independent jobs: a local process pool (default, nothing to start) or an
existing Dask distributed cluster. Used by sweeps (reproduce, dataset).

Stopping early is part of the contract: when the caller stops iterating (an exception, Ctrl-C,
SIGTERM turned into ``KeyboardInterrupt``), jobs not yet started are cancelled and the local
worker processes are ended, so that no job keeps running behind the caller's back.
"""
from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Iterable, Iterator

log = logging.getLogger(__name__)

# Workers never fork the caller itself (its threads - Dask, tqdm, Arrow - and its file locks
# must not leak into them): "forkserver" forks them from a clean server process that has
# imported the toolkit once (``preload``), so a pool starts in about the time of one import;
# "spawn" (where there is no forkserver) imports it in every worker.
DEFAULT_START_METHOD = ("forkserver" if "forkserver" in multiprocessing.get_all_start_methods()
                        else "spawn")


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


def local_workers(workers: int) -> int:
    """Worker processes on this machine: at most one per core. Each holds the toolkit and its
    compiled kernels (a few hundred MB) for CPU-bound work, so more than the cores only costs
    memory (``--workers 500`` would start 500 of them): capped, with a warning."""
    cores = default_workers()
    if workers > cores:
        log.warning("--workers %d: this machine has %d cores; using %d worker processes",
                    workers, cores, cores)
        return cores
    return workers


def progress_bar(total: int, desc: str, enabled: bool | None = None, initial: int = 0):
    """A tqdm bar (with ETA) on a terminal, a silent stand-in otherwise."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, disable=not enabled, unit="run",
                dynamic_ncols=True)


def map_unordered(func: Callable[[Any], Any], items: Iterable[Any], workers: int | None = None,
                  scheduler: str | None = None, desc: str = "runs",
                  progress: bool | None = None, bar=None,
                  start_method: str | None = None, preload: Iterable[str] = (),
                  worker_died: str = "raise") -> Iterator[tuple[int, Any]]:
    """Apply ``func`` to every item; yield ``(index, result)`` as each finishes.

    ``func`` must be picklable (a module-level function). ``workers=1`` runs in this process
    (easiest to debug). ``scheduler="tcp://HOST:PORT"`` sends the jobs to a Dask cluster (its
    workers must be able to import ``func``'s module). ``bar``: a progress bar of the caller's
    to update instead of one made here. ``preload``: modules the local workers need (imported
    once, before the workers start, with the forkserver method). Exceptions inside ``func``
    propagate; wrap ``func`` to record failures instead. A worker process that dies (which
    ``func`` cannot catch) raises :class:`WorkerDied`; with ``worker_died="yield"`` the jobs it
    may have held are run again one at a time instead, and a job that kills its worker even
    alone gets a :class:`WorkerDied` instance as its result, so that the others go on.
    """
    items = list(items)
    workers = workers or default_workers()
    own_bar = bar is None
    if own_bar:
        bar = progress_bar(len(items), desc, progress)
    try:
        if not items:
            return
        if worker_died not in ("raise", "yield"):
            raise ValueError(f"worker_died = {worker_died!r}: must be 'raise' or 'yield'")
        if scheduler:
            for i, res in _dask(func, items, scheduler, bar):
                if isinstance(res, WorkerDied) and worker_died == "raise":
                    raise res
                yield i, res
        elif workers == 1 or len(items) <= 1:
            for i, it in enumerate(items):
                yield i, func(it)
                bar.update()
        else:
            yield from _pool(func, items, min(local_workers(workers), len(items)),
                             start_method or DEFAULT_START_METHOD, tuple(preload), bar,
                             worker_died == "yield")
    finally:
        if own_bar:
            bar.close()


class WorkerDied(Exception):
    """A job's worker process ended without giving a result: a crash in compiled code, the OOM
    killer, ``kill -9``. Yielded as that job's result (not raised), so that the caller can record
    it and go on."""


_STARTED = None   # in a pool worker: shared flags, set when a job starts
WATCHDOG_PERIOD_S = 1.0
"""How often a pool worker checks that its coordinator still lives [s]."""


def _init_worker(started, coordinator: int | None = None) -> None:
    global _STARTED
    _STARTED = started
    # Ctrl-C reaches the whole process group: the coordinator alone decides (it ends the
    # workers); a worker that saw it would report its run as failed
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if coordinator is not None:
        die_with(coordinator)


def die_with(coordinator: int) -> None:
    """End this process when the ``coordinator`` process ends, even by SIGKILL: the kernel's
    parent-death signal (Linux; it fires when the worker's parent ends) and a thread that checks
    the coordinator every :data:`WATCHDOG_PERIOD_S`. The thread is what counts with
    "forkserver": a worker's parent is then the fork server, which stays up as long as its
    workers hold its pipe."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)       # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no libc: the thread remains
            pass
    if not process_alive(coordinator):            # died before the signal was armed
        os._exit(1)

    def watch():
        while process_alive(coordinator):
            time.sleep(WATCHDOG_PERIOD_S)
        os._exit(1)

    threading.Thread(target=watch, name="coordinator-watchdog", daemon=True).start()


def process_alive(pid: int) -> bool:
    """True if a process ``pid`` runs (on this machine); an ended process that its parent has
    not yet reaped (a zombie) counts as ended."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[-1].split()[0]
        return state not in (b"Z", b"X")
    except FileNotFoundError:
        return False
    except OSError:  # pragma: no cover - no /proc: ask the kernel
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - exists, owned by someone else
        return True
    return True


def _traced(func, i, item):
    _STARTED[i] = 1
    return func(item)


THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread counts of the numerical libraries that local workers start with (one each, unless the
user set them): N workers on N cores, each with a BLAS pool of N threads, oversubscribe the
cores (the inverse's small Riccati solves ran several times slower so on a loaded machine)."""


@contextlib.contextmanager
def _one_thread_per_worker():
    """Set :data:`THREAD_VARIABLES` that the user left unset to 1 while workers (or the fork
    server they come from) start; the coordinator's environment is restored afterwards."""
    added = [name for name in THREAD_VARIABLES if name not in os.environ]
    os.environ.update({name: "1" for name in added})
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


def _pool(func, items, workers, start_method, preload, bar, isolate: bool):
    """Process pool. When a worker dies: raise :class:`WorkerDied`, or (``isolate``) run the
    jobs it may have been running again one at a time; a job that kills its worker even alone
    gets a :class:`WorkerDied` result."""
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context(start_method)
    if start_method == "forkserver":
        # only effective before this process's fork server starts; the module of ``func``
        # also makes the server pass sys.path on, so workers import what the caller imports
        ctx.set_forkserver_preload([func.__module__, *preload])
    todo = list(range(len(items)))
    while todo:
        started = ctx.Array("b", len(items), lock=False)
        pool = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx,
                                   initializer=_init_worker, initargs=(started, os.getpid()))
        futures: dict = {}
        done, broken, finished = set(), False, False
        try:   # submitting is inside the guard: a stop while queueing ends the pool too
            with _one_thread_per_worker():      # the workers start at their first job
                for i in todo:
                    futures[pool.submit(_traced, func, i, items[i])] = i
            for fut in as_completed(futures):
                try:
                    result = fut.result()
                except BrokenProcessPool as exc:
                    if not isolate:
                        raise WorkerDied("a worker process died (a crash, the OOM killer or "
                                         "kill -9) while running one of the jobs") from exc
                    broken = True
                    continue
                done.add(futures[fut])
                yield futures[fut], result
                bar.update()
            finished = True
        finally:
            _stop(pool, finished)
        if not broken:
            return
        suspects = [i for i in todo if i not in done and started[i]]
        log.warning("a worker process died; running %d job(s) it may have held one at a time",
                    len(suspects))
        for i in suspects:
            yield i, _alone(func, items[i], ctx)
            bar.update()
        todo = [i for i in todo if i not in done and i not in suspects]


def _alone(func, item, ctx):
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_init_worker,
                               initargs=(None, os.getpid()))
    procs, finished = [], False
    try:
        with _one_thread_per_worker():
            fut = pool.submit(func, item)
        procs = list((getattr(pool, "_processes", None) or {}).values())
        result = fut.result()
        finished = True
        return result
    except BrokenProcessPool:
        finished = True
        codes = [p.exitcode for p in procs]
        return WorkerDied(f"the worker process died while running this job alone (exit code "
                          f"{codes[0] if codes else '?'}: a crash, the OOM killer or kill -9)")
    finally:
        _stop(pool, finished)


def _stop(pool, finished: bool) -> None:
    if finished:
        pool.shutdown(wait=True)
        return
    # stopped early: drop the queue and end the running jobs now, not after them
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
    # the pool's manager thread sees its workers gone and ends: wait for it here, so that the
    # interpreter's exit does not (where a second Ctrl-C would land in its atexit join)
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5)
    log.info("process pool stopped early: %d workers ended", len(procs))


def _connect(scheduler: str):
    """A Dask client of ``scheduler``, or an error naming the address."""
    from dask.distributed import Client

    from scenarios.errors import WagonInverseError

    try:
        return Client(scheduler)
    except (OSError, TimeoutError, ValueError) as exc:
        raise WagonInverseError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler "
                                f"there ({type(exc).__name__}: {exc})") from None


def check_scheduler(scheduler: str) -> None:
    """Connect to ``scheduler`` once and leave: a command that writes its folder's files before
    its first job (a dataset's manifest, README, sweep and log) finds an address that cannot
    be reached before it writes anything (it left them all behind, nothing computed)."""
    _connect(scheduler).close()


def _dask(func, items, scheduler, bar):
    from dask.distributed import as_completed as dask_completed

    client = _connect(scheduler)
    with client:
        from distributed.scheduler import KilledWorker

        futures: dict = {}
        try:
            for i, it in enumerate(items):
                futures[client.submit(func, it, pure=False)] = i
            for fut in dask_completed(futures):
                try:
                    result = fut.result()
                except KilledWorker as exc:   # the scheduler gave up after workers died
                    result = WorkerDied(f"Dask workers died running this job: {exc}")
                yield futures[fut], result
                bar.update()
        finally:
            pending = [f for f in futures if not f.done()]
            if pending:
                client.cancel(pending)
