"""Probability map of the Willow Garage office (0.05 m) with 200 synthetic objects.

    python benchmarks/probmap.py [PATH/TO/willow-full-0.05.pgm]

Compares eq. (2) + one Gaussian pass (objsearch) with a reference that blurs each object
separately over the whole map (what "per-object passes" would cost), in the same run.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).parent))
from _util import measure  # noqa: E402

DEFAULT = Path(__file__).resolve().parents[2] / "shared/data/maps/ros_navigation_tutorials/willow-full-0.05.pgm"


def make_world(d, pgm, n_objects=200, seed=0):
    from objsearch.mapio import cell_to_world, load_map

    y = Path(d) / "willow.yaml"
    y.write_text(f"image: {pgm}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    m = load_map(y)
    x0, y0, x1, y1 = m.info.bounds
    rng = np.random.default_rng(seed)
    free = np.argwhere(m.free)
    classes = ["dining table", "chair", "couch", "tv", "bed", "refrigerator", "oven", "sink"]
    objs = []
    for i in range(n_objects):
        r, c = free[rng.integers(len(free))]
        cx, cy = cell_to_world(m.info, r, c)
        objs.append({"id": f"o{i}", "class": classes[i % len(classes)], "confidence": 0.9,
                     "box": {"x": float(cx), "y": float(cy), "yaw": float(rng.random() * 3), "length": 1.0, "width": 0.6}})
    rooms = [{"id": "office", "type": "office", "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}]
    w = Path(d) / "world.yaml"
    w.write_text(yaml.safe_dump({"map": str(y), "rooms": rooms, "objects": objs}))
    return w


def ours(world_yaml, priors):
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap
    from objsearch.world import load_world

    w = load_world(world_yaml, check=False)
    t = time.perf_counter()
    build_probmap(w, load_priors(priors), "cup", room_id="office", sigma_m=0.3)
    print(f"    build_probmap alone: {time.perf_counter() - t:.2f} s")


def reference(world_yaml, priors):
    from scipy.ndimage import gaussian_filter

    from objsearch.priors import load_priors
    from objsearch.world import load_world

    w = load_world(world_yaml, check=False)
    p = load_priors(priors)
    support = w.searchable("office")
    out = np.zeros(support.shape)
    for obj, fp in zip(w.objects, w.object_footprints):
        layer = np.zeros(support.shape)
        layer[fp.window][fp.mask] = obj.confidence * p.object_object("cup", obj.cls).probability
        out += gaussian_filter(layer, 6.0, truncate=4.0)
    out *= support


def main():
    import os

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    pgm = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    priors = Path(__file__).resolve().parents[1] / "priors" / "default.json"
    with tempfile.TemporaryDirectory() as d:
        w = make_world(d, pgm)
        t_o, m_o = measure(ours, w, priors)
        t_r, m_r = measure(reference, w, priors)
    print(f"willow + 200 objects: objsearch {t_o:.2f} s (peak {m_o:.0f} MiB, incl. loading); "
          f"per-object Gaussian passes {t_r:.2f} s (peak {m_r:.0f} MiB); speed-up {t_r / t_o:.1f}x")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
