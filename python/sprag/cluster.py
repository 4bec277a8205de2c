"""The main job's analyses on a Dask cluster (``sprag.run(study, client=Client(...))``).

The main job's analysis searches (robustness draws, sensitivity ends, bisection steps) and
manufacturing-scatter builds are independent tasks, each a pure function of the study file,
its draw and the calibration. :func:`dispatcher` turns a ``dask.distributed`` client into the
callable the Rust job hands every wave of tasks to: ``client.map(run_task, requests,
pure=False, retries=...)``, gathered in task order, so summary.json is the one a local run
writes. A worker runs :func:`run_task`: it loads the study from its (absolute) path and runs
the task through the evaluation cache named in the task, so

- every worker must see the study, its included files and the cache directory at the same
  paths (one machine, or a shared file system);
- every worker needs this package (``pip install './python[cluster]'``) built from the same
  checkout as the client's (the engine version is part of the cache key).

A killed worker loses nothing that completed: its tasks run again elsewhere (Dask's
rescheduling), and what its searches had evaluated is already in the cache.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

from . import _native

#: A test hook: when this environment variable names a file that does not exist yet, the
#: first task a worker process starts creates it and kills that worker (``os._exit(1)``), as a
#: crashed machine would. Never set outside tests.
CRASH_MARKER_ENV = "SPRAG_TEST_CRASH_MARKER"


def run_task(request: str) -> str:
    """One analysis task (a ``TaskRequest`` as JSON) on this process: the ``TaskResult`` as
    JSON. What a Dask worker runs (the Rust work runs with the interpreter's lock released)."""
    marker = os.environ.get(CRASH_MARKER_ENV)
    if marker:
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pass
        else:
            os.close(fd)
            os._exit(1)
    return _native.run_task(request)


def require_distributed() -> Any:
    """``dask.distributed``, or ImportError naming what to install."""
    try:
        import distributed
    except ImportError as e:
        raise ImportError(
            "the analyses on a cluster need dask.distributed: pip install 'dask[distributed]' "
            "(or the package with its extra: pip install './python[cluster]')"
        ) from e
    return distributed


def dispatcher(client: Any, retries: int = 3, poll_s: float = 0.02) -> Callable[[list[str], Any], list[str]]:
    """The callable the Rust job calls with each wave of tasks: ``dispatch(requests, stop)``
    maps :func:`run_task` over ``requests`` on ``client`` (``pure=False``: every task runs;
    ``retries``: a task that raises runs again up to that often), waits for all of them while
    checking ``stop.is_set()`` every ``poll_s`` seconds (Ctrl-C: the futures are cancelled
    and ``KeyboardInterrupt`` raised) and returns the results in the order of ``requests``."""
    require_distributed()

    def dispatch(requests: list[str], stop: Any) -> list[str]:
        futures = client.map(run_task, list(requests), pure=False, retries=retries)
        try:
            while not all(f.done() for f in futures):
                if stop.is_set():
                    raise KeyboardInterrupt("the job is being stopped")
                time.sleep(poll_s)
            return list(client.gather(futures))
        except BaseException:
            client.cancel(futures)
            raise

    return dispatch
