"""Pinned episodes (issue #18, #23): what every strategy does on the example house, so that a
change meant to be faster is seen to leave results alone, on any machine.

The records in tests/data/golden_episodes.jsonl were computed by tests/golden.py (see there for
when rewriting them is legitimate). Discrete outcomes (found, success, how many segments and
viewpoints, which rooms, passes) must be exactly the pinned ones; continuous values (distance,
time, coverage, SPL, shortest path, the path's points) within the tolerances below, since their
last bits follow the order in which a library adds (BLAS, scipy's filters, numpy's pairwise sums)
and that order differs between CPUs and versions. The search's choices do not: ties within float
noise go to the lower index (objsearch.utility.tie_key). A second check needs no file: the same
room episode on the house tiled 2 × 2 is the same episode, since the work of a look must not
depend on what lies outside the room.
"""

from __future__ import annotations

import json
import math
import sys

import pytest

from tests.golden import CASES, GOLDEN, ROOT, episodes

#: outcomes compared exactly: a different value is a different search
DISCRETE = ("found", "success", "segments", "viewpoints", "rooms_searched", "first_room", "target_room", "passes")

#: [m] distance_m and shortest_m are written to 4 decimals (0.1 mm); an unchanged path changes them
#: only by round-off (~1e-12 m), so 1 mm is one rounding step on each side with room to spare,
#: and far below a changed path (at least one 5 cm cell)
DISTANCE_TOL_M = 1e-3
#: [s] time_s is written to 3 decimals; the clock sums drives, turns and looks (round-off ~1e-10 s):
#: 10 ms, while one look or a turn between segments costs seconds
TIME_TOL_S = 1e-2
#: coverage and spl are written to 4 decimals; coverage is a ratio of cell counts and spl a ratio
#: of distances, so they move only when a value on a rounding boundary rounds the other way: two
#: steps of the last digit (one cell of a room is ~1e-4 of its area, so a real change shows)
RATIO_TOL = 2e-4
#: [m] path points are cell centres written to 3 decimals: a point moves by round-off only, a
#: changed path by a whole cell (>= 2.5 cm)
PATH_TOL_M = 1e-3
#: relative tolerance for any other float a record holds (target positions, settings): they are
#: inputs or simple functions of them
OTHER_RTOL = 1e-9

TOLERANCES = {"distance_m": DISTANCE_TOL_M, "shortest_m": DISTANCE_TOL_M, "time_s": TIME_TOL_S,
              "coverage": RATIO_TOL, "spl": RATIO_TOL}


def differences(got, want, key="", tol=None) -> list[str]:
    """Where ``got`` and ``want`` (records, or parts of them) differ beyond the tolerances above:
    one line per difference, none when they agree."""
    if isinstance(want, dict) and isinstance(got, dict):
        out = [f"{key}.{k}: missing" for k in want if k not in got] + [f"{key}.{k}: unexpected" for k in got if k not in want]
        for k in want.keys() & got.keys():
            out += differences(got[k], want[k], f"{key}.{k}" if key else k,
                               PATH_TOL_M if k == "path" else TOLERANCES.get(k, tol))
        return out
    if isinstance(want, list) and isinstance(got, list):
        if len(got) != len(want):
            return [f"{key}: {len(got)} items, pinned {len(want)}"]
        return [d for k, (g, w) in enumerate(zip(got, want)) for d in differences(g, w, f"{key}[{k}]", tol)]
    if key.split(".")[-1] in DISCRETE or isinstance(want, (bool, str, int)) and not isinstance(want, float) \
            or want is None or not isinstance(got, (int, float)) or isinstance(got, bool):
        return [] if got == want and type(got) is type(want) else [f"{key}: {got!r}, pinned {want!r}"]
    ok = math.isclose(got, want, rel_tol=OTHER_RTOL, abs_tol=0) if tol is None else abs(got - want) <= tol
    return [] if ok else [f"{key}: {got!r}, pinned {want!r} (tolerance {tol if tol is not None else f'{OTHER_RTOL} rel'})"]


def assert_same_episode(got, want):
    diff = differences(got, want)
    assert not diff, f"{want.get('case')}: " + "; ".join(diff[:8]) + (f" (+{len(diff) - 8} more)" if len(diff) > 8 else "")


@pytest.fixture(scope="module")
def recomputed():
    return episodes()


def test_golden_file_covers_the_cases():
    cases = [json.loads(line)["case"] for line in GOLDEN.read_text().splitlines()]
    assert cases == [list(c) for c in CASES]


@pytest.mark.parametrize("k", range(len(CASES)), ids=["-".join(map(str, c)) for c in CASES])
def test_episode_unchanged(recomputed, k):
    want = json.loads(GOLDEN.read_text().splitlines()[k])
    assert_same_episode(recomputed[k], want)


def test_the_comparison_tells_noise_from_a_change():
    """Round-off within the tolerances passes; a different count, room or path point fails."""
    want = json.loads(GOLDEN.read_text().splitlines()[0])
    assert not differences(dict(want), want)
    noisy = {**want, "time_s": want["time_s"] + 0.004, "distance_m": want["distance_m"] - 1e-4,
             "coverage": want["coverage"] + 1e-4, "path": [[x + 4e-4, y] for x, y in want["path"]]}
    assert not differences(noisy, want)
    for change in ({"segments": want["segments"] + 1}, {"found": not want["found"]}, {"first_room": "hall"},
                   {"time_s": want["time_s"] + 2.0}, {"path": want["path"][:-1]},
                   {"path": [[x + 0.025, y] for x, y in want["path"]]}, {"segments": float(want["segments"])}):
        assert differences({**want, **change}, want), change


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
        assert_same_episode(rec, by_case[tuple(rec["case"])])
