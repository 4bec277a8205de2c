"""Measures what one analysis task costs on a Dask cluster besides its work (not run in CI).

    python python/bench/task_overhead.py STUDY --cache DIR [--workers 2] [--repeats 10]

``DIR`` is an evaluation cache that already holds the study's main search (for example the
``cache-dask`` folder that ``python/bench/cluster.py`` leaves), so that the job reaches its
analyses in seconds. The bench

1. runs the main job until it hands its first wave of analysis tasks to the dispatcher, records
   that wave's requests (the real ``TaskRequest`` JSON a worker receives) and stops the job;
2. builds a *no-work* task from the same context: a scatter build with no wedge differences,
   which a worker answers after loading the study and rebuilding the searcher (what every task
   pays before its work) by refusing the build;
3. times, in this process: the no-work task (the worker-side setup) and each recorded task on
   the warm cache (a warm analysis search: the cheapest a real task gets);
4. on a LocalCluster of ``--workers`` single-threaded worker processes, times a wave of no-op
   tasks (a Python function returning its argument: the scheduler's round trip and the request
   and result transfer) and a wave of no-work tasks (round trip plus setup), each wave as large
   as the recorded one, and one task alone, each ``--repeats`` times (medians).

The overhead per task is the no-work wave's wall time times the workers over the tasks: the
worker time one task costs before its work. Prints a table and the ratios to a warm and (given
``--search-s``, e.g. the cold figure ``cluster.py`` measured) a cold analysis search.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

from sprag import cluster as sprag_cluster
from sprag import _native  # the job with a custom dispatcher: a bench-only use of the native layer


class Recorded(Exception):
    """Raised by the recording dispatcher to stop the job once it has the first wave."""


def first_wave(study: Path, cache: Path, out: Path) -> list[str]:
    """The requests of the job's first wave of analysis tasks (the job is stopped there)."""
    wave: list[str] = []

    def dispatch(requests: list[str], stop: object) -> list[str]:
        wave.extend(requests)
        raise Recorded()

    try:
        _native.run(os.fspath(study), os.fspath(out), os.fspath(cache), False, 2, True, None, None,
                    dispatch, 1)
    except Exception as e:  # the job reports the dispatcher's exception as its error
        if not wave:
            raise SystemExit(f"the job ended before any analysis task: {e}")
    else:
        raise SystemExit("the job finished without analysis tasks: the study has none to time")
    return wave


def no_work(request: str) -> str:
    """A request with the same context whose task is refused right after the setup."""
    r = json.loads(request)
    if r["context"]["nominal"] is None:
        raise SystemExit("no nominal design in the recorded context")
    r["task"] = {"kind": "scatter_build", "design": r["context"]["nominal"], "deltas": []}
    return json.dumps(r)


def echo(request: str) -> str:
    """The no-op task: returns its argument."""
    return request


def seconds(f) -> float:
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("study", type=Path)
    p.add_argument("--cache", type=Path, required=True)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--search-s", type=float, help="a cold analysis search's time, for the ratio")
    p.add_argument("--out", type=Path, default=Path("/tmp/sprag-task-overhead"))
    a = p.parse_args()
    from dask.distributed import Client, LocalCluster

    study, cache = a.study.resolve(), a.cache.resolve()
    wave = first_wave(study, cache, a.out)
    idle = no_work(wave[0])
    refused = json.loads(_native.run_task(idle))["output"]
    if refused.get("kind") != "build" or "Err" not in refused.get("build", {}):
        raise SystemExit(f"the no-work task did work: {refused}")
    setup = statistics.median(seconds(lambda: _native.run_task(idle)) for _ in range(a.repeats))
    searches = [seconds(lambda r=r: _native.run_task(r)) for r in wave]
    warm_search = statistics.median(searches)
    rows = [("worker setup, in process (no-work task)", setup),
            (f"warm analysis search, in process (median of {len(wave)})", warm_search)]
    n = len(wave)
    with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.gather(client.map(sprag_cluster.run_task, [idle] * a.workers, pure=False))  # warm-up
        for label, fn, req in (("no-op", echo, wave), ("no-work", sprag_cluster.run_task, [idle] * n)):
            walls = [seconds(lambda: client.gather(client.map(fn, list(req), pure=False)))
                     for _ in range(a.repeats)]
            alone = [seconds(lambda: client.gather(client.map(fn, [req[0]], pure=False)))
                     for _ in range(a.repeats)]
            wall, one = statistics.median(walls), statistics.median(alone)
            rows.append((f"{label}: wave of {n} on {a.workers} workers (wall)", wall))
            rows.append((f"{label}: worker time per task (wall x workers / {n})", wall * a.workers / n))
            rows.append((f"{label}: one task alone (round trip)", one))
        overhead = rows[-2][1]
    print(f"{'':<58} {'median (ms)':>12}")
    for label, s in rows:
        print(f"{label:<58} {1000 * s:>12.1f}")
    print(f"overhead per task / warm analysis search: {overhead / warm_search:.3f}")
    if a.search_s:
        print(f"overhead per task / cold analysis search ({a.search_s} s): {overhead / a.search_s:.4f}")


if __name__ == "__main__":
    main()
