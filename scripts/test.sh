#!/usr/bin/env bash
# The test suite on any Debian-like machine, fresh or not: installs what the tests need and is
# missing (Chromium, for the render tests of the HTML report), then runs the workspace's
# tests in release (the physics is slow in debug). Extra arguments go to `cargo test`
# (e.g. `bash scripts/test.sh -j 1`, or `-- --skip render`). `.ci/run` calls this script.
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
