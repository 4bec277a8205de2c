#!/usr/bin/env bash
# Byte-identical guard for behaviour-preserving restructurings.
#
# Runs the main job on a study with a fresh cache (`--no-cache`) plus `optimize statics` (table
# and `--json`) with the binary of the working tree, and compares every file it writes
# (summary.json, pareto.csv/.parquet, evaluations.csv/.parquet, report.md, report.html,
# plots/*.svg, statics.txt, statics.json) byte for byte against a reference:
#
#   scripts/check_outputs_identical.sh --record DIR      write the reference from this tree
#   scripts/check_outputs_identical.sh --against DIR     compare this tree against DIR
#   scripts/check_outputs_identical.sh --rev REV         build REV in a temporary worktree
#                                                        (own target dir: target/guard-rev)
#                                                        and compare this tree against it
#
# Options: --study FILE (default studies/slow_connect.toml). Exit 0: identical; 1: a file
# differs or is missing on one side (each is listed); 2: a build or a run failed.
#
# Fields deliberately changed by the restructuring are listed in IGNORED (file:jq-path); they
# are removed from both sides before comparing that file (every entry of a file applies).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

IGNORED=(
  # Issue 25 item 2 (one output schema): the report reads its scatter histogram and table from
  # summary.json's scatter, which gains each design's unscattered objective values and the
  # builds' values per objective. Added fields only; `[]?` because scatter can be null.
  'summary.json:.scatter.nominal'
  'summary.json:.scatter.runner_up.nominal'
  'summary.json:.scatter.objectives[]?.build_values'
  'summary.json:.scatter.runner_up.objectives[]?.build_values'
  # Issue 25 item 1 (typed answers): a sensitivity row's answers were a SPEC string
  # (recommended_at_*) or a note string (note_at_*, "no valid clutch (…)"), and flips_to a
  # string; they are now tagged objects (answer_at_low, answer_at_high, flips_to).
  'summary.json:.sensitivity[]?.recommended_at_low'
  'summary.json:.sensitivity[]?.recommended_at_high'
  'summary.json:.sensitivity[]?.note_at_low'
  'summary.json:.sensitivity[]?.note_at_high'
  'summary.json:.sensitivity[]?.answer_at_low'
  'summary.json:.sensitivity[]?.answer_at_high'
  'summary.json:.sensitivity[]?.flips_to'
)

study=studies/slow_connect.toml
mode=""
ref=""
while [ $# -gt 0 ]; do
  case "$1" in
    --record | --against | --rev)
      mode=${1#--}
      ref=${2:?"$1 needs an argument"}
      shift 2
      ;;
    --study)
      study=${2:?"--study needs a file"}
      shift 2
      ;;
    *)
      echo "usage: $0 (--record DIR | --against DIR | --rev REV) [--study FILE]" >&2
      exit 2
      ;;
  esac
done
[ -n "$mode" ] || { echo "usage: $0 (--record DIR | --against DIR | --rev REV) [--study FILE]" >&2; exit 2; }

work=$(mktemp -d "${TMPDIR:-/tmp}/outputs-identical.XXXXXX")
cleanup() {
  if [ -n "${rev_tree:-}" ]; then git -C "$repo" worktree remove --force "$rev_tree" || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

# outputs BIN STUDY DIR: everything the guard compares, written into DIR.
outputs() {
  local bin=$1 study_file=$2 dir=$3
  mkdir -p "$dir"
  "$bin" "$study_file" --out "$dir/run" --no-cache --quiet >/dev/null || {
    local rc=$?
    # 1 = done, no feasible design: still a complete output to compare.
    [ "$rc" -eq 1 ] || { echo "main job failed ($bin, exit $rc)" >&2; exit 2; }
  }
  "$bin" statics "$study_file" >"$dir/run/statics.txt" || { echo "statics failed ($bin)" >&2; exit 2; }
  "$bin" statics "$study_file" --json >"$dir/run/statics.json" || { echo "statics --json failed ($bin)" >&2; exit 2; }
}

build_here() {
  cargo build --release --bin optimize --quiet || { echo "build of the working tree failed" >&2; exit 2; }
  # The binary lands where cargo puts it: `CARGO_TARGET_DIR` when set (a shared machine's
  # per-engineer target folder), else the checkout's `target/`.
  echo "${CARGO_TARGET_DIR:-$repo/target}/release/optimize"
}

case "$mode" in
  record)
    bin=$(build_here)
    outputs "$bin" "$study" "$work/rec"
    rm -rf "$ref"
    mkdir -p "$(dirname "$ref")"
    cp -r "$work/rec/run" "$ref"
    echo "recorded the outputs of $(git rev-parse --short HEAD)$(git diff --quiet HEAD || echo '+changes') in $ref"
    exit 0
    ;;
  against)
    [ -d "$ref" ] || { echo "no reference folder $ref (record one with --record)" >&2; exit 2; }
    reference=$ref
    ;;
  rev)
    rev_tree="$work/rev"
    git -C "$repo" worktree add --detach --quiet "$rev_tree" "$ref"
    (cd "$rev_tree" && CARGO_TARGET_DIR="$repo/target/guard-rev" cargo build --release --bin optimize --quiet) ||
      { echo "build of $ref failed" >&2; exit 2; }
    outputs "$repo/target/guard-rev/release/optimize" "$rev_tree/$study" "$work/ref"
    reference="$work/ref/run"
    ;;
esac

bin=$(build_here)
outputs "$bin" "$study" "$work/now"

# Remove the deliberately changed fields from both sides' copies, one entry after the other
# on the same copy (so that several entries of one file all apply).
for entry in "${IGNORED[@]+"${IGNORED[@]}"}"; do
  file=${entry%%:*}
  path=${entry#*:}
  for side in ref now; do
    if [ "$side" = ref ]; then src="$reference/$file"; else src="$work/now/run/$file"; fi
    copy="$work/${side}_filtered/$file"
    if [ ! -f "$copy" ]; then
      mkdir -p "$(dirname "$copy")"
      cp "$src" "$copy"
    fi
    jq --indent 2 "del($path)" "$copy" >"$copy.next"
    mv "$copy.next" "$copy"
  done
done

status=0
compared=0
while IFS= read -r rel; do
  compared=$((compared + 1))
  a="$reference/$rel"
  b="$work/now/run/$rel"
  if [ ! -f "$b" ]; then
    echo "missing now: $rel"
    status=1
    continue
  fi
  ignored_here=0
  for entry in "${IGNORED[@]+"${IGNORED[@]}"}"; do
    [ "${entry%%:*}" = "$rel" ] && ignored_here=1
  done
  if [ "$ignored_here" = 1 ]; then
    a="$work/ref_filtered/$rel"
    b="$work/now_filtered/$rel"
  fi
  if ! cmp -s "$a" "$b"; then
    echo "differs: $rel"
    case "$rel" in
      *.parquet) ;;
      *) diff "$a" "$b" | head -20 ;;
    esac
    status=1
  fi
done < <(cd "$reference" && find . -type f | sed 's|^\./||' | sort)
while IFS= read -r rel; do
  [ -f "$reference/$rel" ] || { echo "new file now: $rel"; status=1; }
done < <(cd "$work/now/run" && find . -type f | sed 's|^\./||' | sort)

if [ "$status" = 0 ]; then
  echo "identical: $compared files of $study (ignored fields: ${IGNORED[*]:-none})"
fi
exit "$status"
