"""Time of `world check` on a large world (1000 x 1000 cells, two rooms, 200 pieces of furniture),
against loading the same world without its checks, in the same run.

    python benchmarks/world_check.py

The world is tests/test_world_check.py's large_world (the test asserts only that it checks clean).
"""

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _util import load_average  # noqa: E402

from tests.test_world_check import large_world  # noqa: E402


def main():
    from objsearch.vocabulary import load_vocabulary
    from objsearch.world import check_world, load_world

    print(load_average("before"))
    with tempfile.TemporaryDirectory() as d:
        p = large_world(Path(d))
        vocab = load_vocabulary()
        check_world(p, robot_radius_m=0.18, vocabulary=vocab)  # warm: imports, the native kernel
        times = {"check": [], "load": []}
        for _ in range(5):
            t = time.perf_counter()
            errors, warnings = check_world(p, robot_radius_m=0.18, vocabulary=vocab)
            times["check"].append(time.perf_counter() - t)
            assert errors == [] and warnings == [], (errors, warnings)
            t = time.perf_counter()
            load_world(p, check=False)
            times["load"].append(time.perf_counter() - t)
    a, b = min(times["check"]), min(times["load"])
    print(f"world check, 1000 x 1000 cells, 200 objects: {a * 1000:.0f} ms (min of 5); "
          f"load_world without checks {b * 1000:.0f} ms; ratio {a / b:.1f}x")
    print(load_average("after"))


if __name__ == "__main__":
    main()
