"""CPU time of the README's quick start and of `objsearch --help`, today's code against the code
before issue #18 (benchmarks/_reference.py) in the same run, alternating, each run a fresh process.

    nice -n 10 python benchmarks/quickstart.py [--repeat 5] [--reference REV]

CPU = user + system time of the child process. Also says which heavy modules `--help` loads
(it should load click only).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import BEFORE_18, ROOT, reference_path  # noqa: E402

QUICK = ["search", str(ROOT / "examples/small_house/world.yaml"), "--target", "cup", "--overwrite", "-o"]


def cpu_of(argv, env, cwd) -> float:
    # cwd is not the checkout: its objsearch/ would come first on sys.path and hide the reference
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(argv, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--reference", default=BEFORE_18, help=f"git revision to compare with [default: {BEFORE_18}]")
    args = ap.parse_args(argv)
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    envs = {"today": {**os.environ}, args.reference: {**os.environ, "PYTHONPATH": str(reference_path(args.reference))}}
    for env in envs.values():  # what a user's shell has: no thread settings of ours
        env.pop("OPENBLAS_NUM_THREADS", None)
    cli = [sys.executable, "-m", "objsearch_cli.main"]
    times = {k: {"quick start": [], "--help": []} for k in envs}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(args.repeat):
            for name, env in envs.items():
                times[name]["quick start"].append(cpu_of(cli + QUICK + [out], env, out))
                times[name]["--help"].append(cpu_of(cli + ["--help"], env, out))
    probe = ("import sys, objsearch; from objsearch_cli.main import cli; print(','.join(sorted({m.split('.')[0] for m in "
             "sys.modules} & {'numpy', 'scipy', 'matplotlib', 'yaml', 'cv2', 'pandas', 'torch'})) or 'click only', "
             "'from', objsearch.__file__)")
    for what in ("quick start", "--help"):
        ref = np.median(times[args.reference][what])
        for name in envs:
            t = times[name][what]
            print(f"{what:12s} {name:8s} CPU median {np.median(t):.2f} s (min {min(t):.2f}, max {max(t):.2f}, "
                  f"{len(t)} runs), {np.median(t) / ref:.2f}x the reference")
    for name, env in envs.items():
        with tempfile.TemporaryDirectory() as cwd:
            mods = subprocess.run([sys.executable, "-c", probe], cwd=cwd, env=env, capture_output=True, text=True).stdout.strip()
        print(f"--help in {name} loads: {mods}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
