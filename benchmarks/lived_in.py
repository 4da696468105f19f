"""A lived-in house: does the memory of past searches (objsearch/memory.py) shorten the next ones?

Each (house, target) gets a seeded sequence of N placements: the first drawn afresh from the generic
distribution (a mapped support chosen by ProcTHOR's placement statistics, P(target | on c), a random
cell of its footprint: ``simulation.sample_placements``), each next one the previous with
probability p_stay, else drawn afresh. The sequence is searched twice with the default profile:
with a memory (search n reads what searches 1..n-1 appended, exactly as ``simulate --memory``
does) and without (the memoryless default). Both arms use seed 0 for every search (the detector's
draws), so a pair differs only by the memory; a memoryless search of a placement seen before is
not run again.

Reported: distance of search k with memory / without, for k = 1, 5, 10, 20, and over searches
2-5, 6-10 and 11-20, as the ratio of sums over houses with a 95 % house-clustered bootstrap
interval.

    python benchmarks/lived_in.py --tune             # the half-life on the tune split's houses
    python benchmarks/lived_in.py                    # the report: example house + test-split houses

An arm is the memory's half-life h, (M4) on or off, and with (M4) its own half-life H
(``--habit-half-lives``; ``inf``: the evidence of whether finds repeat is never forgotten).

Sizes are small so that it runs on one or two loaded cores (see docs/memory.md for the timings).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
P_STAY = (0.0, 0.5, 0.8)
KS = (1, 5, 10, 20)
#: searches averaged together (first, last; from 1): a single search's ratio swings with its placement
WINDOWS = ((2, 5), (6, 10), (11, 20))


def sequence(world, receptacles, target, n, p_stay, seed):
    """N placements of ``target``: the first fresh, each next the previous with probability p_stay."""
    from objsearch.simulation import sample_placements

    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        if out and rng.random() < p_stay:
            out.append(out[-1])
        else:
            out.append(sample_placements(world, receptacles, target, 1, rng)[0])
    return out


def _load(key):
    from objsearch.corpus import default_cache, load_corpus
    from objsearch.world import load_world

    if key == "example":
        return "small_house/world", load_world(ROOT / "examples/small_house/world.yaml")
    split, name = key.split(":", 1)
    spec = next(s for s in load_corpus(ROOT / "corpora/default.yaml").worlds(split) if s.key == name)
    return spec.key, spec.load(default_cache())[0]


def run_task(task):
    """One (house, target, p_stay) sequence: distances with memory for each half-life, and without."""
    from objsearch import memory
    from objsearch.housegen import table
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.simulation import run_episode

    key, target, p_stay, n, arms, seed, known = task
    house, world = _load(key)
    priors, prof = load_priors(None), load_profile("default")
    seq = sequence(world, table()["receptacles"], target, n, p_stay, [seed, int(p_stay * 100)])
    base, cache = [], {}
    for pl in seq if known is None else []:
        if (pl.x, pl.y) not in cache:
            cache[(pl.x, pl.y)] = run_episode(world, priors, pl, prof.config, prof.make_planner(), seed=0,
                                              robot=prof.robot)["distance_m"]
        base.append(cache[(pl.x, pl.y)])
    base = base if known is None else known
    with_memory = {}
    for h, habitual, hh in arms:
        records, dist = [], []
        for i, pl in enumerate(seq):
            hm = memory.for_search(world, priors, target, prof.config, records, house, half_life=h, habitual=habitual,
                                   habit_half_life=hh)
            learned = {}
            r = run_episode(world, priors, pl, prof.config, prof.make_planner(), seed=0, robot=prof.robot,
                            adjust=hm.adjust, learned=learned)
            records.append(memory.record(house, target, f"{i}", learned, time="2026-01-01T00:00:00Z"))
            dist.append(r["distance_m"])
        with_memory[arm_name(h, habitual, hh)] = dist
    return {"key": key, "target": target, "p_stay": p_stay, "seed": seed, "base": base, "memory": with_memory}


def arm_name(h, habitual, habit_half_life=None) -> str:
    """``h=1``, ``h=1, habit`` ((M4) with H = h, as the first runs had it), ``h=1, habit H=inf``."""
    if not habitual:
        return f"h={h:g}"
    return f"h={h:g}, habit" + ("" if habit_half_life is None or habit_half_life == h else f" H={habit_half_life:g}")


def ratios(results, h, ks=KS, n_boot=2000, seed=0):
    """{label: (ratio, lo, hi)} of Σ distance with memory / Σ without, at each search k, houses resampled."""
    from objsearch.benchmark import cluster_bootstrap

    houses = sorted({r["key"] for r in results})
    out = {}
    windows = [(f"search {k}", slice(k - 1, k)) for k in ks] + \
        [(f"searches {a}-{b}", slice(a - 1, b)) for a, b in WINDOWS + ((2, 20),)]
    for label, sl in windows:
        a = np.array([sum(sum(r["memory"][h][sl]) for r in results if r["key"] == k) for k in houses])
        b = np.array([sum(sum(r["base"][sl]) for r in results if r["key"] == k) for k in houses])
        boot = cluster_bootstrap(a, b, n_boot, seed)
        lo, hi = np.nanpercentile(boot, [2.5, 97.5])
        out[label] = (a.sum() / b.sum() if b.sum() > 0 else float("nan"), lo, hi)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tune", action="store_true", help="Set the half-life on the tune split's houses.")
    ap.add_argument("--houses", type=int, default=3, help="Generated houses of the split.")
    ap.add_argument("--targets", default="cup,book")
    ap.add_argument("--searches", type=int, default=20)
    ap.add_argument("--half-lives", default=None,
                    help="Comma-separated half-lives to run [default: 1,4 with --tune, memory.DEFAULT_HALF_LIFE without].")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seeds", default="0",
                    help="Comma-separated sequence seeds: one sequence per (house, target, p_stay, seed) [default: 0].")
    ap.add_argument("--p-stay", default=None, help="Comma-separated p_stay values to run [default: 0,0.5,0.8].")
    ap.add_argument("--save", default=None, help="Also write the per-search distances here (JSON).")
    ap.add_argument("--habit", default="both", choices=["on", "off", "both"],
                    help="(M4), learning how habitual the target is: on, off, or both as two arms.")
    ap.add_argument("--habit-half-lives", default=None,
                    help="Comma-separated half-lives H of (M4)'s habit estimate, one arm each with --habit on "
                         "[default: memory.DEFAULT_HABIT_HALF_LIFE; 'inf': never forget].")
    ap.add_argument("--base", default=None,
                    help="A --save file of an earlier run of the same houses, targets and searches: reuse its "
                         "memoryless distances (the sequences are seeded, so they are the same searches).")
    ap.add_argument("--report", nargs="+", default=None, metavar="SAVED",
                    help="Print the tables of these --save files (merged) and run nothing.")
    a = ap.parse_args()
    if a.report:
        report(load_results(a.report))
        return
    from objsearch import memory
    from objsearch.corpus import load_corpus

    split = "tune" if a.tune else "test"
    keys = [f"{split}:{s.key}" for s in load_corpus(ROOT / "corpora/default.yaml").worlds(split, a.houses)
            if s.generated]
    if not a.tune:
        keys.append("example")
    hls = [float(x) for x in (a.half_lives or ("1,4" if a.tune else str(memory.DEFAULT_HALF_LIFE))).split(",")]
    habits = {"on": [True], "off": [False], "both": [False, True]}[a.habit]
    hhs = [float(x) for x in (a.habit_half_lives or str(memory.DEFAULT_HABIT_HALF_LIFE)).split(",")]
    arms = [(h, b, hh) for h in hls for b in habits for hh in (hhs if b else [None])]
    known = {}
    if a.base:
        import json

        known = {(r["key"], r["target"], r["p_stay"], r.get("seed", 0)): r["base"]
                 for r in json.loads(Path(a.base).read_text())["results"]}
    p_stays = P_STAY if a.p_stay is None else tuple(float(x) for x in a.p_stay.split(","))
    seeds = [int(x) for x in a.seeds.split(",")]
    tasks = [(k, t, p, a.searches, arms, sd, known.get((k, t, p, sd))) for k in keys for t in a.targets.split(",")
             for p in p_stays for sd in seeds]
    t0 = time.time()
    with mp.get_context("fork").Pool(a.jobs) as pool:
        results = []
        for r in pool.imap_unordered(run_task, tasks):
            results.append(r)
            print(f"# {len(results)}/{len(tasks)} {r['key']} {r['target']} p_stay {r['p_stay']}: "
                  f"{time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    if a.save:
        import json

        Path(a.save).write_text(json.dumps({"args": vars(a), "results": results}))
    print(f"{split} split: {len(keys)} houses ({', '.join(k.split(':')[-1] for k in keys)}), targets {a.targets}, "
          f"{a.searches} searches per sequence, one sequence per (house, target, p_stay, seed), seeds {a.seeds}; "
          f"{time.time() - t0:.0f} s "
          f"with {a.jobs} processes\n")
    report(results)


def report(results):
    """The Markdown table of :func:`ratios` for every arm and p_stay, and the memoryless means."""
    head = ["p_stay", "memory"] + [f"search {k}" for k in KS] + [f"searches {a}-{b}" for a, b in WINDOWS + ((2, 20),)]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for arm in dict.fromkeys(k for r in results for k in r["memory"]):
        for p in P_STAY:
            # an arm is read on the sequences that ran it (merged files may hold more seeds for some arms)
            mine = [r for r in results if r["p_stay"] == p and arm in r["memory"]]
            if not mine:
                continue
            rs = ratios(mine, arm)
            print(f"| {p:g} | {arm} | " + " | ".join(f"{v:.2f} [{lo:.2f}, {hi:.2f}]" for v, lo, hi in rs.values()) + " |")
    score = {}
    for arm in dict.fromkeys(k for r in results for k in r["memory"]):
        # the tuning objective: the ratio over every search that had a memory (2-20), averaged over p_stay
        per_p = [ratios([r for r in results if r["p_stay"] == p and arm in r["memory"]], arm, ks=(),
                        n_boot=1)["searches 2-20"][0] for p in P_STAY
                 if any(r["p_stay"] == p and arm in r["memory"] for r in results)]
        score[arm] = float(np.mean(per_p))
    print("\nmean over p_stay of the ratio over searches 2-20: "
          + ", ".join(f"{arm}: {v:.3f}" for arm, v in score.items()) + f"; lowest: {min(score, key=score.get)}")
    mean_base = {p: np.mean([np.mean(r["base"]) for r in results if r["p_stay"] == p]) for p in P_STAY}
    print("\nmean memoryless distance per search [m]: " + ", ".join(f"p_stay {p:g}: {v:.1f}" for p, v in mean_base.items()))


def load_results(paths):
    """The results of --save files, merged per (house, target, p_stay, seed); arms named as :func:`arm_name`
    (files of the first version named them by the half-life alone: no habit)."""
    import json

    merged = {}
    for path in paths:
        for r in json.loads(Path(path).read_text())["results"]:
            mem = {}
            for k, v in r["memory"].items():
                try:
                    mem[arm_name(float(k), False)] = v
                except ValueError:
                    mem[k] = v
            key = (r["key"], r["target"], r["p_stay"], r.get("seed", 0))
            if key in merged:
                merged[key]["memory"].update(mem)
            else:
                merged[key] = {**r, "memory": mem}
    return list(merged.values())

if __name__ == "__main__":
    main()
