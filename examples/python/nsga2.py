"""NSGA-II (pymoo) over the axle-individual design space through
``tractor_sweep.evaluate``, against the exhaustive sweep's front.

Each generation is one batch of lanes on the chosen backend (the GPU runs the
whole population at once). The variables are continuous powers and gear step
between the design space's bounds, and the machine types and gear count; the
objectives are the config's (mix energy and mix mean throttle by default),
and a design must pass the feasibility rule. The exhaustive sweep of the same
config gives the grid's front; both fronts are compared by hypervolume (the
same normalisation and reference point) and by how many of NSGA-II's designs
the grid's front dominates.

    pip install ".[examples]"
    python examples/python/nsga2.py                    # the default config
    python examples/python/nsga2.py --config examples/python/small.toml --pop 16 --gen 6
"""

import argparse
import sys
import time

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

import tractor_sweep as ts

OBJECTIVES = ("mix_energy_kwh_per_h", "mix_mean_throttle_pct")
MACHINES = ("psm", "im")


def bounds(space):
    """Bounds of the axle-individual designs of the space."""
    rows = [r for r in space.to_pylist() if r["topology"] == "axle_individual"]
    if not rows:
        sys.exit("the config's design space has no axle_individual designs")
    lo = [min(r[k] for r in rows) for k in ("power_front_kw", "power_rear_kw", "gear_step")]
    hi = [max(r[k] for r in rows) for k in ("power_front_kw", "power_rear_kw", "gear_step")]
    return np.array([0, 0, 1, *lo], float), np.array([1, 1, 2, *hi], float)


def designs(x):
    """Rows of the population as designs: machine types and gears rounded."""
    out = []
    for front, rear, gears, pf, pr, step in x:
        gears = int(round(gears))
        out.append({
            "topology": "axle_individual",
            "machine_front": MACHINES[int(round(front))],
            "machine_rear": MACHINES[int(round(rear))],
            "gears": gears,
            "power_front_kw": float(pf),
            "power_rear_kw": float(pr),
            "gear_step": float(step) if gears == 2 else 1.0,
        })
    return out


class Drivetrain(Problem):
    def __init__(self, study, backend, lo, hi):
        super().__init__(n_var=len(lo), n_obj=len(OBJECTIVES), n_ieq_constr=1, xl=lo, xu=hi)
        self.study, self.backend, self.evaluated = study, backend, []

    def _evaluate(self, x, out, *args, **kwargs):
        t = self.study.evaluate(designs(x), backend=self.backend)
        f = np.column_stack([t.column(k).to_numpy(zero_copy_only=False) for k in OBJECTIVES])
        feasible = np.array(t.column("feasible").to_pylist())
        out["F"] = f
        out["G"] = np.where(feasible, -1.0, 1.0)[:, None]
        self.evaluated.append(t)


def front(points):
    return points[NonDominatedSorting().do(points, only_non_dominated_front=True)]


def dominated_share(points, by):
    """Share of `points` some point of `by` dominates (≤ everywhere, < once)."""
    d = [np.any(np.all(by <= p, axis=1) & np.any(by < p, axis=1)) for p in points]
    return float(np.mean(d)) if d else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="config TOML (default: the embedded one)")
    ap.add_argument("--backend", default="auto", choices=["auto", "cpu", "gpu"])
    ap.add_argument("--pop", type=int, default=40, help="population size")
    ap.add_argument("--gen", type=int, default=25, help="generations")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()

    study = ts.Study(a.config)
    lo, hi = bounds(study.space())
    problem = Drivetrain(study, a.backend, lo, hi)
    t0 = time.perf_counter()
    res = minimize(problem, NSGA2(pop_size=a.pop), ("n_gen", a.gen), seed=a.seed, verbose=False)
    t_nsga = time.perf_counter() - t0
    n_eval = sum(t.num_rows for t in problem.evaluated)

    t0 = time.perf_counter()
    grid = study.sweep(backend=a.backend, progress=False)
    t_grid = time.perf_counter() - t0
    rows = [r for r in grid.select(["topology", "feasible", *OBJECTIVES]).to_pylist()
            if r["topology"] == "axle_individual" and r["feasible"]]
    grid_f = front(np.array([[r[k] for k in OBJECTIVES] for r in rows]))
    if res.F is None:
        sys.exit(f"NSGA-II found no feasible design in {n_eval} evaluations")
    nsga_f = front(np.atleast_2d(res.F))

    both = np.vstack([grid_f, nsga_f])
    ideal, nadir = both.min(axis=0), both.max(axis=0)
    ref = np.full(len(OBJECTIVES), 1.1)
    indicator = HV(ref_point=ref)

    def hv(f):  # on the fronts' shared [0, 1] box, reference 1.1: 1 is the whole box
        return indicator((f - ideal) / np.where(nadir > ideal, nadir - ideal, 1.0)) / np.prod(ref)

    print(f"objectives: {', '.join(OBJECTIVES)} (minimised); axle_individual designs")
    print(f"exhaustive sweep: {grid.num_rows} candidates in {t_grid:.1f} s; "
          f"front {len(grid_f)} designs, hypervolume {hv(grid_f):.4f}")
    print(f"NSGA-II: {n_eval} evaluations ({a.pop} × {a.gen}) in {t_nsga:.1f} s; "
          f"front {len(nsga_f)} designs, hypervolume {hv(nsga_f):.4f}")
    print(f"NSGA-II designs the grid's front dominates: {100 * dominated_share(nsga_f, grid_f):.0f} %; "
          f"grid designs NSGA-II's front dominates: {100 * dominated_share(grid_f, nsga_f):.0f} %")
    best = nsga_f[np.argmin(nsga_f[:, 0])]
    print(f"lowest energy: NSGA-II {best[0]:.3f} kWh/h, grid {grid_f[:, 0].min():.3f} kWh/h")


if __name__ == "__main__":
    main()
