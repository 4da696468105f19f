"""Derive ``procthor_houses.json`` (the table ``objsearch world generate`` builds houses from) from
ProcTHOR's published data (allenai/procthor, Apache-2.0; see PROVENANCE.md).

Run once, from the repository root, with the shared data beside it::

    python objsearch/data/derive_procthor.py ../shared/data/procthor objsearch/data/procthor_houses.json

Kept: for each furniture type that stands on the floor (``onFloor``, not pickupable, not structure)
and that ProcTHOR puts in at least one of its four room types, the room weights (0, 1, 2), its
placement flags and every asset's footprint and height (cm); for each receptacle, what stands on
it (counts of the *placement* half of ``datasets.split_receptacles``, seed 14: the other half builds
the shipped support prior, so the corpus's targets are not placed from the counts that prior was
built from); for each pickupable object, its room weights and whether it goes on the floor.
Names are mapped through objsearch's vocabulary (``Sofa`` → ``couch``, ``Mug`` → ``cup``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOMS = {"inKitchens": "kitchen", "inLivingRooms": "living room", "inBedrooms": "bedroom", "inBathrooms": "bathroom"}


def derive(src: Path) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from objsearch.datasets import HALVES, SPLIT_SEED, split_receptacles
    from objsearch.vocabulary import load_vocabulary

    vocab = load_vocabulary()
    assets = json.loads((src / "asset-database.json").read_text())
    ann = json.loads((src / "placement-annotations.json").read_text())
    rec = split_receptacles(json.loads((src / "receptacles.json").read_text()), SPLIT_SEED)[HALVES.index("placement")]

    def rooms(t):
        return {name: int(ann[k].get(t) or 0) for k, name in ROOMS.items()}

    furniture = {}
    for t in sorted(ann["instances"]):
        if not ann["onFloor"].get(t) or ann["isPickupable"].get(t) or ann["isStructure"].get(t):
            continue
        w = rooms(t)
        sizes = sorted({(round(a["boundingBox"]["x"], 2), round(a["boundingBox"]["z"], 2), round(a["boundingBox"]["y"], 2))
                        for a in assets.get(t, [])})
        if not any(w.values()) or not sizes or vocab.map(t) is None:
            continue
        furniture[t] = {
            "class": vocab.map(t),
            "rooms": w,
            "edge": bool(ann["onEdge"].get(t)),
            "middle": bool(ann["inMiddle"].get(t)),
            "multiple": bool(ann["multiplePerRoom"].get(t)),
            "sizes": [list(s) for s in sizes],  # width (x), depth (z), height (y) [m]
        }
    receptacles = {}
    for r, objs in sorted(rec.items()):
        if vocab.map(r) is None:
            continue
        dest = receptacles.setdefault(vocab.map(r), {})
        for o, v in sorted(objs.items()):
            name = vocab.map(o)
            if name:
                dest[name] = dest.get(name, 0) + int(v["count"])
    objects = {}
    for t in sorted(ann["instances"]):
        if not ann["isPickupable"].get(t):
            continue
        name = vocab.map(t)
        if not name:
            continue
        o = objects.setdefault(name, {"rooms": {r: 0 for r in ROOMS.values()}, "floor": False})
        for r, v in rooms(t).items():  # aliases (Mug, Cup -> cup) merge: the larger weight
            o["rooms"][r] = max(o["rooms"][r], v)
        o["floor"] = o["floor"] or bool(ann["onFloor"].get(t))
    return {
        "source": "allenai/procthor (Apache-2.0): asset-database.json, placement-annotations.json, receptacles.json "
                  f"(its placement half, binomial split seed {SPLIT_SEED}); derived by objsearch/data/derive_procthor.py",
        "furniture": furniture,
        "receptacles": receptacles,
        "objects": objects,
    }


if __name__ == "__main__":
    src, dest = Path(sys.argv[1]), Path(sys.argv[2])
    dest.write_text(json.dumps(derive(src), indent=0, sort_keys=True) + "\n")
    print(f"wrote {dest}")
