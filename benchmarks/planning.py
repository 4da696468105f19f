"""Planning latency of the search loop per look, by selection, on the example house.

    python benchmarks/planning.py

Times every SearchLoop.plan() call of whole simulated searches (18 placements x 3 seeds, house
protocol, from the first room's entrance) and reports the mean time per look and per episode. The
reference is `paper` (eq. 7-9, which plans once per viewpoint and looks at several segments); the
ratios say what the rate selection's one-look-at-a-time planning costs on top, in the same run,
and what the lookahead planner (`paper+ahead`, horizon 3, beam 8, 12 shortlisted looks) costs
beside the rate selection it extends. A look costs 20 s of robot time: one decision may take 0.5 s
(the max column).
"""

import os

# as the CLI does (cli/main.py): one BLAS thread, set before numpy loads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main():
    import os

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    from objsearch.benchmark import parse_strategy
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.search import SearchLoop
    from objsearch.simulation import load_placements, run_episode
    from objsearch.world import load_world

    world = load_world(ROOT / "examples/small_house/world.yaml")
    priors = load_priors(ROOT / "priors/default.json")
    config, robot, _ = load_profile(ROOT / "examples/small_house/profile.yaml")
    placements = load_placements(ROOT / "examples/small_house/targets.yaml")
    plan = SearchLoop.plan
    spent = []

    def timed(self, *a, **k):
        t = time.perf_counter()
        try:
            return plan(self, *a, **k)
        finally:
            spent.append(time.perf_counter() - t)

    SearchLoop.plan = timed
    rows = {}
    try:
        for strategy in ("paper", "paper+rate", "paper+ahead", "paper+joint", "paper+ahead+joint"):
            base, cfg = parse_strategy(strategy, config)
            spent.clear()
            looks = episodes = 0
            t0 = time.perf_counter()
            for pl in placements:
                for seed in range(3):
                    rec = run_episode(world, priors, pl, cfg, strategy=base, seed=seed, robot=robot)
                    looks += rec["segments"]
                    episodes += 1
            wall = time.perf_counter() - t0
            rows[strategy] = (sum(spent) / looks, sum(spent) / episodes, np.percentile(spent, 95), max(spent),
                              wall / episodes)
    finally:
        SearchLoop.plan = plan
    ref = rows["paper"][0]
    rate = rows["paper+rate"][0]
    for strategy, (per_look, per_episode, p95, worst, wall) in rows.items():
        print(f"{strategy:18s} planning {per_look * 1000:6.1f} ms per look ({per_look / ref:4.1f}x paper's, "
              f"{per_look / rate:4.1f}x paper+rate's), {per_episode:5.2f} s per episode, one plan(): p95 "
              f"{p95 * 1000:6.1f} ms, max {worst * 1000:6.1f} ms; whole simulated episode {wall:5.2f} s")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
