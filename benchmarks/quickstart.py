"""CPU and wall time of the README's quick start and of `objsearch --help`: today's code against an
earlier revision (benchmarks/_reference.py, its compiled kernels built) and against
`python -c 'import numpy'`, in the same run, alternating, each run a fresh process.

    nice -n 5 python benchmarks/quickstart.py [--repeat 5] [--reference REV ...]

CPU = user + system time of the child process; medians of --repeat runs after one unmeasured run
each (.pyc files written, matplotlib's font cache built). Also says which heavy modules `--help`
and the quick start load.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import ROOT, reference_path  # noqa: E402

#: main just before issue #23's refactor (planners, one episode driver, matplotlib and scipy back)
BEFORE_23 = "ea58ea5"
QUICK = ["search", str(ROOT / "examples/small_house/world.yaml"), "--target", "cup", "--overwrite", "-o"]
HEAVY = "{'numpy', 'scipy', 'matplotlib', 'yaml', 'cv2', 'pandas', 'torch', 'PIL', 'dask', 'distributed'}"


def times_of(argv, env, cwd) -> tuple[float, float]:
    """(CPU, wall) seconds of one run; cwd is not the checkout, whose objsearch/ would hide the reference."""
    before, t = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    subprocess.run(argv, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall, after = time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def loads(env, argv) -> str:
    """The heavy top-level packages a command has imported when it exits."""
    code = ("import atexit, sys; atexit.register(lambda: sys.stderr.write('LOADS ' + (','.join(sorted({m.split('.')[0] for m in "
            f"sys.modules}} & {HEAVY})) or 'click only') + '\\n')); from objsearch_cli.main import cli; cli({argv!r})")
    with tempfile.TemporaryDirectory() as cwd:
        err = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True).stderr
    return next((line[6:] for line in err.splitlines() if line.startswith("LOADS ")), "?")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--reference", action="append", default=None,
                    help=f"git revision to compare with (repeatable) [default: {BEFORE_23}]")
    args = ap.parse_args(argv)
    refs = args.reference or [BEFORE_23]
    rev = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    print(f"objsearch {rev}; load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} cores)")
    # a user's shell: no settings of ours (PYTHONDONTWRITEBYTECODE would compile every module on every run)
    base = {k: v for k, v in os.environ.items()
            if k not in ("OPENBLAS_NUM_THREADS", "PYTHONDONTWRITEBYTECODE", "OBJSEARCH_NATIVE")}
    envs = {"today": dict(base), **{r: {**base, "PYTHONPATH": str(reference_path(r, native=True))} for r in refs}}
    cli = [sys.executable, "-m", "objsearch_cli.main"]
    times = {k: {"quick start": [], "--help": []} for k in envs}
    floor = []
    with tempfile.TemporaryDirectory() as out:
        for env in envs.values():  # one unmeasured run each
            times_of(cli + QUICK + [out], env, out)
        for i in range(args.repeat):
            for name in (list(envs) if i % 2 == 0 else list(envs)[::-1]):
                times[name]["quick start"].append(times_of(cli + QUICK + [out], envs[name], out))
                times[name]["--help"].append(times_of(cli + ["--help"], envs[name], out))
            floor.append(times_of([sys.executable, "-c", "import numpy"], base, out)[0])
    f = float(np.median(floor))
    print(f"python -c 'import numpy': CPU median {f:.2f} s (min {min(floor):.2f}, max {max(floor):.2f})")
    ref = refs[0]
    for what in ("quick start", "--help"):
        rc, rw = (float(np.median([t[k] for t in times[ref][what]])) for k in (0, 1))
        for name in envs:
            cpu, wall = ([t[k] for t in times[name][what]] for k in (0, 1))
            c, w = float(np.median(cpu)), float(np.median(wall))
            print(f"{what:12s} {name:8s} CPU median {c:.2f} s (min {min(cpu):.2f}, max {max(cpu):.2f}), "
                  f"wall median {w:.2f} s (min {min(wall):.2f}, max {max(wall):.2f}), {len(cpu)} runs; "
                  f"{c / rc:.2f}x {ref} CPU, {w / rw:.2f}x wall, {c / f:.1f}x importing numpy")
    with tempfile.TemporaryDirectory() as out:
        for name, env in envs.items():
            print(f"{name:8s} --help loads: {loads(env, ['--help'])}; the quick start loads: "
                  f"{loads(env, ['-q'] + QUICK + [out])}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
