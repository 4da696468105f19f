"""How each cost grows with the map: the example house tiled k × k (0.25 M → 4 M cells).

    nice -n 10 python benchmarks/scaling.py [--k 1,2,3,4] [--repeat 3] [--seeds 8] [--reference REV]

For each size it measures, in CPU seconds of this process (the median of ``--repeat`` runs):
loading the world; ``probmap --all-rooms`` (whole-house eq. 2); one room's probmap; whole-house
viewpoint generation (eq. 3-4 over every room at once: the search space, then one generation for
each of ``--seeds`` seeds, per generation); generation in one room (the same); the same room
episodes (6 placements x 2 seeds of the room protocol, tile (0, 0)) per look; and a probe, one
float64 multiply over an array of the map's size, whose exponent is what the memory hierarchy
alone gives a pass over the map (1 only where every size runs at the same bandwidth). It prints each time,
its ratio to the 1 x 1 house measured in the same run, and the exponent b of time ~ cells^b fitted
over the sizes: b = 1 is linear, b = 0 flat (the work is the room's, whatever the map). The
episodes are checked to be the same on every size. ``--reference REV`` measures the rows other
than the episodes again with git revision REV's code, in a child process after today's. The machine's load average is printed before
and after: other processes on the cores inflate wall time, less so CPU time.
"""

from __future__ import annotations

import os

# as the CLI does (cli/main.py): one BLAS thread, set before numpy loads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _tiles import ROOT, tile_world  # noqa: E402


def cpu(fn, repeat):
    """(median CPU seconds, last result) of ``fn()`` over ``repeat`` runs."""
    times, out = [], None
    for _ in range(repeat):
        t = time.process_time()
        out = fn()
        times.append(time.process_time() - t)
    return float(np.median(times)), out


def measure(world_yaml, repeat, seeds, episodes=True):
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap
    from objsearch.profile import load_profile
    from objsearch.simulation import load_placements, run_episode
    from objsearch.viewpoints import generate, search_space
    from objsearch.world import load_world

    house = ROOT / "examples/small_house"
    priors = load_priors(ROOT / "priors/default.json")
    # a reference revision reads its own example profile (the format changed with #23), and
    # before #23 load_profile returned a (config, robot, ...) tuple
    prof = load_profile(Path(os.environ.get("SCALING_PROFILE", house / "profile.yaml")))
    config, robot = (prof.config, prof.robot) if hasattr(prof, "config") else prof[:2]
    placements = load_placements(house / "targets.yaml")[:6]

    def load():
        w = load_world(world_yaml)
        # what every search needs once per world: rasters, clearance, the camera's occluders
        w.room_labels, w.object_mask, w.opaque, w.passable(config.robot_radius_m)
        return w

    row = {}
    row["load world"], world = cpu(load, repeat)
    row["cells"] = world.map.data.size
    row["probmap --all-rooms"], house_pm = cpu(lambda: build_probmap(world, priors, "cup", all_rooms=True)[0], repeat)
    row["probmap, one room"], _ = cpu(lambda: build_probmap(world, priors, "cup", room_id="kitchen")[0], repeat)
    def generations(pm, room):
        # the space, then one generation per seed: how many viewpoints a seed draws varies by +-30 %
        # (9 to 17 on the house), so one seed would make the exponent say how lucky it was
        space = search_space(world, pm.values, room, config.sensor, config.robot_radius_m)
        return [generate(space, rng=s) for s in range(seeds)]

    t, gens = cpu(lambda: generations(house_pm, None), repeat)
    row["generate, whole house"] = t / seeds
    row["_viewpoints"] = float(np.mean([len(g.viewpoints) for g in gens]))
    room_pm, _ = build_probmap(world, priors, "cup", room_id="kitchen")
    t, _ = cpu(lambda: generations(room_pm, "kitchen"), repeat)
    row["generate, one room"] = t / seeds
    big = np.random.default_rng(0).random(world.map.data.size)
    row["probe: f64 multiply"], _ = cpu(lambda: np.multiply(big, big, out=np.empty_like(big)), repeat)
    if not episodes:
        return row
    from objsearch.paths import geodesic_distance

    passable = world.passable(config.robot_radius_m)
    geodesic_distance(passable, tuple(int(v) for v in np.argwhere(passable)[0]), world.map.info.resolution)  # graph once

    def episodes():
        return [run_episode(world, priors, pl, config, "utility", seed=s, robot=robot, in_room=True)
                for pl in placements for s in range(2)]

    t, recs = cpu(episodes, repeat)
    looks = sum(r["segments"] for r in recs)
    row["room episode, per look"] = t / looks
    row["_episodes"] = [(r["distance_m"], r["segments"], r["found"]) for r in recs]
    return row


def exponent(rows, ks, name):
    """b of time ~ cells^b, least squares over the sizes (log-log)."""
    if len(ks) < 2:
        return float("nan")
    return float(np.polyfit(np.log([rows[k]["cells"] for k in ks]), np.log([rows[k][name] for k in ks]), 1)[0])


def table(rows, ks):
    ref = rows[ks[0]]
    names = [n for n in ref if n not in ("cells",) and not n.startswith("_")]
    heads = [f"{k}x{k} ({rows[k]['cells'] / 1e6:.2f} M)" for k in ks]
    print(f"{'':26s}" + "".join(f"{h:>22s}" for h in heads) + "   exponent")
    for n in names:
        vals = [rows[k][n] for k in ks]
        cols = "".join(("%s (%.2fx)" % (f"{v * 1e3:.1f} ms" if v < 1 else f"{v:.2f} s", v / vals[0])).rjust(22) for v in vals)
        print(f"{n:26s}{cols}   {exponent(rows, ks, n):5.2f}")


def reference_rows(args) -> dict:
    """:func:`measure`'s rows (no episodes) with ``args.reference``'s objsearch, in a child process
    whose cwd is not the checkout (its objsearch/ would come first on sys.path)."""
    from _reference import reference_path

    lib = reference_path(args.reference)
    env = {**os.environ, "PYTHONPATH": str(lib),
           "SCALING_PROFILE": str(lib.parent / "tree/examples/small_house/profile.yaml")}
    with tempfile.TemporaryDirectory() as cwd:
        out = Path(cwd) / "rows.json"
        subprocess.run([sys.executable, __file__, "--k", args.k, "--repeat", str(args.repeat), "--seeds", str(args.seeds),
                        "--json", str(out)], cwd=cwd, env=env, check=True)
        doc = json.loads(out.read_text())
    assert doc["objsearch"].startswith(str(lib)), doc["objsearch"]  # the code we meant to time
    return {int(k): v for k, v in doc["rows"].items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", default="1,2,3,4", help="tile counts per side (default 1,2,3,4)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=8, help="generations per size, seeds 0..N-1 (default 8)")
    ap.add_argument("--reference", metavar="REV", help="also measure loading, probmaps and generation on git "
                    "revision REV (benchmarks/_reference.py), in a child process after today's")
    ap.add_argument("--json", help=argparse.SUPPRESS)  # the child's mode: rows to this file, no episodes
    args = ap.parse_args(argv)
    ks = [int(v) for v in args.k.split(",")]
    if not args.json:
        print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    rows = {}
    import objsearch
    from objsearch.world import load_world

    load_world(ROOT / "examples/small_house/world.yaml").opaque  # imports and caches out of the timings
    with tempfile.TemporaryDirectory() as d:
        for k in ks:
            path = ROOT / "examples/small_house/world.yaml" if k == 1 else tile_world(k, Path(d) / f"tiled{k}")
            rows[k] = measure(path, args.repeat, args.seeds, episodes=not args.json)
            print(f"  {k} x {k}: {rows[k]['cells']:,} cells, {rows[k]['_viewpoints']:.1f} viewpoints for the whole house "
                  f"(mean of {args.seeds} seeds, {rows[k]['_viewpoints'] / k**2:.2f} per tile)",
                  file=sys.stderr, flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"objsearch": objsearch.__file__, "rows": rows}))
        return 0
    same = all(r["_episodes"] == rows[ks[0]]["_episodes"] for r in rows.values())
    table(rows, ks)
    print(f"same room episodes on every size: {'yes' if same else 'NO'}")
    if args.reference:
        rows_ref = reference_rows(args)
        print(f"the same, {args.reference} (a child process after today's):")
        table(rows_ref, ks)
        b_today, b_ref = (exponent(r, ks, "generate, whole house") for r in (rows, rows_ref))
        print(f"whole-house generation: exponent {b_ref:.2f} at {args.reference}, {b_today:.2f} today; at "
              f"{rows[ks[-1]]['cells'] / 1e6:.0f} M cells {rows_ref[ks[-1]]['generate, whole house'] / rows[ks[-1]]['generate, whole house']:.2f}x "
              f"faster today, at {rows[ks[0]]['cells'] / 1e6:.2f} M {rows_ref[ks[0]]['generate, whole house'] / rows[ks[0]]['generate, whole house']:.2f}x")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
