"""Time and peak memory to load the Willow Garage office map (0.05 m), against reading the bare PGM.

    python benchmarks/map_load.py [PATH/TO/willow-full-0.05.pgm]
"""

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _util import load_average, measure  # noqa: E402

DEFAULT = Path(__file__).resolve().parents[2] / "shared/data/maps/ros_navigation_tutorials/willow-full-0.05.pgm"


def load(yaml_path):
    from objsearch.mapio import load_map

    m = load_map(yaml_path)
    m.counts()


def reference(pgm):
    import cv2

    cv2.imread(str(pgm), cv2.IMREAD_UNCHANGED)


def main():
    import time

    print(load_average("before"))
    pgm = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    with tempfile.TemporaryDirectory() as d:
        y = Path(d) / "willow.yaml"
        y.write_text(f"image: {pgm}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
        runs = [measure(load, y) for _ in range(3)]
        refs = [measure(reference, pgm) for _ in range(3)]
        # in this process, modules already imported: the work itself, without the imports a fresh
        # process pays (which dominate the forked timings above)
        inproc = {}
        for fn, arg in ((load, y), (reference, pgm)) * 5:
            t = time.perf_counter()
            fn(arg)
            inproc.setdefault(fn.__name__, []).append(time.perf_counter() - t)
    t = min(r[0] for r in runs)
    tr = min(r[0] for r in refs)
    print(f"willow map load, fresh process: {t * 1000:.1f} ms, peak {max(r[1] for r in runs):.0f} MiB; "
          f"cv2.imread alone {tr * 1000:.1f} ms, peak {max(r[1] for r in refs):.0f} MiB; ratio {t / tr:.1f}x")
    a, b = min(inproc["load"]), min(inproc["reference"])
    print(f"willow map load, in process (imports done): {a * 1000:.1f} ms against cv2.imread {b * 1000:.2f} ms; ratio {a / b:.1f}x")
    print(load_average("after"))


if __name__ == "__main__":
    main()
