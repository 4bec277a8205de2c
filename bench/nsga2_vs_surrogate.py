#!/usr/bin/env python3
"""Side-by-side search efficiency: exhaustive (where feasible), pymoo NSGA-II driven through
`optimize evaluate` (streaming JSON lines, one design per line), and the surrogate search
(ParEGO and EHVI, through the `search` example of the optimizer crate), on the studies
extended, graded and asymmetric. Outside CI; see bench/README.md.

Install (once):  python3 -m pip install -r bench/requirements.txt     (pymoo==0.6.2)
Build (once):    cargo build --release && cargo build --release -p optimizer --example search
Run:             python3 bench/nsga2_vs_surrogate.py [--seeds 1-5] [--studies extended,graded,asymmetric]

For every study it prints a table: per strategy, the unique simulations needed to reach 95 % and
99 % of the reference front's hypervolume (median and range over the seeds; "-" if never
reached), the final hypervolume share, the wall time to 99 % (the search's elapsed time when
the simulation that reached it was done: for the surrogate the end of its batch, from the
`search` example's per-iteration clock; for NSGA-II the answer of `optimize evaluate`), the
whole run's wall time and the peak memory (RSS of the searching process: the `search` example,
or the `optimize evaluate` server for NSGA-II). The reference
front is the exhaustive one where the space can be enumerated (extended), else the best front
of every run of the table together with a long NSGA-II run (stated in the output), optionally
checked for local completeness (`--check-reference`: every design one variable away from a
front design simulated and joined). The
hypervolume reference point is derived as the optimizer does (worst + 10 % per objective) from
the feasible designs of the exhaustive run, or of every run together.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OPTIMIZE = os.path.join(ROOT, "target", "release", "optimize")
SEARCH = os.path.join(ROOT, "target", "release", "examples", "search")
INF = float("inf")


# ---------------------------------------------------------------- encodings for NSGA-II


def type_name(um):
    """Name of the long type with Δ = um µm in these studies (A-E keep their names)."""
    named = {5: "A", 10: "B", 15: "C", 20: "D", 25: "E"}
    return named.get(um, f"d{um}")


def spec(assign):
    """Explicit SPEC from {type: [slots]}."""
    parts = [f"{t}@{','.join(str(s) for s in sorted(v))}" for t, v in sorted(assign.items()) if v]
    return "+".join(parts) if parts else "baseline"


def extended_design(x):
    # x = [ta, tb, s0..s4]: types (Δ = t+1 µm), per slot of a sector 0 short / 1 ta / 2 tb.
    ta, tb = int(x[0]) + 1, int(x[1]) + 1
    assign = {}
    for j in range(5):
        v = int(x[2 + j])
        if v:
            t = type_name(ta if v == 1 else tb)
            assign.setdefault(t, []).extend(k * 5 + j for k in range(3))
    return spec(assign), True


def graded_design(x):
    # x = [Δ0..Δ4] in µm per slot of a sector (0 short).
    assign = {}
    for j in range(5):
        if int(x[j]):
            assign.setdefault(type_name(int(x[j])), []).extend(k * 5 + j for k in range(3))
    return spec(assign), True


def asymmetric_design(x):
    # x = 12 levels (0 short, 1-5 = A-E) for slots 1-4 of sectors 0-2; 1-4 long per sector.
    assign, ok = {}, True
    for k in range(3):
        levels = [int(v) for v in x[4 * k: 4 * k + 4]]
        ok &= 1 <= sum(1 for v in levels if v) <= 4
        for j, v in enumerate(levels):
            if v:
                assign.setdefault("ABCDE"[v - 1], []).append(k * 5 + 1 + j)
    return spec(assign), ok


def spec_slots(spec):
    """{slot: Δ in µm} of an explicit SPEC (the inverse of `spec`)."""
    named = {"A": 5, "B": 10, "C": 15, "D": 20, "E": 25}
    out = {}
    if spec == "baseline":
        return out
    for part in spec.split("+"):
        t, _, slots = part.partition("@")
        um = named[t] if t in named else int(t[1:])
        for sl in slots.split(","):
            out[int(sl)] = um
    return out


def graded_point(spec):
    """The NSGA-II point of a graded design (sector 0's Δ per slot), None if not in the space."""
    sl = spec_slots(spec)
    x = [sl.get(j, 0) for j in range(5)]
    return x if spec_slots(graded_design(x)[0]) == sl else None


def asymmetric_point(spec):
    """The NSGA-II point of an asymmetric design, None if not in the space."""
    sl = spec_slots(spec)
    x = [sl.get(k * 5 + 1 + j, 0) // 5 for k in range(3) for j in range(4)]
    return x if spec_slots(asymmetric_design(x)[0]) == sl else None


# name: (study, lower and upper bounds of the NSGA-II variables, decode, enumerable, encode or
# None (the reference check needs it; extended's reference is exhaustive)).
STUDIES = {
    "extended": ("studies/extended.toml", [0, 0, 0, 0, 0, 0, 0], [29, 29, 2, 2, 2, 2, 2], extended_design, True,
                 None),
    "graded": ("studies/graded.toml", [0] * 5, [30] * 5, graded_design, False, graded_point),
    "asymmetric": ("studies/asymmetric.toml", [0] * 12, [5] * 12, asymmetric_design, False, asymmetric_point),
}


# ---------------------------------------------------------------- hypervolume


def front(points):
    pts = sorted(set(points))
    out, best = [], INF
    for p in pts:
        if p[1] < best:
            out.append(p)
            best = p[1]
    return out


def hv(points, ref):
    f = [p for p in front(points) if p[0] < ref[0] and p[1] < ref[1]]
    total, prev = 0.0, ref[1]
    for p in f:  # ascending f1, descending f2
        total += (ref[0] - p[0]) * (prev - p[1])
        prev = p[1]
    return total


def ref_point(points, margin=0.1):
    out = []
    for j in range(2):
        vals = [p[j] for p in points]
        w, b = max(vals), min(vals)
        off = margin * max(abs(w), w - b)
        out.append(w + off if off > 0 else w + 1.0)
    return out


def time_to(run, n):
    """Elapsed search time at the n-th simulation of `run` (None if not reached or not timed)."""
    times = run.get("times")
    if n is None or not times or times[n - 1] is None:
        return None
    return times[n - 1]


def fmt_seconds(vals):
    got = [v for v in vals if v is not None]
    return f"{statistics.median(got):.1f}" if got else "-"


def sims_to(seq, ref, target):
    """Simulations until the feasible front of `seq` (ordered (feasible, point) per simulation)
    reaches `target` hypervolume; None if never."""
    pts = []
    for n, (ok, p) in enumerate(seq, 1):
        if ok:
            pts.append(p)
            if hv(pts, ref) >= target:
                return n
    return None


# ---------------------------------------------------------------- runs


def timed(cmd):
    """Runs cmd under /usr/bin/time; returns (stdout, wall s, peak RSS MB)."""
    t0 = time.time()
    p = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.time() - t0
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stderr}")
    return p.stdout, wall, int(p.stderr.strip().splitlines()[-1]) / 1024


def rust_search(study, strategy, seed=1, acquisition="parego"):
    out, wall, mb = timed([SEARCH, study, "--strategy", strategy, "--seed", str(seed), "--acquisition", acquisition])
    j = json.loads(out)
    # In simulation order; a failed simulation (no objectives) counts where it happened.
    seq = [(e[2], tuple(e[3]) if e[3] is not None else None) for e in j["evaluations"]]
    # The search's elapsed time when each simulation's batch was done (`search` example).
    times = [e[4] if len(e) > 4 else None for e in j["evaluations"]]
    designs = [e[0] for e in j["evaluations"]]
    return {"seq": seq, "times": times, "designs": designs, "wall": wall, "mb": mb, "search_wall": j["search_wall_s"]}


def outcome(answer):
    """One `optimize evaluate` answer read as (simulated, feasible, point): a screened design was
    not simulated; a failed simulation has no point."""
    if answer.get("source") != "simulated":
        return False, False, None
    o = answer.get("objectives")
    pt = (o["peak_accel_rad_s2"], o["engagement_time_s"]) if o else None
    return True, bool(answer["feasible"]) and pt is not None, pt


class Evaluate:
    """A streaming `optimize evaluate` server: one design per line in, one answer per line out."""

    def __init__(self, study):
        self.p = subprocess.Popen([OPTIMIZE, "evaluate", study, "--no-cache", "--jobs", "1"], cwd=ROOT,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def ask(self, design):
        self.p.stdin.write(json.dumps({"design": design}) + "\n")
        self.p.stdin.flush()
        return json.loads(self.p.stdout.readline())

    def close(self):
        """Ends the server; returns its peak RSS in MB (VmHWM, read before it exits)."""
        peak = 0.0
        try:
            with open(f"/proc/{self.p.pid}/status") as f:
                for line in f:
                    if line.startswith("VmHWM:"):
                        peak = int(line.split()[1]) / 1024
        except OSError:
            pass
        self.p.stdin.close()
        self.p.wait()
        return peak


def nsga2(study, lo, hi, decode, seed, max_sims):
    import numpy as np
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.repair.rounding import RoundingRepair
    from pymoo.operators.sampling.rnd import IntegerRandomSampling

    problem = Problem(n_var=len(lo), n_obj=2, n_ieq_constr=1, xl=np.array(lo), xu=np.array(hi), vtype=int)
    algo = NSGA2(pop_size=40, sampling=IntegerRandomSampling(),
                 crossover=SBX(prob=1.0, eta=3.0, vtype=float, repair=RoundingRepair()),
                 mutation=PM(eta=3.0, vtype=float, repair=RoundingRepair()), eliminate_duplicates=True)
    algo.setup(problem, termination=("n_gen", 100000), seed=seed, verbose=False)
    server = Evaluate(study)
    known, seq, times, designs = {}, [], [], []
    t0 = time.time()
    while len(seq) < max_sims:
        pop = algo.ask()
        F, G = [], []
        for x in pop.get("X"):
            d, in_space = decode(np.round(x).astype(int))
            if d not in known:
                if not in_space:
                    known[d] = (False, None)
                else:
                    simulated, ok, pt = outcome(server.ask(d))
                    if not simulated:  # screened: no simulation
                        known[d] = (False, None)
                    else:
                        known[d] = (ok, pt)
                        seq.append(known[d])
                        designs.append(d)
                        times.append(time.time() - t0)
            ok, pt = known[d]
            F.append(pt if pt is not None else (1e12, 1e12))
            G.append([0.0 if ok else 1.0])
        pop.set("F", np.array(F, dtype=float))
        pop.set("G", np.array(G, dtype=float))
        algo.tell(infills=pop)
    wall = time.time() - t0
    mb = server.close()
    return {"seq": seq, "times": times, "designs": designs, "wall": wall, "mb": mb}


# ---------------------------------------------------------------- reference check


def check_reference(study, lo, hi, decode, encode, known, extra, rp_of, max_rounds):
    """Local completeness of a reference front that is not exhaustive: simulates every design one
    variable away (any other level) from each design on the front, joins them, and repeats on the
    front's new designs, up to `max_rounds` rounds or until no design on the front is left
    unexpanded. `known` maps design -> point (None when infeasible or failed) for every design
    already simulated; it is extended in place. `extra` are reference points without a known
    design (they count in the front, nothing is expanded from them). `rp_of(points)` is the
    table's reference point. Returns (simulations, rounds, hypervolume before and after, both
    under the reference point of the front before); prints one line per round."""
    pts_of = lambda: [p for p in known.values() if p is not None] + extra
    rp = rp_of(pts_of())
    before = hv(pts_of(), rp)
    expanded, sims, rounds = set(), 0, 0
    for rounds in range(1, max_rounds + 1):
        on_front = set(front(pts_of()))
        todo = [d for d, p in known.items() if p is not None and p in on_front and d not in expanded]
        if not todo:
            rounds -= 1
            break
        batch, queued = [], set()
        for d in todo:
            expanded.add(d)
            x = encode(d)
            if x is None:
                continue
            for v in range(len(x)):
                for level in range(lo[v], hi[v] + 1):
                    if level == x[v]:
                        continue
                    y = list(x)
                    y[v] = level
                    nd, in_space = decode(y)
                    if in_space and nd not in known and nd not in queued:
                        queued.add(nd)
                        batch.append(nd)
        # One batched `optimize evaluate` per round, on both cores (answers in input order).
        p = subprocess.run([OPTIMIZE, "evaluate", study, "--no-cache", "--jobs", "2", "--batch", "256"], cwd=ROOT,
                           input="".join(json.dumps({"design": d}) + "\n" for d in batch), capture_output=True,
                           text=True)
        if p.returncode != 0:
            sys.exit(f"reference check: optimize evaluate failed\n{p.stderr}")
        answers = [json.loads(line) for line in p.stdout.splitlines() if line.strip()]
        if len(answers) != len(batch):
            sys.exit(f"reference check: {len(batch)} designs sent, {len(answers)} answers")
        for nd, a in zip(batch, answers):
            simulated, ok, pt = outcome(a)
            sims += simulated
            known[nd] = pt if ok else None
        print(f"  reference check round {rounds}: {len(todo)} front designs expanded, {sims} simulations so far, "
              f"hypervolume {hv(pts_of(), rp) / before * 100:.3f} % of the unchecked reference", file=sys.stderr)
    return sims, rounds, before, hv(pts_of(), rp)


# ---------------------------------------------------------------- table


def fmt_counts(vals):
    got = [v for v in vals if v is not None]
    if not got:
        return "-"
    med = statistics.median(got)
    miss = len(vals) - len(got)
    s = f"{med:.0f} ({min(got)}-{max(got)})"
    return s + (f", {miss} of {len(vals)} never" if miss else "")


def table(name, study, runs, ref_pts, ref_note, reference, seeds, long_seq):
    """Prints one study's table; returns its JSON record. `runs` maps strategy -> runs (dicts
    with seq, wall, mb), `ref_pts` are the reference front's candidate points."""
    rp = ref_point(front(ref_pts) if reference == "front" else ref_pts)
    hv_ref = hv(ref_pts, rp)
    print(f"\n### {name} ({study})\n\n{ref_note}; hypervolume reference point ({reference}) {rp[0]:.6g}, {rp[1]:.6g}; "
          f"seeds {seeds[0]}-{seeds[-1]}\n")
    print("| strategy | runs | simulations to 95 % | to 99 % | final HV share | wall s to 99 % (median) "
          "| wall s (median) | peak MB (median) |")
    print("|---|---|---|---|---|---|---|---|")
    rows = {}
    for strat, rs in runs.items():
        if strat == "exhaustive":  # one batch: the front is known only once all are simulated
            t95 = t99 = [len(r["seq"]) for r in rs]
        else:
            t95 = [sims_to(r["seq"], rp, 0.95 * hv_ref) for r in rs]
            t99 = [sims_to(r["seq"], rp, 0.99 * hv_ref) for r in rs]
        w99 = [time_to(r, n) for r, n in zip(rs, t99)]
        share = [hv([p for ok, p in r["seq"] if ok], rp) / hv_ref for r in rs]
        sims = [len(r["seq"]) for r in rs]
        walls = [r["wall"] for r in rs]
        mbs = [r["mb"] for r in rs]
        print(f"| {strat} | {len(rs)} | {fmt_counts(t95)} | {fmt_counts(t99)} | "
              f"{statistics.median(share) * 100:.2f} % ({min(share) * 100:.2f}-{max(share) * 100:.2f}) | "
              f"{fmt_seconds(w99)} | {statistics.median(walls):.1f} | {statistics.median(mbs):.0f} |")
        rows[strat] = {"to95": t95, "to99": t99, "share": share, "simulations": sims, "wall_s": walls,
                       "wall_s_to99": w99, "peak_mb": mbs, "sequences": [r["seq"] for r in rs],
                       "times": [r.get("times") for r in rs]}
    sys.stdout.flush()
    return {"study": study, "seeds": seeds, "reference": ref_note, "reference_point": rp, "hv_ref": hv_ref,
            "long_sequence": long_seq, "rows": rows}


def from_json(path, reference):
    """Re-prints the tables of a saved `--json` report (no run) under `reference`."""
    with open(path) as f:
        saved = json.load(f)
    for name, rec in saved.items():
        runs = {strat: [{"seq": [(ok, tuple(p) if p else None) for ok, p in seq], "times": t, "wall": w, "mb": m}
                        for seq, t, w, m in zip(row["sequences"], row.get("times") or [None] * len(row["sequences"]),
                                                row["wall_s"], row["peak_mb"])]
                for strat, row in rec["rows"].items()}
        long_seq = [(ok, tuple(p) if p else None) for ok, p in rec.get("long_sequence") or []]
        ref_pts = [p for rs in runs.values() for r in rs for ok, p in r["seq"] if ok] + [p for ok, p in long_seq if ok]
        checked = rec.get("reference_check") or {}
        ref_pts += [tuple(p) for p in checked.get("points") or []]
        note = rec["reference"] + ("" if long_seq or "exhaustive" in runs else
                                   " (this report did not keep the long run's sequence: the reference front here is the table's runs only)")
        seeds = rec.get("seeds") or list(range(1, max(len(rs) for rs in runs.values()) + 1))
        table(name, rec.get("study", name), runs, ref_pts, note, reference, seeds, rec.get("long_sequence"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-5")
    ap.add_argument("--studies", default="extended,graded,asymmetric")
    ap.add_argument("--nsga2-sims", type=int, default=1500, help="NSGA-II simulations per seed")
    ap.add_argument("--long-nsga2-sims", type=int, default=4000, help="the reference NSGA-II run (non-enumerable studies)")
    ap.add_argument("--json", default=None, help="also write every run's figures and simulation sequences here")
    ap.add_argument("--from-json", default=None, metavar="FILE",
                    help="run nothing: re-print the tables of a report saved with --json (e.g. under another --reference)")
    ap.add_argument("--strategies", default="exhaustive,nsga2,parego,ehvi",
                    help="which to run (comma list of exhaustive, nsga2, parego, ehvi; exhaustive on extended only)")
    ap.add_argument("--reference-from", action="append", default=None, metavar="FILE",
                    help="join the reference front with every design of a report saved with --json (its runs, "
                         "long NSGA-II run and reference check) instead of running a new long NSGA-II run: e.g. more "
                         "seeds of one strategy; may be given more than once (every report is joined)")
    ap.add_argument("--reference", choices=["feasible", "front"], default="feasible",
                    help="hypervolume reference point: worst + 10 %% over every feasible design of the reference "
                         "(as the optimizer's summary; default), or over the reference front's points only")
    ap.add_argument("--check-reference", type=int, default=0, metavar="ROUNDS",
                    help="(studies that cannot be enumerated) check the reference front for local completeness "
                         "before the table: simulate every design one variable away from each front design, "
                         "up to ROUNDS rounds of expanding the front's new designs; the simulated designs join the "
                         "reference (default 0: no check)")
    a = ap.parse_args()
    if a.from_json:
        from_json(a.from_json, a.reference)
        return
    lo_s, _, hi_s = a.seeds.partition("-")
    seeds = list(range(int(lo_s), int(hi_s or lo_s) + 1))
    chosen = set(a.strategies.split(","))
    unknown = chosen - {"exhaustive", "nsga2", "parego", "ehvi"}
    if unknown:
        sys.exit(f"--strategies: unknown {', '.join(sorted(unknown))}")
    saved = None
    if a.reference_from:
        saved = []
        for path in a.reference_from:
            with open(path) as f:
                saved.append(json.load(f))
    report = {}
    for name in a.studies.split(","):
        study, lo, hi, decode, enumerable, encode = STUDIES[name]
        runs = {}
        if enumerable and ("exhaustive" in chosen or not saved):
            runs["exhaustive"] = [rust_search(study, "exhaustive")]
        if "nsga2" in chosen:
            runs["NSGA-II (pop 40)"] = [nsga2(study, lo, hi, decode, s, a.nsga2_sims) for s in seeds]
        if "parego" in chosen:
            runs["surrogate ParEGO"] = [rust_search(study, "surrogate", s, "parego") for s in seeds]
        if "ehvi" in chosen:
            runs["surrogate EHVI"] = [rust_search(study, "surrogate", s, "ehvi") for s in seeds]
        long_seq = None
        if saved is not None:
            old = []
            for path, rep in zip(a.reference_from, saved):
                if name not in rep:
                    sys.exit(f"--reference-from {path}: no study {name} in it")
                rec = rep[name]
                old += [p for row in rec["rows"].values() for seq in row["sequences"] for ok, p in seq if ok]
                old += [p for ok, p in rec.get("long_sequence") or [] if ok]
                old += (rec.get("reference_check") or {}).get("points") or []
            ref_pts = [tuple(p) for p in old] + [p for r in sum(runs.values(), []) for ok, p in r["seq"] if ok]
            ref_note = (f"reference front: every design of {', '.join(a.reference_from)} (runs, long NSGA-II run, "
                        f"reference check) together with the runs below")
        elif enumerable:
            ref_pts = [p for ok, p in runs["exhaustive"][0]["seq"] if ok]
            ref_note = "reference front: the exhaustive search (every candidate simulated)"
        else:
            long = nsga2(study, lo, hi, decode, 1000, a.long_nsga2_sims)
            long_seq = long["seq"]
            ref_pts = [p for r in sum(runs.values(), []) + [long] for ok, p in r["seq"] if ok]
            ref_note = (f"reference front: the best front of every run below together with a long NSGA-II run "
                        f"(seed 1000, {len(long['seq'])} simulations); the space cannot be enumerated")
        check = None
        if a.check_reference and not enumerable:
            # Every simulated design with its point, from the runs, the long run and the saved report.
            known = {}
            sources = [r for rs in runs.values() for r in rs] + ([long] if long_seq is not None else [])
            for r in sources:
                for d, (ok, p) in zip(r.get("designs") or [], r["seq"]):
                    known[d] = tuple(p) if ok else None
            for rep in saved or []:
                for row in rep[name]["rows"].values():
                    for ds, seq in zip(row.get("designs") or [], row["sequences"]):
                        for d, (ok, p) in zip(ds, seq):
                            known[d] = tuple(p) if ok else None
                for d, (ok, p) in zip(rep[name].get("long_designs") or [], rep[name].get("long_sequence") or []):
                    known[d] = tuple(p) if ok else None
                checked = rep[name].get("reference_check") or {}
                for d, p in zip(checked.get("designs") or [], checked.get("points") or []):
                    known[d] = tuple(p)
            with_design = {p for p in known.values() if p is not None}
            extra = [p for p in ref_pts if p not in with_design]
            without = len(set(front(ref_pts)) - with_design)
            rp_of = (lambda pts: ref_point(front(pts))) if a.reference == "front" else ref_point
            had = set(known)
            sims, rounds, before, after = check_reference(study, lo, hi, decode, encode, known, extra, rp_of,
                                                          a.check_reference)
            found_designs = [d for d in known if d not in had and known[d] is not None]
            found = [known[d] for d in found_designs]
            ref_pts = list(ref_pts) + found
            # The check's feasible points (and their designs, so that a later check can expand them) are
            # kept so that --from-json rebuilds the same reference.
            check = {"simulations": sims, "rounds": rounds, "hv_before": before, "hv_after": after,
                     "front_points_without_design": without, "points": found, "designs": found_designs}
            ref_note += (f"; checked for local completeness (every design one variable away from a front design "
                         f"simulated, {rounds} round(s), {sims} simulations): the front's hypervolume grew by "
                         f"{(after / before - 1) * 100:.3f} %")
            if without:
                ref_note += f" ({without} front points had no known design and were not expanded)"
        elif a.check_reference:
            ref_note += "; --check-reference not run: the reference is the exhaustive front"
        report[name] = table(name, study, runs, ref_pts, ref_note, a.reference, seeds, long_seq)
        report[name]["long_designs"] = long["designs"] if long_seq is not None else None
        report[name]["reference_check"] = check
        for strat, rs in runs.items():
            report[name]["rows"][strat]["designs"] = [r.get("designs") for r in rs]
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
