"""Results pinned (issue #18): speed-ups leave every strategy's episodes exactly as they were.

The records in tests/data/golden_episodes.jsonl were computed by the code before the speed-ups
(see tests/golden.py for when rewriting them is legitimate). A second check needs no file: the
same room episode on the house tiled 2 × 2 is the same episode, since the work of a look must not
depend on what lies outside the room.
"""

from __future__ import annotations

import json
import sys

import pytest

from tests.golden import CASES, GOLDEN, ROOT, episodes


@pytest.fixture(scope="module")
def recomputed():
    return episodes()


def test_golden_file_covers_the_cases():
    cases = [json.loads(line)["case"] for line in GOLDEN.read_text().splitlines()]
    assert cases == [list(c) for c in CASES]


@pytest.mark.parametrize("k", range(len(CASES)), ids=["-".join(map(str, c)) for c in CASES])
def test_episode_unchanged(recomputed, k):
    want = json.loads(GOLDEN.read_text().splitlines()[k])
    assert recomputed[k] == want


def test_room_episodes_do_not_see_the_rest_of_the_map(tmp_path, recomputed):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from _tiles import tile_world
    finally:
        sys.path.pop(0)
    from objsearch.world import load_world

    tiled = load_world(tile_world(2, tmp_path))
    assert tiled.map.data.shape == (1000, 1000)
    room_cases = [c for c in CASES if c[1] == "room"]
    assert len(room_cases) >= 5
    again = episodes(tiled, room_cases)
    by_case = {tuple(r["case"]): r for r in recomputed}
    for rec in again:
        assert rec == by_case[tuple(rec["case"])]
