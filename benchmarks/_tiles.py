"""The example house tiled k × k: the same rooms and objects, repeated, on a map k² times larger.

Tile (i, j) (i-th block row from the bottom, j-th block column) is the house shifted by
(j · width, i · height) metres; tile (0, 0) keeps the original coordinates and room ids, so an
episode in one of its rooms is the same episode as on the house itself. The other tiles' rooms get
``_i_j`` suffixes. Used by benchmarks/scaling.py and the pinning tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
HOUSE = ROOT / "examples/small_house/world.yaml"


def _shift(points, dx, dy):
    return [[round(p[0] + dx, 6), round(p[1] + dy, 6)] for p in points]


def tile_world(k: int, out_dir, src: Path = HOUSE) -> Path:
    """Write ``world.yaml`` + ``map.yaml`` + ``map.pgm`` of the house tiled ``k`` × ``k`` into ``out_dir``."""
    import cv2

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = yaml.safe_load(src.read_text())
    map_doc = yaml.safe_load((src.parent / doc["map"]).read_text())
    img = cv2.imread(str(src.parent / map_doc["image"]), cv2.IMREAD_UNCHANGED)
    H, W = img.shape
    res = float(map_doc["resolution"])
    # block row 0 of the image is the top; the original house is the bottom-left block
    cv2.imwrite(str(out_dir / "map.pgm"), np.tile(img, (k, k)))
    (out_dir / "map.yaml").write_text(yaml.safe_dump({**map_doc, "image": "map.pgm"}, sort_keys=False))
    rooms, objects = [], []
    for i in range(k):
        for j in range(k):
            dx, dy = j * W * res, i * H * res
            tag = "" if (i, j) == (0, 0) else f"_{i}_{j}"
            for r in doc["rooms"]:
                rr = {**r, "id": r["id"] + tag, "polygon": _shift(r["polygon"], dx, dy)}
                if r.get("entrance") is not None:
                    rr["entrance"] = _shift([r["entrance"]], dx, dy)[0]
                rooms.append(rr)
            for o in doc.get("objects", []):
                oo = {**o, "id": o["id"] + tag}
                if "footprint" in o:
                    oo["footprint"] = _shift(o["footprint"], dx, dy)
                else:
                    b = o["box"]
                    oo["box"] = {**b, "x": b["x"] + dx, "y": b["y"] + dy}
                objects.append(oo)
    out = {"name": f"{doc.get('name', 'house')} tiled {k}x{k}", "map": "map.yaml", "home": doc.get("home"),
           "rooms": rooms, "objects": objects}
    path = out_dir / "world.yaml"
    path.write_text(yaml.safe_dump(out, sort_keys=False))
    return path
