"""Times the main job's analyses on the job's own pool and on a LocalCluster (not run in CI).

    python python/bench/cluster.py STUDY [--workers 2] [--jobs 2] [--robustness N] [--work DIR]

The study is copied with its calibration into the work folder (with `robustness_samples = N`
when given). A run without analyses fills a base cache with the main search and the report's
runs; the local and the cluster run each start from a copy of it, so both time the same work:
the analyses cold (the main search read from the cache). Then both run again on their now warm
caches: every simulation is a cache hit, but each search still fits its surrogate, and the
cluster runs two searches side by side, so the warm difference is not the per-task overhead
alone (``python/bench/task_overhead.py`` measures that). Prints one line per run and the
derived figures."""

from __future__ import annotations

import argparse
import json
import re
import shutil
import time
from pathlib import Path

import sprag


def set_key(text: str, key: str, value: str) -> str:
    pat = re.compile(rf"^{re.escape(key)}\s*=.*$", re.M)
    if pat.search(text):
        return pat.sub(f"{key} = {value}", text, count=1)
    raise SystemExit(f"{key} not in the study")


def timed(label: str, **kw) -> tuple[float, dict]:
    t = time.monotonic()
    job = sprag.run(**kw)
    dt = time.monotonic() - t
    a = job["summary"]["analysis_searches"]
    print(f"{label}: {dt:.1f} s  (analysis searches {a['searches']}, simulated {a['simulated']}, "
          f"from cache {a['from_cache']}, scatter builds {a['scatter_builds_simulated']})", flush=True)
    return dt, job


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("study", type=Path)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--robustness", type=int)
    p.add_argument("--work", type=Path, default=Path("/tmp/sprag-cluster-bench"))
    a = p.parse_args()
    from dask.distributed import Client, LocalCluster

    shutil.rmtree(a.work, ignore_errors=True)
    a.work.mkdir(parents=True)
    shutil.copytree(a.study.parent / "calibration", a.work / "calibration")
    text = a.study.read_text(encoding="utf-8")
    if a.robustness is not None:
        text = set_key(text, "robustness_samples", str(a.robustness))
    study = a.work / a.study.name
    study.write_text(text, encoding="utf-8")
    bare = set_key(set_key(text, "robustness_samples", "0"), "robustness_spread", "0.0")
    bare = bare.split("\n[uncertainty]")[0] + "\n"
    (a.work / "bare.toml").write_text(bare, encoding="utf-8")
    timed("base (search and report, no analyses)", study=a.work / "bare.toml", out=a.work / "out-base",
          cache_dir=a.work / "cache-base", jobs=a.jobs)
    for name in ("local", "dask"):
        shutil.copytree(a.work / "cache-base", a.work / f"cache-{name}")
    cold_l, job_l = timed("local, analyses cold", study=study, out=a.work / "out-local",
                          cache_dir=a.work / "cache-local", jobs=a.jobs)
    with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        cold_d, job_d = timed(f"LocalCluster of {a.workers}, analyses cold", study=study,
                              out=a.work / "out-dask", cache_dir=a.work / "cache-dask", jobs=a.jobs,
                              client=client)
        warm_d, _ = timed(f"LocalCluster of {a.workers}, warm", study=study, out=a.work / "out-dask2",
                          cache_dir=a.work / "cache-dask", jobs=a.jobs, client=client)
    warm_l, _ = timed("local, warm", study=study, out=a.work / "out-local2",
                      cache_dir=a.work / "cache-local", jobs=a.jobs)
    same = (a.work / "out-local" / "summary.json").read_bytes() == (a.work / "out-dask" / "summary.json").read_bytes()
    s = job_l["summary"]
    an = s["analysis_searches"]
    rb = s.get("robustness") or {}
    tasks = an["searches"] + an["scatter_builds_simulated"] + int(rb.get("resampled", 0) or 0)
    print(json.dumps({
        "summary_json_identical": same,
        "tasks": tasks,
        "searches": an["searches"],
        "local_cold_s": round(cold_l, 1), "cluster_cold_s": round(cold_d, 1),
        "local_warm_s": round(warm_l, 1), "cluster_warm_s": round(warm_d, 1),
        "warm_difference_per_task_ms": round(1000 * (warm_d - warm_l) / max(tasks, 1), 1),
        "local_per_search_cold_s": round((cold_l - warm_l) / max(an["searches"], 1), 2),
    }, indent=1))


if __name__ == "__main__":
    main()
