"""The examples in python/examples run: pymoo's NSGA-II through the package on
studies/extended.toml, cut to a small population and two generations."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from conftest import REPO

EXAMPLES = REPO / "python" / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_nsga2_example_finds_a_feasible_front(tmp_path, capsys):
    if importlib.util.find_spec("pymoo") is None:
        pytest.skip("pymoo is not installed (scripts/test.sh installs it): the NSGA-II example did not run")
    example = load("nsga2_extended")
    code = example.main(["--pop", "8", "--gen", "2", "--seed", "3", "--cache-dir", str(tmp_path / "cache")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "front (peak_accel_rad_s2, engagement_time_s):" in out
    rows = out.split("front (", 1)[1].splitlines()[1:]
    assert rows, out
    import sprag

    study = sprag.load_study(REPO / "studies" / "extended.toml")
    for row in rows:
        *values, spec = row.split()
        assert len(values) == 2 and all(float(v) > 0 for v in values), row
        study.design(spec)  # every front design is a design of the study
