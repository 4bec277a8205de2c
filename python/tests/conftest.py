"""Shared fixtures: the checkout, the `optimize` binary the package is compared with, the
bundled study and copies of it in a temporary folder."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
STUDY = REPO / "studies" / "slow_connect.toml"


def optimize_binary() -> Path:
    """$OPTIMIZE_BIN, else the release build in $CARGO_TARGET_DIR (or the checkout's target/)."""
    if os.environ.get("OPTIMIZE_BIN"):
        return Path(os.environ["OPTIMIZE_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    if not target.is_absolute():
        target = REPO / target
    return target / "release" / "optimize"


@pytest.fixture(scope="session")
def optimize() -> Path:
    b = optimize_binary()
    if not b.is_file():
        pytest.fail(f"the optimize binary is missing: {b} (cargo build --release, or set OPTIMIZE_BIN)")
    return b


def run_cli(binary: Path, *args: str, stdin: str | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """`optimize ARGS`; fails the test unless it exits 0."""
    p = subprocess.run(
        [str(binary), *args], input=stdin, capture_output=True, text=True, cwd=cwd, timeout=900
    )
    assert p.returncode == 0, f"optimize {' '.join(args)} exited {p.returncode}:\n{p.stderr}"
    return p


def cli_json(binary: Path, *args: str) -> dict:
    return json.loads(run_cli(binary, *args).stdout)


@pytest.fixture(scope="session")
def study_path() -> Path:
    return STUDY


def write_study(folder: Path, name: str, text: str) -> Path:
    """`text` as `folder/name`, with the bundled study's included calibration beside it."""
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / "calibration").exists():
        shutil.copytree(REPO / "studies" / "calibration", folder / "calibration")
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def replace_key(text: str, key: str, line: str) -> str:
    """`text` with the one line `key = …` replaced by `line` (fails unless exactly one)."""
    lines = text.split("\n")
    hits = [i for i, l in enumerate(lines) if l.lstrip().startswith(key) and l.lstrip()[len(key):].lstrip().startswith("=")]
    assert len(hits) == 1, f"expected exactly one `{key} =` line, found {len(hits)}"
    lines[hits[0]] = line
    return "\n".join(lines)


def few_candidates_text() -> str:
    """The bundled study cut to a handful of candidates: type E, one long sprag per sector in
    slot 1 or 2, no mixed designs, calibrated unknowns not perturbed (`robustness_spread = 0`).
    Its analyses are as the bundled study declares them; callers cut or shrink them."""
    import re

    text = STUDY.read_text(encoding="utf-8")
    text = replace_key(text, "long_types", 'long_types = ["E"]')
    text = replace_key(text, "long_per_sector", "long_per_sector = [1]")
    text = replace_key(text, "allowed_slots", "allowed_slots = [1, 2]")
    text = replace_key(text, "robustness_spread", "robustness_spread = 0.0")
    return re.sub(r"\[\[space\.mixed\]\]\nname = \"[A-Z]\"\n(?:[A-Z] = \[[0-9, ]*\]\n)+", "", text)
