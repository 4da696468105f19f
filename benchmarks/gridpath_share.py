"""Does the compiled path kernel (objsearch/native/gridpath.c) earn its place? Whole commands with
the kernel and without it (scipy.sparse.csgraph's Dijkstra, the reference), in the same run.

    nice -n 5 python benchmarks/gridpath_share.py [--repeat 3] [--only NAME]

Each run is a fresh process running the command line; "without" makes
``objsearch.native.load("gridpath")`` return None in that process only (the look kernel stays),
so the only difference is the path kernel. Runs alternate with / without, workload by workload.
Printed per workload: CPU (user + system of the child, median), the ratio without / with, the
share of the whole command's CPU the kernel saves ((without - with) / without), and the CPU spent
inside ``paths.geodesic_distance`` (thread CPU, summed over its calls) as a share of the command's
in each mode. The two modes' stdout is compared: the same episodes either way.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples/small_house"
SIM = ["simulate", str(EX / "world.yaml"), "--placements", str(EX / "targets.yaml"), "--planner", "rate",
       "--planner", "random", "--seeds", "2", "--jobs", "1"]
WORKLOADS = {
    "quick start": ["search", str(EX / "world.yaml"), "--target", "cup", "--overwrite", "-o", "{out}"],
    "simulate rate+random x2 seeds, house": SIM + ["--protocol", "house"],
    "simulate rate+random x2 seeds, room": SIM + ["--protocol", "room"],
}

#: the child: patch (maybe) the kernel away, time geodesic_distance, run the command line
CHILD = r"""
import atexit, json, os, sys, time
import objsearch.native as native
if os.environ["GRIDPATH_SHARE_MODE"] == "without":
    _load = native.load
    native.load = lambda name: None if name == "gridpath" else _load(name)
import objsearch.paths as paths
_geo, acc = paths.geodesic_distance, {"cpu": 0.0, "calls": 0}
def geodesic_distance(*a, **k):
    t = time.thread_time()
    try:
        return _geo(*a, **k)
    finally:
        acc["cpu"] += time.thread_time() - t
        acc["calls"] += 1
paths.geodesic_distance = geodesic_distance  # before objsearch.search / .simulation bind the name
def _report():
    acc["kernel"] = "objsearch.native.gridpath" in sys.modules
    with open(os.environ["GRIDPATH_SHARE_OUT"], "w") as f:
        json.dump(acc, f)
atexit.register(_report)
from objsearch_cli.main import cli
cli(sys.argv[1:], prog_name="objsearch")
"""


def run(argv, mode, out):
    env = {**os.environ, "GRIDPATH_SHARE_MODE": mode, "GRIDPATH_SHARE_OUT": str(Path(out) / "acc.json"),
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env.pop("OBJSEARCH_NATIVE", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run([sys.executable, "-c", CHILD, *[a.format(out=out) for a in argv]], cwd=out, env=env,
                       capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode:
        sys.exit(f"{mode}: {' '.join(argv)} failed:\n{r.stderr[-2000:]}")
    acc = json.loads((Path(out) / "acc.json").read_text())
    if acc["kernel"] != (mode == "with"):
        sys.exit(f"{mode}: the kernel was {'' if acc['kernel'] else 'not '}loaded")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, acc, r.stdout


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", action="append", help="run only the workloads whose name contains this")
    args = ap.parse_args(argv)
    rev = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    print(f"objsearch {rev}; load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} cores)")
    work = {k: v for k, v in WORKLOADS.items() if not args.only or any(o in k for o in args.only)}
    res = {k: {"with": [], "without": []} for k in work}
    with tempfile.TemporaryDirectory() as out:
        for name, cmd in work.items():  # one unmeasured run each: .pyc files, caches
            run(cmd, "with", out)
        for i in range(args.repeat):
            for name, cmd in work.items():
                for mode in (("with", "without") if i % 2 == 0 else ("without", "with")):
                    res[name][mode].append(run(cmd, mode, out))
    for name, r in res.items():
        same = len({x[2] for x in r["with"] + r["without"]}) == 1
        on = float(np.median([x[0] for x in r["with"]]))
        off = float(np.median([x[0] for x in r["without"]]))
        print(f"\n{name} ({len(r['with'])} runs each, alternating; same stdout both ways: {same})")
        for mode, m in (("with", on), ("without", off)):
            cpus = [x[0] for x in r[mode]]
            inside = float(np.median([x[1]["cpu"] for x in r[mode]]))
            calls = r[mode][0][1]["calls"]
            print(f"  {mode:7s} kernel: CPU median {m:6.2f} s (min {min(cpus):.2f}, max {max(cpus):.2f}); "
                  f"geodesic_distance {inside:5.2f} s over {calls} calls = {inside / m:5.1%} of the command")
        print(f"  without / with (the reference is 'without'): {off / on:.3f}; "
              f"the kernel saves {(off - on) / off:5.1%} of the command's CPU")
    print(f"\nload average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
