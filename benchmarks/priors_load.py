"""CPU time of loading the shipped priors and of the questions a search asks them, today against a
git revision (benchmarks/_reference.py), each measurement a fresh process, alternating.

    nice -n 10 python benchmarks/priors_load.py [--repeat 7] [--reference REV]

Two rows, CPU seconds of the child after its imports (median of ``--repeat``): ``load_priors`` of
priors/default.json; and that plus what the quick start asks for ``cup`` on the example house
(eq. (1) for its six rooms, then one room's eq. (2), whose object weights ask p(cup | class) for
each object near the room). Prints each row's ratio to the reference in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import ROOT, reference_path  # noqa: E402

#: main before the priors were aggregated per target (issue #18)
BEFORE_LAZY = "1e787b6"

CHILD = """
import json, time
from objsearch.priors import load_priors
from objsearch.probmap import build_probmap
from objsearch.world import load_world
w = load_world({world!r}); w.room_labels, w.object_mask
t0 = time.process_time()
p = load_priors({priors!r})
t1 = time.process_time()
build_probmap(w, p, 'cup', room_id='kitchen')
t2 = time.process_time()
print(json.dumps({{"load": t1 - t0, "load + a cup search's questions": t2 - t0}}))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--reference", default=BEFORE_LAZY, help=f"git revision to compare with [default: {BEFORE_LAZY}]")
    args = ap.parse_args(argv)
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    code = CHILD.format(world=str(ROOT / "examples/small_house/world.yaml"), priors=str(ROOT / "priors/default.json"))
    envs = {"today": dict(os.environ), args.reference: {**os.environ, "PYTHONPATH": str(reference_path(args.reference))}}
    rows = {name: [] for name in envs}
    with tempfile.TemporaryDirectory() as cwd:  # not the checkout: its objsearch/ would hide the reference
        for _ in range(args.repeat):
            for name, env in envs.items():
                out = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, check=True,
                                     capture_output=True, text=True).stdout
                rows[name].append(json.loads(out))
    for what in rows["today"][0]:
        ref = float(np.median([r[what] for r in rows[args.reference]]))
        for name in envs:
            t = [r[what] for r in rows[name]]
            m = float(np.median(t))
            print(f"{what:34s} {name:8s} CPU median {m * 1e3:6.1f} ms (min {min(t) * 1e3:.1f}, max {max(t) * 1e3:.1f}), "
                  f"{m / ref:.2f}x {args.reference}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
