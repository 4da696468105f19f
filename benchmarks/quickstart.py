"""CPU time of the README's quick start and of `objsearch --help`: today's code against earlier
revisions (benchmarks/_reference.py) and against `python -c 'import numpy'`, in the same run,
alternating, each run a fresh process.

    nice -n 10 python benchmarks/quickstart.py [--repeat 5] [--reference REV ...]

CPU = user + system time of the child process; medians of --repeat runs (second and later runs:
the .pyc files exist). A "first run" is also timed once per code: fresh PYTHONPYCACHEPREFIX (every
module compiled again, an upper bound on a first run after installing) and a fresh MPLCONFIGDIR
(matplotlib, where it is imported, builds its font cache). Also says which heavy modules `--help`
and the quick start load.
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

#: main before the quick start's figures were drawn without matplotlib (issue #18's last target);
#: ba89c71, between it and them, changed only the priors' data (the quick start's episode is the same)
BEFORE_PIL = "71b6a76"
QUICK = ["search", str(ROOT / "examples/small_house/world.yaml"), "--target", "cup", "--overwrite", "-o"]
HEAVY = "{'numpy', 'scipy', 'matplotlib', 'yaml', 'cv2', 'pandas', 'torch', 'PIL'}"


#: the quick start's imports, cumulatively, each timed in a fresh process; the last row is what
#: scipy's two modules, which the quick start no longer imports, would add on top
LIBRARY = ("import objsearch.search, objsearch.simulation, objsearch.plotting, objsearch.native.gridpath, PIL.ImageDraw, "
           "PIL.ImageFont")
IMPORTS = {
    "python + click + the CLI (objsearch --help)": "from objsearch_cli.main import cli",
    "... + numpy": "from objsearch_cli.main import cli; import numpy",
    "... + the library and Pillow": f"from objsearch_cli.main import cli; {LIBRARY}",
    "(not imported) ... + scipy.ndimage, .sparse.csgraph": f"from objsearch_cli.main import cli; {LIBRARY}; "
                                                           "import scipy.ndimage, scipy.sparse.csgraph",
}
FIGURE = """
import time, numpy as np
from pathlib import Path
from objsearch.plotting import plot_probmap
from objsearch.probmap import load_probmap
from objsearch.world import load_world
pm, w = load_probmap(Path({out!r}) / 'cup.yaml'), load_world({world!r})
t = []
for _ in range(5):
    t0 = time.process_time(); plot_probmap(pm, w, Path({out!r}) / 'figure.png'); t.append(time.process_time() - t0)
print(np.median(t))
"""


def cpu_of(argv, env, cwd) -> float:
    # cwd is not the checkout: its objsearch/ would come first on sys.path and hide the reference
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(argv, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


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
                    help=f"git revision to compare with (repeatable) [default: {BEFORE_PIL}, {BEFORE_18}]")
    args = ap.parse_args(argv)
    refs = args.reference or [BEFORE_PIL, BEFORE_18]
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    # a user's shell: no settings of ours (PYTHONDONTWRITEBYTECODE would compile every module on every run)
    base = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "PYTHONDONTWRITEBYTECODE")}
    envs = {"today": dict(base), **{r: {**base, "PYTHONPATH": str(reference_path(r))} for r in refs}}
    cli = [sys.executable, "-m", "objsearch_cli.main"]
    numpy_only = [sys.executable, "-c", "import numpy"]
    times = {k: {"quick start": [], "--help": []} for k in envs}
    floor = []
    parts = {k: [] for k in IMPORTS}
    with tempfile.TemporaryDirectory() as out:
        for name, env in envs.items():  # one unmeasured run each: .pyc files written, caches built
            cpu_of(cli + QUICK + [out], env, out)
        for _ in range(args.repeat):
            for name, env in envs.items():
                times[name]["quick start"].append(cpu_of(cli + QUICK + [out], env, out))
                times[name]["--help"].append(cpu_of(cli + ["--help"], env, out))
            floor.append(cpu_of(numpy_only, base, out))
            for k, code in IMPORTS.items():
                parts[k].append(cpu_of([sys.executable, "-c", code], base, out))
        # the same command run again straight after itself, nothing between (a user re-running it):
        # the alternating runs above each follow other programs, whose memory traffic leaves the
        # caches cold (+0.3-0.5 s here), so both are printed
        again = {name: [cpu_of(cli + QUICK + [out], env, out) for _ in range(args.repeat + 1)][1:]
                 for name, env in envs.items()}
        figure = subprocess.run([sys.executable, "-c", FIGURE.format(out=out, world=QUICK[1])], env=base, cwd=out,
                                capture_output=True, text=True, check=True).stdout.split()
        first = {}
        for name, env in envs.items():
            with tempfile.TemporaryDirectory() as fresh:
                e = {**env, "PYTHONPYCACHEPREFIX": str(Path(fresh) / "pyc"), "MPLCONFIGDIR": str(Path(fresh) / "mpl")}
                first[name] = cpu_of(cli + QUICK + [out], e, out)
    ref = refs[0]
    f = float(np.median(floor))
    print(f"python -c 'import numpy': CPU median {f:.2f} s (min {min(floor):.2f}, max {max(floor):.2f})")
    for what in ("quick start", "--help"):
        r = np.median(times[ref][what])
        for name in envs:
            t = times[name][what]
            m = float(np.median(t))
            print(f"{what:12s} {name:8s} CPU median {m:.2f} s (min {min(t):.2f}, max {max(t):.2f}, {len(t)} runs), "
                  f"{m / r:.2f}x {ref}, {m / f:.1f}x importing numpy")
    r = np.median(again[ref])
    for name, t in again.items():
        m = float(np.median(t))
        print(f"back to back {name:8s} CPU median {m:.2f} s (min {min(t):.2f}, max {max(t):.2f}, {len(t)} runs in a row "
              f"after one more), {m / r:.2f}x {ref}, {m / f:.1f}x importing numpy")
    print("where today's quick start goes (CPU medians of a fresh process doing only that, same run):")
    for k, t in parts.items():
        print(f"  {k:52s} {np.median(t):.2f} s")
    print(f"  {'one figure (plot_probmap, in process)':52s} {float(figure[0]):.3f} s (median of 5), the two ~{2 * float(figure[0]):.2f} s")
    for name in envs:
        print(f"first run    {name:8s} CPU {first[name]:.2f} s (fresh .pyc cache and matplotlib config), "
              f"{first[name] / np.median(times[name]['quick start']):.2f}x its later runs")
    with tempfile.TemporaryDirectory() as out:
        for name, env in envs.items():
            print(f"{name:8s} --help loads: {loads(env, ['--help'])}; the quick start loads: "
                  f"{loads(env, ['-q'] + QUICK + [out])}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
