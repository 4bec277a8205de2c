#!/usr/bin/env bash
# The test suite on any Debian-like machine, fresh or not: installs what the tests need and is
# missing (Chromium, for the render tests of the HTML report), then runs the workspace's
# tests in release (the physics is slow in debug), then the Python package's: its wheel built
# by maturin from the same release target directory (meant to reuse the test build; see below),
# installed into a venv under the target directory (with maturin, pytest, pandas,
# polars, pymoo and dask from PyPI, the first time), and python/tests run with pytest against the `optimize`
# binary just built. Extra arguments go to `cargo test` (e.g. `bash scripts/test.sh -j 1`, or
# `-- --skip render`). `.ci/run` calls this script. PYTHON_TESTS=0 skips the Python part (said loudly).
#
# Chromium is looked for as the render tests do: $CHROMIUM if set, else `chromium` or
# `chromium-browser` on PATH; if none is found it is installed with apt-get (as root, or
# through sudo).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ -z "${CHROMIUM:-}" ] \
  && ! command -v chromium >/dev/null 2>&1 \
  && ! command -v chromium-browser >/dev/null 2>&1; then
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "scripts/test.sh: chromium is missing and apt-get is not available: install Chromium or set CHROMIUM to its binary" >&2
    exit 1
  fi
  sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if ! command -v sudo >/dev/null 2>&1; then
      echo "scripts/test.sh: chromium is missing; installing it needs root (or sudo): apt-get install -y chromium, or set CHROMIUM" >&2
      exit 1
    fi
    sudo=(sudo)
  fi
  echo "scripts/test.sh: installing chromium for the report render tests"
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi

cargo test --release --workspace "$@"

# The Python part runs by default (CI included); PYTHON_TESTS=0 skips it, loudly. The wheel's
# build reuses the test build's artifacts (scripts/check_python_features.sh keeps the features
# equal); only the extension module itself is compiled again. Until 2026-12-24 the sharing lines
# of python/Cargo.toml sat under [build-dependencies], and on a fresh clone the wheel compiled
# polars and what depends on it a second time (333 s for the package on two cores).
if [ "${PYTHON_TESTS:-1}" = "0" ]; then
  echo "scripts/test.sh: SKIPPED the Python package's tests (python/tests) because PYTHON_TESTS=0: they did not run" >&2
  exit 0
fi
# The Python package (README "From Python").
bash scripts/check_python_features.sh
target="$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
venv="$target/python-venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c 'import maturin, pytest, pandas, polars, pymoo, distributed' >/dev/null 2>&1; then
  echo "scripts/test.sh: installing maturin, pytest, pandas, polars, pymoo and dask[distributed] into $venv"
  "$venv/bin/pip" install -q --disable-pip-version-check 'maturin>=1.9.4,<2' pytest pandas polars pymoo 'dask[distributed]'
fi
started=$SECONDS
# The README's install command, with the venv's maturin as the build backend (no download).
PATH="$venv/bin:$PATH" "$venv/bin/pip" install -q --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python
echo "scripts/test.sh: the Python package built and installed in $((SECONDS - started)) s"
OPTIMIZE_BIN="$target/release/optimize" "$venv/bin/python" -m pytest -q python/tests
