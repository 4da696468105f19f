"""Decision latency of the search loop, by planner, on the example house.

    nice -n 5 python benchmarks/planning.py [--seeds 1]

Times every SearchLoop.plan() call (one decision: where to look next) of whole simulated searches
(18 placements x the seeds, house protocol, from the first room's entrance, the tuned profile) and
reports the mean, 95th percentile and max per decision in wall time, the mean and max in this
process's CPU time (on a shared machine the wall time includes waiting for a core), and the one-off
setup (the loop's construction: with `planner.rooms=joint` it builds every room's probability map). The
reference is `utility` (eq. 7-9, which plans once per viewpoint and looks at several segments), measured in
the same run; the ratios say what the rate planner's one-look-at-a-time planning costs on top, and
what the lookahead planner (horizon 3, beam 8, 12 shortlisted looks, at most
`plan_nodes` = 200 sequences and `plan_deadline_s` = 0.3 s per decision) costs beside the rate
planner it extends. A look costs 20 s of robot time: one decision may take 0.5 s (the max
column). The lookahead's nodes per decision and the decisions its deadline cut are counted.
"""

import os

# as the CLI does (cli/main.py): one BLAS thread, set before numpy loads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: label → (planner, --set settings) over the example house's profile
STRATEGIES = {"utility": ("utility", ()), "rate": ("rate", ()), "lookahead": ("lookahead", ()),
              "rate rooms=joint": ("rate", ("planner.rooms=joint",)),
              "lookahead rooms=joint": ("lookahead", ("planner.rooms=joint",))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1)
    args = ap.parse_args()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.search import SearchLoop
    from objsearch.simulation import load_placements, run_episode
    from objsearch.world import load_world

    world = load_world(ROOT / "examples/small_house/world.yaml")
    priors = load_priors(ROOT / "priors/default.json")
    placements = load_placements(ROOT / "examples/small_house/targets.yaml")
    plan, init = SearchLoop.plan, SearchLoop.__init__
    spent, cpu, setup, nodes = [], [], [], []

    def timed(self, *a, **k):
        self.planner.last_plan = None
        t, c = time.perf_counter(), time.process_time()
        try:
            return plan(self, *a, **k)
        finally:
            spent.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            if getattr(self.planner, "last_plan", None) is not None:
                nodes.append(self.planner.last_plan.nodes)

    def timed_init(self, *a, **k):
        t = time.perf_counter()
        try:
            return init(self, *a, **k)
        finally:
            setup.append(time.perf_counter() - t)

    SearchLoop.plan, SearchLoop.__init__ = timed, timed_init
    rows = {}
    try:
        for strategy, (planner, sets) in STRATEGIES.items():
            prof = load_profile(ROOT / "examples/small_house/profile.yaml", sets, planner)
            spent.clear()
            cpu.clear()
            setup.clear()
            nodes.clear()
            cuts = 0
            t0 = time.perf_counter()
            for pl in placements:
                for seed in range(args.seeds):
                    rec = run_episode(world, priors, pl, prof.config, prof.make_planner(), seed=seed, robot=prof.robot)
                    cuts += rec.get("plan_cuts", 0)
            wall = (time.perf_counter() - t0) / (len(placements) * args.seeds)
            rows[strategy] = (np.mean(spent), np.percentile(spent, 95), max(spent), len(spent), np.mean(setup),
                              max(nodes) if nodes else None, cuts, wall, np.mean(cpu), max(cpu))
            print(f"{strategy}: done ({len(spent)} decisions)", flush=True)
    finally:
        SearchLoop.plan, SearchLoop.__init__ = plan, init
    ref, rate = rows["utility"][0], rows["rate"][0]
    for strategy, (mean, p95, worst, n, init_s, most, cuts, wall, cpu_mean, cpu_max) in rows.items():
        extra = f"; lookahead at most {most} nodes, {cuts} deadline cuts" if most is not None else ""
        print(f"{strategy:21s} per decision mean {mean * 1000:6.1f} ms ({mean / ref:4.1f}x utility's, "
              f"{mean / rate:4.1f}x rate's), p95 {p95 * 1000:6.1f} ms, max {worst * 1000:6.1f} ms over {n} "
              f"decisions; CPU mean {cpu_mean * 1000:6.1f} ms, max {cpu_max * 1000:6.1f} ms; setup {init_s * 1000:5.1f} ms; whole simulated episode {wall:5.2f} s{extra}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
