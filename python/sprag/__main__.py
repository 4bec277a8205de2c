"""``python -m sprag STUDY --scheduler ADDRESS [options]``: the main job with its analyses on a
Dask cluster (what ``optimize STUDY --scheduler ADDRESS`` runs). The options are the main
job's (``--out``, ``--cache-dir``, ``--jobs``, ``--strategy``, ``--seed``, ``--quiet``) plus
``--scheduler`` (the scheduler's address, e.g. ``tcp://host:8786``) and ``--worker-jobs``
(threads per task on a worker). Exit codes as ``optimize``'s: 0 done, 1 no feasible design,
2 an error, 130 interrupted."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sprag", description=__doc__.split("\n\n")[0])
    p.add_argument("study")
    p.add_argument("--scheduler", required=True, help="the Dask scheduler's address (tcp://host:8786)")
    p.add_argument("--out")
    p.add_argument("--cache-dir", help="a cache directory every worker sees (default $OPTIMIZE_CACHE_DIR or .optimize-cache)")
    p.add_argument("--jobs", type=int, default=0, help="parallel evaluations of the job's own search (0: one per core)")
    p.add_argument("--worker-jobs", type=int, default=1, help="threads per task on a worker")
    p.add_argument("--strategy")
    p.add_argument("--seed", type=int)
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    import sprag
    from sprag.cluster import require_distributed

    try:
        distributed = require_distributed()
    except ImportError as e:
        print(f"python -m sprag: {e}", file=sys.stderr)
        return 2
    try:
        with distributed.Client(a.scheduler, timeout="30s") as client:
            job = sprag.run(a.study, out=a.out, cache_dir=a.cache_dir, jobs=a.jobs, quiet=a.quiet,
                            strategy=a.strategy, seed=a.seed, client=client, worker_jobs=a.worker_jobs)
    except KeyboardInterrupt as e:
        print(f"python -m sprag: {e or 'interrupted'}", file=sys.stderr)
        return 130
    except (sprag.StudyError, sprag.SpecError, sprag.WorkflowError, OSError, ValueError) as e:
        print(f"python -m sprag: {e}", file=sys.stderr)
        return 2
    html = f"{job['out_dir']}/report.html"
    rec = job["summary"].get("recommended")
    if rec:
        print(f"recommended design: {rec['design']} ({rec['explicit']}); report: {html}")
        return 0
    print("no feasible design. Binding constraints of the evaluated designs:")
    for b in job["binding_constraints"]:
        print(f"  {b['name']}: binds {b['designs']} designs, worst margin {b['worst_margin']:.4f}")
    print(f"report: {html}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
