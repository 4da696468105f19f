"""A world made by `world init` against the hand-drawn world of the same house (issue 25's
"Done when": the default search drives at most 1.15 x the distance, same placements and seeds).

    python benchmarks/world_init_distance.py [--houses NAME,NAME] [--seeds 2] [--start home]

For each house with a hand-drawn world (examples/small_house and examples/houses/*) the labels a
user would write are made from that world: one point per room (its most open free cell), every
mapped object as the oriented box of its footprint (OpenCV's minAreaRect: centre, length along
yaw, width, yaw in degrees), and the world's home as the dock. `world init` turns map + labels
into a world (segmented rooms shared out among the points), `world check` must pass it, then the
default search (default priors and profile) runs every placement of the house's targets.yaml
with the same seeds on both worlds. Prints, per house, success and mean distance on each world
and the ratio of means with a 95 % bootstrap interval over placements. Writes nothing but a
temporary folder.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HOUSES = {"small_house": ROOT / "examples" / "small_house" / "world.yaml"}
HOUSES.update({p.parent.name: p for p in sorted((ROOT / "examples" / "houses").glob("*/world.yaml"))})


def labels_of(world) -> dict:
    """The labels file a user would write for ``world``: plain data for yaml.safe_dump."""
    import cv2
    from scipy.ndimage import distance_transform_edt

    from objsearch.mapio import cell_to_world

    info = world.map.info
    rooms = []
    for j, room in enumerate(world.rooms):
        cells = (world.room_labels == j) & world.map.free & ~world.object_mask
        if not cells.any():
            continue
        clear = distance_transform_edt(cells)
        r, c = np.unravel_index(int(np.argmax(clear)), clear.shape)
        x, y = cell_to_world(info, r, c)
        rooms.append({"type": room.type, "at": [round(float(x), 3), round(float(y), 3)]})
    objects = []
    for o in world.objects:
        pts = np.asarray(o.footprint, np.float32)
        (cx, cy), (w, h), ang = cv2.minAreaRect(pts)
        if w < h:  # length along yaw: the longer side
            w, h, ang = h, w, ang + 90.0
        objects.append({"class": o.cls, "at": [round(float(cx), 3), round(float(cy), 3)],
                        "size": [round(max(float(w), 0.05), 3), round(max(float(h), 0.05), 3)],
                        "yaw": round(float(ang), 2)})
    doc = {"rooms": rooms, "objects": objects}
    if world.home is not None:
        doc["home"] = {"at": [world.home.x, world.home.y], "yaw": round(float(np.degrees(world.home.yaw)), 3)}
    return doc


def made_world(world_yaml: Path, out: Path):
    """(world.yaml written by world init, its notices, world check's errors)."""
    import yaml

    from objsearch.world import check_world, load_world
    from objsearch.worldinit import init_world, read_labels, write_world_init

    hand = load_world(world_yaml)
    lab_path = out / "labels.yaml"
    lab_path.write_text(yaml.safe_dump(labels_of(hand), sort_keys=False))
    res = init_world(hand.map.yaml_path,
                     read_labels(lab_path), labels_path=lab_path, world_dir=out)
    write_world_init(res, out, overwrite=True)
    errors, _ = check_world(out / "world.yaml")
    return out / "world.yaml", res.notices, errors


def distances(world_yaml: Path, placements, seeds: int, start: str):
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.simulation import run_episode
    from objsearch.world import load_world

    world, priors, prof = load_world(world_yaml), load_priors(None), load_profile("default")
    out = []
    for pl in placements:
        for seed in range(seeds):
            rec = run_episode(world, priors, pl, prof.config, prof.make_planner(), seed=seed, start=start,
                              robot=prof.robot)
            out.append((bool(rec["found"]), float(rec["distance_m"])))
    return out


def ratio_interval(a, b, rng, n=2000):
    """Ratio of mean distances b / a with a 95 % bootstrap interval over placements (pairs kept)."""
    a, b = np.asarray(a), np.asarray(b)
    idx = rng.integers(0, len(a), size=(n, len(a)))
    boot = b[idx].mean(1) / a[idx].mean(1)
    return b.mean() / a.mean(), np.percentile(boot, 2.5), np.percentile(boot, 97.5)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--houses", default=",".join(HOUSES))
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--start", default="home", help="home (the default search's start) or entrance")
    args = ap.parse_args(argv)
    from objsearch.simulation import load_placements

    rng = np.random.default_rng(0)
    print(f"world init vs hand-drawn world: default search, start {args.start}, {args.seeds} seed(s) per placement")
    print(f"{'house':<16} {'hand: found, mean m':>20} {'init: found, mean m':>20} {'ratio [95 %]':>22}  check")
    for name in args.houses.split(","):
        wy = HOUSES[name]
        pls = load_placements(wy.parent / "targets.yaml")
        with tempfile.TemporaryDirectory() as tmp:
            made, notices, errors = made_world(wy, Path(tmp))
            for n in notices:
                print(f"  {name}: notice: {n}", file=sys.stderr)
            if errors:
                for e in errors:
                    print(f"  {name}: check: {e}", file=sys.stderr)
                print(f"{name:<16} world check refuses the world init made: {len(errors)} error(s)")
                continue
            hand = distances(wy, pls, args.seeds, args.start)
            init = distances(made, pls, args.seeds, args.start)
        ha = [d for _, d in hand]
        ia = [d for _, d in init]
        r, lo, hi = ratio_interval(ha, ia, rng)
        print(f"{name:<16} {sum(s for s, _ in hand):>3}/{len(hand)}, {np.mean(ha):6.2f} m"
              f"{'':>5}{sum(s for s, _ in init):>3}/{len(init)}, {np.mean(ia):6.2f} m"
              f"{'':>4}{r:5.2f} [{lo:4.2f}, {hi:4.2f}]  passes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
