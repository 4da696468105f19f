"""Dense viewpoint scoring and one utility-planner decision on the example house, with references
measured in the same run.

    nice -n 10 python benchmarks/viewpoints.py [--reference REV]

* Without occlusion, dense scoring *is* the FFT correlation (objsearch.viewpoints.dense_sums_fft,
  tested equal to the stencil in tests/test_fast_paths.py); it is timed against the per-viewpoint
  stencil path and the plain-Python reference (objsearch.visibility.reference_look, timed on a
  sample and extrapolated).
* With occlusion (the stencil path), today's code with its compiled kernel
  (objsearch/native/look.c), today's numpy path (OBJSEARCH_NATIVE=0) and the code before issue #18
  (benchmarks/_reference.py), each in a fresh process: before #18 as shipped then (OpenBLAS's
  default threads) and with one BLAS thread (the CLI's setting now), so the ratio says what the
  algorithm gained and what the thread choice did. Each child says which path it ran.
CPU seconds (all threads) and wall seconds; the load average is printed before and after.
"""

from __future__ import annotations

import os

# as the CLI does (cli/main.py): one BLAS thread, set before numpy loads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import BEFORE_18, ROOT, reference_path  # noqa: E402

DENSE_OCCLUSION = """
import time
from objsearch.priors import load_priors
from objsearch.probmap import build_probmap
from objsearch.viewpoints import score_dense, search_space
from objsearch.visibility import SensorModel
from objsearch.world import load_world
world = load_world(ROOT + "/examples/small_house/world.yaml")
pm, _ = build_probmap(world, load_priors(ROOT + "/priors/default.json"), "cup", all_rooms=True)
space = search_space(world, pm.values, None, SensorModel(occlusion=True))
c, w = time.process_time(), time.perf_counter()
rc, pv, ps = score_dense(space)
import objsearch
import os
if os.path.isdir(os.path.join(os.path.dirname(objsearch.__file__), "native")):
    from objsearch.native import load
    path = "kernel" if load("look") is not None else "numpy"
else:  # the code before the kernels (an editable install would find today's objsearch.native)
    path = "before"
print(time.process_time() - c, time.perf_counter() - w, len(rc), objsearch.__file__, path)
"""


def child(code, env, root=ROOT, path=None):
    """Run ``code`` in a fresh process on the example files under ``root`` (the reference reads its
    own: their formats moved on); its cwd is not the checkout, whose objsearch/ would come first on
    sys.path and hide the reference given by PYTHONPATH."""
    import tempfile

    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run([sys.executable, "-c", f"ROOT = {str(root)!r}\n" + code], cwd=cwd, env=env, check=True,
                             capture_output=True, text=True)
    cpu, wall, n, where, ran = out.stdout.split()
    assert ("PYTHONPATH" in env) == (not where.startswith(str(ROOT))), where  # the code we meant to time
    assert path is None or ran == path, (ran, path)  # a kernel that is not built is not timed as one
    return float(cpu), float(wall), int(n)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default=BEFORE_18)
    args = ap.parse_args(argv)
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    from objsearch import native
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap
    from objsearch.search import decide
    from objsearch.viewpoints import score_dense, search_space
    from objsearch.visibility import SensorModel, reference_look
    from objsearch.world import load_world

    world = load_world(ROOT / "examples/small_house/world.yaml")
    p = load_priors(ROOT / "priors/default.json")
    pm, _ = build_probmap(world, p, "cup", all_rooms=True)

    space = search_space(world, pm.values, None, SensorModel())
    timed = {}
    for method in ("fft", "stencil", "fft", "stencil"):
        c, w = time.process_time(), time.perf_counter()
        rc, pv, ps = score_dense(space, method)
        timed.setdefault(method, []).append((time.process_time() - c, time.perf_counter() - w))
    n = len(rc)
    sample = rc[np.random.default_rng(0).choice(n, 3, replace=False)]
    c = time.process_time()
    for r, col in sample:
        reference_look(space.prob, space.searchable, space.opaque, space.info.resolution, space.sensor,
                       r - space.origin[0], col - space.origin[1])
    t_ref = (time.process_time() - c) / len(sample) * n
    fft_cpu = min(t for t, _ in timed["fft"])
    st_cpu = min(t for t, _ in timed["stencil"])
    print(f"dense, no occlusion, {n} cells x 8 segments: FFT {fft_cpu:.2f} s CPU (the bound: this is the path used), "
          f"per-viewpoint stencil ({'compiled kernel' if native.load('look') else 'numpy path'}) {st_cpu:.2f} s "
          f"({st_cpu / fft_cpu:.1f}x the FFT), plain-Python reference "
          f"~{t_ref:.0f} s extrapolated ({t_ref / fft_cpu:.0f}x the FFT)")

    env_today = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    env_today.pop("OBJSEARCH_NATIVE", None)
    env_numpy = {**env_today, "OBJSEARCH_NATIVE": "0"}
    ref_lib = reference_path(args.reference)
    ref_root = ref_lib.parent / "tree"
    env_ref = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env_ref["PYTHONPATH"] = str(ref_lib)
    env_ref1 = {**env_ref, "OPENBLAS_NUM_THREADS": "1"}
    variants = {  # name: (environment, example files, the path the child must report)
        "today, compiled kernel": (env_today, ROOT, "kernel"),
        "today, numpy path": (env_numpy, ROOT, "numpy"),
        f"{args.reference} as shipped": (env_ref, ref_root, "before"),
        f"{args.reference}, 1 BLAS thread": (env_ref1, ref_root, "before"),
    }
    runs = {name: [] for name in variants}
    for _ in range(2):  # alternating, the minimum of two kept
        for name, (env, root, path) in variants.items():
            runs[name].append(child(DENSE_OCCLUSION, env, root, path))
    best = {name: (min(r[0] for r in rs), min(r[1] for r in rs), rs[0][2]) for name, rs in runs.items()}
    today = best["today, compiled kernel"][0]
    for name, (cpu, wall, n) in best.items():
        print(f"dense with occlusion, {n} cells, {name:30s}: {cpu:6.2f} s CPU ({cpu / n * 1e6:.0f} us/viewpoint), "
              f"{wall:6.2f} s wall; {cpu / today:.2f}x the kernel's CPU")
    shipped = best[f"{args.reference} as shipped"]
    ratio = shipped[0] / today
    print(f"dense with occlusion: {args.reference} as shipped / today's kernel = {ratio:.2f}x CPU, "
          f"{shipped[1] / best['today, compiled kernel'][1]:.2f}x wall (#18 asks >= 3x: {'met' if ratio >= 3 else 'NOT met'})")

    for occl in (False, True):
        pm_k, _ = build_probmap(world, p, "cup")
        space = search_space(world, pm_k.values, pm_k.room, SensorModel(occlusion=occl))
        times = []
        for seed in range(10):
            c = time.process_time()
            decide(world, space, world.room(pm_k.room).entrance, rng=seed)
            times.append(time.process_time() - c)
        print(f"utility-planner decision (generate + score + select, {pm_k.room}, occlusion {'on' if occl else 'off'}): "
              f"median {np.median(times) * 1000:.1f} ms CPU over 10 seeds")
    for d_max in (2.0, 3.5, 5.0):
        space = search_space(world, pm.values, None, SensorModel(d_max_m=d_max))
        c = time.process_time()
        score_dense(space)
        print(f"dense (FFT), d_max {d_max} m: {time.process_time() - c:.2f} s CPU")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
