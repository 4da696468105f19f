"""Dense viewpoint scoring and one paper-mode decision on the example house, against the reference.

    python benchmarks/viewpoints.py

The reference (objsearch.visibility.reference_look, per viewpoint per cell) is timed on a sample
of viewpoints and its per-viewpoint cost extrapolated; both run in this process, same machine.
"""

import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main():
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap
    from objsearch.search import decide
    from objsearch.viewpoints import score_dense, search_space
    from objsearch.visibility import SensorModel, reference_look
    from objsearch.world import load_world

    world = load_world(ROOT / "examples/small_house/world.yaml")
    p = load_priors(ROOT / "priors/default.json")
    pm, _ = build_probmap(world, p, "cup", all_rooms=True)
    for occl in (False, True):
        space = search_space(world, pm.values, None, SensorModel(occlusion=occl))
        t = time.perf_counter()
        rc, pv, ps = score_dense(space)
        t_fast = time.perf_counter() - t
        n = len(rc)
        sample = rc[np.random.default_rng(0).choice(n, 3, replace=False)]
        t = time.perf_counter()
        for r, c in sample:
            reference_look(space.prob, space.searchable, space.opaque, space.info.resolution, space.sensor, r, c)
        t_ref = (time.perf_counter() - t) / len(sample) * n
        print(f"dense, occlusion {'on ' if occl else 'off'}: {n} cells x 8 segments in {t_fast:.2f} s "
              f"({t_fast / n * 1e6:.0f} us/viewpoint); reference ~{t_ref:.0f} s extrapolated; speed-up {t_ref / t_fast:.0f}x")
    for occl in (False, True):
        pm_k, _ = build_probmap(world, p, "cup")
        space = search_space(world, pm_k.values, pm_k.room, SensorModel(occlusion=occl))
        times = []
        for seed in range(10):
            t = time.perf_counter()
            decide(world, space, (5.2, -3.5), rng=seed)
            times.append(time.perf_counter() - t)
        print(f"paper decision (generate + score + select, kitchen, occlusion {'on' if occl else 'off'}): "
              f"median {np.median(times) * 1000:.1f} ms over 10 seeds")
    willow = ROOT.parent / "shared/data/maps/ros_navigation_tutorials/willow-full-0.05.pgm"
    if willow.exists():
        import tempfile

        from objsearch.mapio import load_map
        from objsearch.viewpoints import SearchSpace

        with tempfile.TemporaryDirectory() as d:
            y = Path(d) / "w.yaml"
            y.write_text(f"image: {willow}\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
            m = load_map(y)
        free = m.free
        for occl in (False, True):
            sp = SearchSpace(free / free.sum(), free, free, m.occupied | m.unknown, m.info, SensorModel(occlusion=occl))
            rows, cols = np.nonzero(free)
            pick = np.random.default_rng(0).choice(len(rows), 20000, replace=False)
            from objsearch.visibility import look

            t = time.perf_counter()
            look(sp.scene, sp.stencil, sp.scene.flat(rows[pick], cols[pick]), occl)
            dt = time.perf_counter() - t
            print(f"willow {m.info.width}x{m.info.height}, {free.sum()} free cells, occlusion {'on ' if occl else 'off'}: "
                  f"{dt / 20000 * 1e6:.0f} us/viewpoint (20,000 sampled) -> all free cells ~{dt / 20000 * free.sum():.0f} s")
    for d_max in (2.0, 3.5, 5.0):
        space = search_space(world, pm.values, None, SensorModel(d_max_m=d_max))
        t = time.perf_counter()
        score_dense(space)
        print(f"dense, d_max {d_max} m: {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()
