"""pymoo's NSGA-II over studies/extended.toml, through the `sprag` package (no subprocess).

Notebook-style: each block below is a cell. Run it from the checkout with the package and pymoo
installed (`pip install ./python pymoo`):

    python python/examples/nsga2_extended.py                 # 40 designs x 15 generations
    python python/examples/nsga2_extended.py --pop 8 --gen 2 # a quick look

The design variables follow the study's space (extended.toml is sector-symmetric, five slots
per sector, three sectors, at most two long types): per slot of a sector, long or short (0/1)
and which of the two long types (0/1), then the two types' Δ, integers in micrometres on the
study's 0.001 mm grid. A design with no long sprag is outside the space: it is not simulated
and breaks the constraint. Every other design goes through `sprag.evaluate`, one call per generation: the study's
static screening, its evaluation cache (so a re-run or a design seen before costs nothing) and
its thread pool. Objectives are the study's declared ones (minimised); the constraint is the
worst of the study's constraint margins (a margin < 0 fails), so pymoo's feasibility-first
ranking follows the same checks as `optimize`. An infeasible or failed design gets a large
finite objective value (pymoo ranks it by its constraint violation first; the value is never
compared with a real one).

What this script assumes: the Δ grid and the type names come from the study (`sprag.statics`);
the sector shape (`--per-sector 5 --sectors 3`, extended.toml's) is checked against the study by
parsing a design before the search starts. It prints the front it found; the declared rule's
pick over the whole space is what `optimize studies/extended.toml` reports.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.repair.rounding import RoundingRepair
from pymoo.operators.sampling.rnd import IntegerRandomSampling
from pymoo.optimize import minimize

import sprag

REPO = Path(__file__).resolve().parents[2]
PENALTY = 1e9  # objective value of a design with no objectives (see the module docs)

# %% The study and its design space.


def long_types(study: sprag.Study) -> dict[int, str]:
    """The study's long types by Δ in µm (its grid, with A-E under their own names)."""
    statics = sprag.statics(study)
    return {round(t["difference_mm"] * 1000): t["name"] for t in statics["types"] if t["difference_mm"] > 0}


def spec_of(x: np.ndarray, names: dict[int, str], per_sector: int, sectors: int) -> str | None:
    """The SPEC of one variable vector (`[long?] * per_sector + [second type?] * per_sector +
    [Δ1 µm, Δ2 µm]`), or None for a design outside the study's space (no long sprag, a Δ off
    the grid)."""
    v = [int(round(float(e))) for e in x]
    long, second, deltas = v[:per_sector], v[per_sector : 2 * per_sector], v[2 * per_sector :]
    slots: dict[str, list[int]] = {}
    for j in range(per_sector):
        if not long[j]:
            continue
        um = deltas[second[j]]
        if um not in names:
            return None
        for s in range(sectors):
            slots.setdefault(names[um], []).append(s * per_sector + j)
    if not slots:
        return None
    return "+".join(f"{t}@{','.join(map(str, sorted(v)))}" for t, v in sorted(slots.items()))


# %% The problem pymoo sees: a generation is one `sprag.evaluate` batch.


class SpragProblem(Problem):
    def __init__(self, study: sprag.Study, per_sector: int, sectors: int, cache_dir: Path | None, jobs: int):
        self.study, self.cache_dir, self.jobs = study, cache_dir, jobs
        self.names, self.per_sector, self.sectors = long_types(study), per_sector, sectors
        top = max(self.names)
        probe = spec_of(np.array([1] + [0] * (2 * per_sector - 1) + [top, top]), self.names, per_sector, sectors)
        study.design(probe)  # raises SpecError when the sector shape does not fit the study
        self.objectives = study.objectives
        self.evaluated: dict[str, dict] = {}
        low = [0] * (2 * per_sector) + [min(self.names)] * 2
        high = [1] * (2 * per_sector) + [top] * 2
        # One constraint: minus the study's worst margin (<= 0 passes); 1 outside the space.
        super().__init__(n_var=len(low), n_obj=len(self.objectives), n_ieq_constr=1, xl=low, xu=high, vtype=int)

    def _evaluate(self, X, out, *args, **kwargs):
        specs = [spec_of(x, self.names, self.per_sector, self.sectors) for x in X]
        todo = sorted({s for s in specs if s is not None})
        for answer in sprag.evaluate(self.study, todo, cache_dir=self.cache_dir, jobs=self.jobs):
            self.evaluated[answer["explicit"]] = answer
        F, G = [], []
        for spec in specs:
            answer = self.evaluated.get(spec) if spec else None
            if answer is None:
                F.append([PENALTY] * self.n_obj)
                G.append(1.0)  # outside the study's space
                continue
            margins = [m["margin"] for m in answer["margins"].values()]
            worst = min(margins) if margins else -1.0
            objectives = answer["objectives"] or {}
            F.append([objectives.get(name, PENALTY) for name in self.objectives])
            G.append(1.0 if answer["failure"] else -worst)
        out["F"], out["G"] = np.array(F, dtype=float), np.array(G, dtype=float)


# %% Run NSGA-II and print the front.


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--study", type=Path, default=REPO / "studies" / "extended.toml")
    p.add_argument("--pop", type=int, default=40, help="population size")
    p.add_argument("--gen", type=int, default=15, help="generations")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--per-sector", type=int, default=5, help="slots per sector (extended.toml: 5)")
    p.add_argument("--sectors", type=int, default=3, help="sectors (extended.toml: 3)")
    p.add_argument("--jobs", type=int, default=0, help="parallel evaluations (0: one per core)")
    p.add_argument("--cache-dir", type=Path, default=None, help="evaluation cache (default: the CLI's)")
    a = p.parse_args(argv)

    study = sprag.load_study(a.study)
    problem = SpragProblem(study, a.per_sector, a.sectors, a.cache_dir, a.jobs)
    algorithm = NSGA2(
        pop_size=a.pop,
        sampling=IntegerRandomSampling(),
        crossover=SBX(prob=0.9, eta=15, vtype=float, repair=RoundingRepair()),
        mutation=PM(eta=20, vtype=float, repair=RoundingRepair()),
        eliminate_duplicates=True,
    )
    result = minimize(problem, algorithm, ("n_gen", a.gen), seed=a.seed, verbose=False)

    print(f"{study.name}: NSGA-II, population {a.pop}, {a.gen} generations, seed {a.seed}: "
          f"{len(problem.evaluated)} distinct designs evaluated")
    if result.X is None or result.F is None or len(np.atleast_2d(result.F)) == 0 or result.CV is None:
        print("no feasible design found")
        return 1
    # Several variable vectors name one design (a type choice on a short slot): one row each.
    front = sorted({
        spec_of(x, problem.names, problem.per_sector, problem.sectors): tuple(f)
        for x, f, cv in zip(np.atleast_2d(result.X), np.atleast_2d(result.F), np.atleast_1d(result.CV.ravel()))
        if cv <= 0 and all(math.isfinite(v) and v < PENALTY for v in f)
    }.items(), key=lambda item: item[1])
    print("front (" + ", ".join(study.objectives) + "):")
    for spec, f in front:
        print("  " + "  ".join(f"{v:.6g}" for v in f) + f"  {spec}")
    return 0 if front else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
