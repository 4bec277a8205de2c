#!/usr/bin/env bash
# Fails when the Python package's crate (python/, built alone by maturin) would compile a
# shared dependency with other features than the workspace's `cargo test` does: the wheel's
# build would then compile polars and the rest a second time instead of reusing the test
# build. Lists each package whose features differ; the fix is a line in python/Cargo.toml's
# build-sharing section. Takes a second or two (cargo tree, no build).
set -euo pipefail
cd "$(dirname "$0")/.."

python_side=$(mktemp)
workspace_side=$(mktemp)
trap 'rm -f "$python_side" "$workspace_side"' EXIT
# Target-side edges only: a build script's copy of a crate is a unit of its own (compiled at the
# build-override opt-level), so its features say nothing about the shared artifacts, and folding
# them in hid python/Cargo.toml's sharing lines sitting under [build-dependencies].
cargo tree -q -e normal,features --prefix none -f '{p}|{f}' -p sprag-python >"$python_side"
cargo tree -q -e normal,dev,features --prefix none -f '{p}|{f}' --workspace >"$workspace_side"
python3 - "$python_side" "$workspace_side" <<'PY'
import re, sys

def features(path):
    """package "name vX.Y.Z" -> its features (the union over its lines)."""
    out = {}
    for line in open(path, encoding="utf-8"):
        m = re.match(r"^([A-Za-z0-9_-]+ v[0-9][^ |]*)[^|]*\|(.*)$", line.rstrip("\n"))
        if not m:
            continue
        names = m.group(2).replace(" (*)", "").strip()
        out.setdefault(m.group(1), set()).update(f for f in names.split(",") if f)
    return out

alone, tests = features(sys.argv[1]), features(sys.argv[2])
drift = [
    f"  {p}: python/ alone [{','.join(sorted(alone[p]))}], workspace tests [{','.join(sorted(tests[p]))}]"
    for p in sorted(alone)
    if p in tests and alone[p] != tests[p]
]
if drift:
    print("scripts/check_python_features.sh: the wheel's build would recompile these with other"
          " features than the workspace's tests (add them to the build-sharing section of"
          " python/Cargo.toml):", file=sys.stderr)
    print("\n".join(drift), file=sys.stderr)
    sys.exit(1)
print("check_python_features: python/ builds every shared dependency with the workspace tests' features")
PY
