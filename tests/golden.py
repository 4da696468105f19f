"""Pinned episodes: what every planner does on the example house, so that a change meant to be
faster (issue #18) is seen to leave results alone.

    python -m tests.golden            # print the records the current code gives
    python -m tests.golden --write    # rewrite tests/data/golden_episodes.jsonl

Rewrite the file only with a change that alters the method on purpose (say which in the commit),
never to make a speed-up pass. tests/integration/test_golden.py recomputes every record and compares.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).parent / "data" / "golden_episodes.jsonl"

#: (label, protocol, placement index, seed): every planner, the settings that touch geometry
#: (occlusion, path distances), both updates, the rate planner in and across rooms, both protocols.
#: The labels are those the cases had as strategy names before planners were objects (issue #23).
CASES = [
    ("paper", "house", 0, 0), ("paper", "house", 12, 1), ("paper", "room", 6, 0),
    ("random", "house", 3, 0), ("random", "room", 0, 2),
    ("greedy", "house", 9, 0), ("nearest", "house", 4, 1), ("shubina", "room", 13, 0),
    ("paper+occlusion", "house", 1, 0), ("paper+occlusion", "room", 14, 1),
    ("paper+path", "house", 2, 0), ("paper+bayes", "house", 5, 0), ("paper+here", "room", 10, 0),
    ("paper+rate", "house", 7, 0), ("paper+rate+occlusion", "room", 8, 0),
    ("paper+joint", "house", 11, 0), ("random+occlusion+path", "house", 15, 1),
]

#: label → (planner, --set settings) over the example house's tuned profile (utility, β = 2.2188)
SETTINGS = {
    "paper": ("utility", ()), "random": ("random", ()), "greedy": ("greedy", ()), "nearest": ("nearest", ()),
    "shubina": ("shubina", ()), "paper+occlusion": ("utility", ("sensor.occlusion=true",)),
    "paper+path": ("utility", ("planner.distance=path",)), "paper+bayes": ("utility", ("belief.update=bayes",)),
    "paper+here": ("utility", ("planner.look_from_here=true",)), "paper+rate": ("rate", ()),
    "paper+rate+occlusion": ("rate", ("sensor.occlusion=true",)), "paper+joint": ("rate", ("planner.rooms=joint",)),
    "random+occlusion+path": ("random", ("sensor.occlusion=true", "planner.distance=path")),
}


def episodes(world=None, cases=CASES):
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.simulation import load_placements, run_episode
    from objsearch.world import load_world

    house = ROOT / "examples" / "small_house"
    world = world or load_world(house / "world.yaml")
    priors = load_priors(ROOT / "priors" / "default.json")
    placements = load_placements(house / "targets.yaml")
    out = []
    for label, protocol, i, seed in cases:
        planner, sets = SETTINGS[label]
        prof = load_profile(house / "profile.yaml", sets, planner)
        rec = run_episode(world, priors, placements[i], prof.config, prof.make_planner(), seed=seed, robot=prof.robot,
                          in_room=protocol == "room")
        out.append({"case": [label, protocol, i, seed], **rec})
    return out


def main(argv):
    recs = episodes()
    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in recs)
    if "--write" in argv:
        GOLDEN.write_text(text)
        print(f"wrote {len(recs)} records to {GOLDEN}", file=sys.stderr)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main(sys.argv[1:])
