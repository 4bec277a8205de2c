#!/usr/bin/env python3
"""The engine's table of the source study's designs (baseline, 3-12 sprags of A-E, the mixes
G-J) on studies/slow_connect.toml, beside the study's per-type averages: the figures of the
README's "What the bundled study gives". Runs the release binary (`cargo build --release`
first): `python3 scripts/study_table.py [path/to/optimize]`. Prints Markdown."""
import json
import subprocess
import sys

OPTIMIZE = sys.argv[1] if len(sys.argv) > 1 else "target/release/optimize"
STUDY = "studies/slow_connect.toml"
# The study's per-type averages (reference/long_sprags.toml; E without 3).
STUDY_AVG = {"A": (0.0126, 0.0237, 5233.96), "B": (0.0095, 0.0211, 3947.51),
             "C": (0.0091, 0.0208, 3929.67), "D": (0.0091, 0.0225, 3457.31),
             "E": (0.0084, 0.0194, 3545.20)}
STUDY_BASE = (0.0188, 0.0386, 7673.64)


def run(design):
    out = subprocess.run([OPTIMIZE, "simulate", STUDY, "--design", design, "--json"],
                         check=True, capture_output=True, text=True).stdout
    r = json.loads(out)
    m = r["metrics"]
    return (m["response_time_s"], m["engagement_time_s"], m["peak_outer_accel_rad_s2"],
            r["feasible"], r["reason"] or "")


def pct(v, b):
    return "n/a" if v is None or b is None else f"{100 * (v / b - 1):+.1f} %"


base = run("baseline")
print("| design | t_r (ms) | t_e (ms) | peak (rad/s²) | Δ t_r | Δ t_e | Δ peak | screen |")
print("|---|---|---|---|---|---|---|---|")
print(f"| baseline | {base[0] * 1e3:.2f} | {base[1] * 1e3:.2f} | {base[2]:.0f} | | | | |")
averages = {}
for t in "ABCDE":
    for c in (3, 6, 9, 12):
        r = run(f"{c}{t}")
        if t != "E" or c != 3:
            averages.setdefault(t, []).append(r)
        te = "—" if r[1] is None else f"{r[1] * 1e3:.2f}"
        screen = "passes" if r[3] else r[4].split(":")[1].strip() if ":" in r[4] else r[4]
        print(f"| {c}{t} | {r[0] * 1e3:.2f} | {te} | {r[2]:.0f} | {pct(r[0], base[0])} | "
              f"{pct(r[1], base[1])} | {pct(r[2], base[2])} | {screen} |")
for mix in "GHIJ":
    r = run(mix)
    te = "—" if r[1] is None else f"{r[1] * 1e3:.2f}"
    print(f"| {mix} (B+D) | {r[0] * 1e3:.2f} | {te} | {r[2]:.0f} | {pct(r[0], base[0])} | "
          f"{pct(r[1], base[1])} | {pct(r[2], base[2])} | {'passes' if r[3] else 'fails'} |")
print()
print("| type (avg over the study's counts) | Δ t_r model / study | Δ t_e model / study | Δ peak model / study |")
print("|---|---|---|---|")
for t, rows in averages.items():
    cells = []
    for i in range(3):
        vals = [r[i] for r in rows if r[i] is not None]
        model = sum(vals) / len(vals) / base[i] - 1
        study = STUDY_AVG[t][i] / STUDY_BASE[i] - 1
        cells.append(f"{100 * model:+.1f} / {100 * study:+.1f} %")
    print(f"| {t} | " + " | ".join(cells) + " |")
