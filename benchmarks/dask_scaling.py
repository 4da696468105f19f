"""Episodes per second per worker on the corpus, 1 -> 2 Dask workers (docs/performance.md).

Runs `objsearch benchmark --corpus corpora/default.yaml --houses N` (test split, planner utility,
one seed, start home) with --jobs 1 (in-process, the reference) and --jobs 2 (a local cluster of two
worker processes), alternating, in fresh output folders; prints wall time, episodes/s, episodes/s
per worker and the ratio of the two runs' rates, with the load average (the machine is shared).
The runs' episodes are checked equal.

    python benchmarks/dask_scaling.py --houses 4 --repeats 1
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(jobs: int, houses: int, out: Path) -> float:
    cmd = [sys.executable, "-m", "objsearch_cli.main", "-q", "benchmark", "--corpus", str(ROOT / "corpora/default.yaml"),
           "--houses", str(houses), "--planner", "utility", "--seeds", "1", "--starts", "home", "--jobs", str(jobs),
           "-o", str(out), "--overwrite"]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--houses", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=1)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="dask-scaling-"))
    times = {1: [], 2: []}
    n = None
    print(f"load average before: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")
    for k in range(a.repeats):
        for jobs in (1, 2):
            out = tmp / f"j{jobs}_{k}"
            times[jobs].append(run(jobs, a.houses, out))
            lines = (out / "episodes.jsonl").read_text()
            n = lines.count("\n")
            if jobs == 2:
                assert lines == (tmp / f"j1_{k}" / "episodes.jsonl").read_text(), "episodes differ between 1 and 2 workers"
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"{n} episodes ({a.houses} generated houses of the test split + the example house, planner utility, 1 seed, start home)")
    rate = {}
    for jobs, ts in times.items():
        best = min(ts)
        rate[jobs] = n / best
        print(f"--jobs {jobs}: {best:.1f} s (best of {len(ts)}), {rate[jobs]:.2f} episodes/s, "
              f"{rate[jobs] / jobs:.2f} per worker")
    print(f"ratio of rates 2 workers / 1: {rate[2] / rate[1]:.2f}x (per worker {rate[2] / 2 / rate[1]:.2f})")


if __name__ == "__main__":
    main()
