"""Shared fixtures: tiny worlds drawn as ASCII art and written as real PGM + YAML files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).parent.parent
EXAMPLE = ROOT / "examples" / "small_house" / "world.yaml"
PRIORS = ROOT / "priors" / "default.json"

# '.' free (254), '#' occupied (0), '?' unknown (205)
GREY = {".": 254, "#": 0, "?": 205}


def write_ascii_map(folder: Path, art: str, resolution=0.1, origin=(0.0, 0.0, 0.0), name="map") -> Path:
    rows = [line.strip() for line in art.strip().splitlines()]
    img = np.array([[GREY[ch] for ch in row] for row in rows], dtype=np.uint8)
    h, w = img.shape
    pgm = folder / f"{name}.pgm"
    pgm.write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    y = folder / f"{name}.yaml"
    y.write_text(yaml.safe_dump({"image": pgm.name, "resolution": resolution, "origin": list(origin),
                                 "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}))
    return y


def write_world(folder: Path, map_yaml: Path, rooms, objects=(), home=None, name="world.yaml") -> Path:
    doc = {"map": map_yaml.name, "rooms": list(rooms), "objects": list(objects)}
    if home:
        doc["home"] = home
    p = folder / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def write_priors(path: Path, room_pairs, room_givens, obj_pairs, obj_givens, classes_room, classes_obj, alpha=1.0):
    """A priors file written by hand, so tests know every count."""
    from objsearch.priors import Priors, Source, save_priors

    s1 = Source("hand-rooms", "object-room", "rooms", set(classes_room), dict(room_givens), dict(room_pairs))
    s2 = Source("hand-objects", "object-object", "images", set(classes_obj), dict(obj_givens), dict(obj_pairs))
    save_priors(Priors([s1, s2], alpha=alpha), path)
    return path


@pytest.fixture
def six_room(tmp_path):
    """A 6x6-cell room at 1 m/cell inside a wall ring, one 2x2 table of p(o_s)=0.5."""
    art = """
        ########
        #......#
        #......#
        #......#
        #......#
        #......#
        #......#
        ########
    """
    m = write_ascii_map(tmp_path, art, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "k", "type": "kitchen", "polygon": box(1, 1, 7, 7)}],
                    objects=[{"id": "t", "class": "dining table", "confidence": 0.5, "footprint": box(2, 2, 4, 4)}])
    return w


_ROBOT_PRIORS: list[Path] = []


def robot_priors() -> Path:
    """A priors file for the robot-bridge tests (test_robot.py, test_ros1.py): the shipped
    object–object and support counts, and a room prior of its own that ranks the dining room
    (placement 0's cup stands there) first and the kitchen second for a cup. Those tests time a
    search on the example house; with this file its room order does not move when the shipped room
    priors change (issue #14: a priors fix once broke them). Written once per process."""
    if not _ROBOT_PRIORS:
        import atexit
        import shutil
        import tempfile

        from objsearch.priors import Priors, Source, load_priors, save_priors

        shipped = load_priors(PRIORS)
        rooms = {"dining room": 10, "kitchen": 10, "living room": 10, "bedroom": 10, "playroom": 10, "exercise room": 10}
        hand = Source("robot-test rooms", "object-room", "rooms", {"cup"}, rooms,
                      {("cup", "dining room"): 9, ("cup", "kitchen"): 5, ("cup", "living room"): 1})
        keep = [s for s in shipped.sources if s.kind != "object-room"]
        folder = Path(tempfile.mkdtemp(prefix="objsearch-robot-priors-"))
        atexit.register(shutil.rmtree, folder, True)
        path = folder / "robot_priors.json"
        save_priors(Priors(keep + [hand], alpha=shipped.alpha, proxies=shipped.proxies), path)
        _ROBOT_PRIORS.append(path)
    return _ROBOT_PRIORS[0]
