"""The main job's analyses on a Dask cluster (a LocalCluster of two worker processes): the same
summary.json, byte for byte, as the local run, and a worker killed mid-run loses no completed
result. Each run has its own cold cache, so the cluster's workers compute everything the local
pool computed (and the counts of simulated designs must agree too)."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

import sprag
import sprag.cluster
from conftest import few_candidates_text, replace_key, write_study

try:
    import distributed
except ImportError:  # pragma: no cover - the loud skip below
    distributed = None

pytestmark = pytest.mark.skipif(
    distributed is None,
    reason="SKIPPED, NOT RUN: dask.distributed is not importable, so the cluster tests did not run "
    "(pip install 'dask[distributed]', or pip install './python[cluster]')",
)


def analysed_study_text() -> str:
    """The bundled study cut to a handful of candidates (type E, one long sprag per sector in
    slot 1 or 2, no mixed designs) with small analyses that still make tasks of every kind:
    3 robustness draws over two assumptions, both ends of each, 2 bisection steps, 3 scatter
    builds per design."""
    text = replace_key(few_candidates_text(), "robustness_samples", "robustness_samples = 3")
    text = replace_key(text, "bisection_steps", "bisection_steps = 2")
    text = replace_key(text, "scatter_builds", "scatter_builds = 3")
    cut = text.find("\n[[uncertainty.assumption]]")
    assert cut > 0, "the bundled study lists its assumptions"
    return text[:cut] + (
        "\n[[uncertainty.assumption]]\nkey = \"constraints.friction_coefficient\"\nlow = 0.08\nhigh = 0.11\n"
        "source = \"handbook range\"\n"
        "\n[[uncertainty.assumption]]\nkey = \"constraints.hertz_limit_mpa\"\nlow = 4200.0\nhigh = 4600.0\n"
        "source = \"hardened bearing steel\"\n"
    )


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    return write_study(tmp_path_factory.mktemp("cluster"), "analysed.toml", analysed_study_text())


@pytest.fixture(scope="module")
def local_summary(study_file) -> bytes:
    """summary.json of the local run (the job's own pool), cold cache."""
    folder = study_file.parent
    job = sprag.run(study_file, out=folder / "local", cache_dir=folder / "cache-local", jobs=2)
    a = job["summary"]["analysis_searches"]
    # Tasks of every kind existed: searches (robustness, sensitivity) and scatter builds.
    assert a["searches"] >= 3 + 4 and a["scatter_builds_simulated"] > 0, a
    assert job["summary"]["robustness"]["samples"] == 3
    return (Path(job["out_dir"]) / "summary.json").read_bytes()


def local_cluster() -> "distributed.LocalCluster":
    return distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
        silence_logs=logging.ERROR,
    )


def run_on_cluster(study_file: Path, name: str) -> tuple[bytes, list[dict]]:
    """summary.json of the run on a fresh LocalCluster, its own cold cache, and the task stream."""
    folder = study_file.parent
    with local_cluster() as cluster, distributed.Client(cluster) as client:
        with distributed.get_task_stream(client) as stream:
            job = sprag.run(study_file, out=folder / name, cache_dir=folder / f"cache-{name}", jobs=2,
                            client=client)
        tasks = list(stream.data)
    return (Path(job["out_dir"]) / "summary.json").read_bytes(), tasks


def test_cluster_summary_is_the_local_summary_byte_for_byte(study_file, local_summary):
    summary, tasks = run_on_cluster(study_file, "dask")
    # The analyses' tasks ran on the workers (two of them), not in this process.
    ran = [t for t in tasks if str(t["key"]).startswith("run_task-")]
    assert len(ran) >= 3 + 4 + 3, f"{len(ran)} analysis tasks ran on the cluster"
    assert len({t["worker"] for t in ran}) == 2, "both workers ran tasks"
    assert summary == local_summary


def test_a_worker_killed_mid_run_loses_nothing(study_file, local_summary, monkeypatch):
    marker = study_file.parent / "worker-killed"
    assert not marker.exists()
    # The workers inherit the variable: the first task that starts kills its worker.
    monkeypatch.setenv(sprag.cluster.CRASH_MARKER_ENV, str(marker))
    summary, tasks = run_on_cluster(study_file, "dask-killed")
    assert marker.exists(), "no worker was killed: the test hook did not run"
    assert summary == local_summary


def test_cluster_refuses_no_cache(study_file):
    with pytest.raises(ValueError, match="cache"):
        sprag.run(study_file, no_cache=True, client=object())
