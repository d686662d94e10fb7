"""One way to run many independent jobs: a local process pool (default, nothing to start) or an
existing Dask distributed cluster. Used by sweeps (reproduce, dataset)."""
from __future__ import annotations

import logging
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Iterable, Iterator

log = logging.getLogger(__name__)


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


def progress_bar(total: int, desc: str, enabled: bool | None = None):
    """A tqdm bar on a terminal, a silent stand-in otherwise."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="run", dynamic_ncols=True)


def map_unordered(func: Callable[[Any], Any], items: Iterable[Any], workers: int | None = None,
                  scheduler: str | None = None, desc: str = "runs",
                  progress: bool | None = None) -> Iterator[tuple[int, Any]]:
    """Apply ``func`` to every item; yield ``(index, result)`` as each finishes.

    ``func`` must be picklable (a module-level function). ``workers=1`` runs in this process
    (easiest to debug). ``scheduler="tcp://HOST:PORT"`` sends the jobs to a Dask cluster.
    Exceptions inside ``func`` propagate; wrap ``func`` to record failures instead.
    """
    items = list(items)
    workers = workers or default_workers()
    with progress_bar(len(items), desc, progress) as bar:
        if scheduler:
            from dask.distributed import Client, as_completed as dask_completed

            with Client(scheduler) as client:
                futures = {client.submit(func, it, pure=False): i for i, it in enumerate(items)}
                for fut in dask_completed(futures):
                    yield futures[fut], fut.result()
                    bar.update()
        elif workers == 1 or len(items) <= 1:
            for i, it in enumerate(items):
                yield i, func(it)
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
                futures = {pool.submit(func, it): i for i, it in enumerate(items)}
                for fut in as_completed(futures):
                    yield futures[fut], fut.result()
                    bar.update()
