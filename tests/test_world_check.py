"""`world check`: each fault a search would refuse or misuse, one line each, all in one run.

The house is drawn by hand, 40 x 30 cells of 0.1 m (4 m x 3 m, origin (0, 0)); a cell (row, col)
has its centre at x = 0.1 col + 0.05, y = 2.95 - 0.1 row::

    cols 1-19   kitchen (A): a pillar at rows 5-6 cols 5-6, unknown space at rows 24-25 cols 3-4
    col 20      a wall, with a door at rows 12-17
    cols 20-38  living room (B), less the bathroom and the niche
    closet      rows 1-7 cols 32-38 behind the walls row 8 and col 31 (door at rows 3-6): bathroom (C)
    niche       rows 20-28 cols 35-36 between the walls cols 34 and 37: 2 cells wide, in no room

The robot's radius is 0.18 m: a cell fits it when no blocked cell lies within 1.8 cells, i.e. its 8
neighbours are all open (the next blocked cells are 2 cells = 0.2 m away).

Free cells: 38 x 28 = 1064 inside the border, less the wall col 20 (22), the closet's walls (8 on
row 8, 7 on col 31, less the door's 4: 11), the pillar (4), the unknown patch (4) and the niche's
walls (18): 1005.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from objsearch.world import check_world, load_world

from .conftest import EXAMPLE, PRIORS, ROOT, box, write_ascii_map

R = 0.18  # [m] the robot's radius in every check here


def art(closet_door=True):
    g = np.full((30, 40), ".")
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = "#"
    g[1:29, 20] = "#"
    g[12:18, 20] = "."  # the door between kitchen and living room
    g[8, 31:39] = "#"
    g[1:9, 31] = "#"
    if closet_door:
        g[3:7, 31] = "."
    g[5:7, 5:7] = "#"  # a pillar
    g[24:26, 3:5] = "?"  # not mapped
    g[20:29, 34] = g[20:29, 37] = "#"  # the niche's walls
    return "\n".join("".join(row) for row in g)


LIVING = [[2.0, 0.1], [3.4, 0.1], [3.4, 1.0], [3.8, 1.0], [3.8, 0.1], [3.9, 0.1], [3.9, 2.1], [3.1, 2.1],
          [3.1, 2.9], [2.0, 2.9]]


def base_doc():
    return copy.deepcopy({
        "map": "map.yaml",
        "home": {"x": 1.05, "y": 0.75, "yaw": 0.0},  # row 22, col 10
        "rooms": [
            {"id": "kitchen", "type": "kitchen", "polygon": box(0.1, 0.1, 2.0, 2.9), "entrance": [1.05, 1.45]},
            {"id": "living", "type": "living room", "polygon": LIVING, "entrance": [2.45, 1.45]},
            {"id": "bath", "type": "bathroom", "polygon": box(3.1, 2.1, 3.9, 2.9), "entrance": [3.55, 2.55]},
        ],
        # rows 6-9, cols 12-17: 24 cells in the kitchen
        "objects": [{"id": "table_1", "class": "dining table",
                     "box": {"x": 1.5, "y": 2.2, "yaw": 0.0, "length": 0.6, "width": 0.4}}],
    })


def write(tmp_path, doc, closet_door=True):
    write_ascii_map(tmp_path, art(closet_door), resolution=0.1)
    p = tmp_path / "world.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def check(tmp_path, doc, closet_door=True):
    p = write(tmp_path, doc, closet_door)
    errors, warnings = check_world(p, robot_radius_m=R)
    prefix = f"{p}: "
    assert all(m.startswith(prefix) for m in errors + warnings)
    return [e[len(prefix):] for e in errors], [w[len(prefix):] for w in warnings]


def test_the_hand_drawn_house_is_valid(tmp_path):
    p = write(tmp_path, base_doc())
    assert check_world(p, robot_radius_m=R) == ([], [])
    w = load_world(p)
    assert int(w.map.free.sum()) == 1005
    # the niche (18 free cells, 0.2 m wide) lies in no room, and is a sliver: not reported
    assert int((w.map.free & (w.room_labels < 0)).sum()) == 18


def changed(edit):
    doc = base_doc()
    edit(doc)
    return doc


# (what the world changes, the closet's door open, the errors, the warnings): one fault each
ENTRANCE_ON_A_WALL = "rooms[0].entrance: (0.55, 2.45) lies on a wall or obstacle (an occupied cell of the map): " \
                     "a search cannot start there"
NO_ENTRANCE = "rooms[1].entrance: room 'living' has no entrance: `--start entrance`, `--protocol room` and " \
              "benchmark's entrance starts refuse the world when they start in it"
NO_ENTRANCE_NO_HOME = "rooms[1].entrance: room 'living' has no entrance, and the world no home: search and " \
                      "simulate start at the entrance of the first room searched"
CUT_OFF = "rooms[2].entrance: (3.55, 2.55): the entrance of 'bath' cannot be reached from {} by a robot of " \
          "radius 0.18 m (no path between them keeps the radius)"
NARROW = "rooms[3]: room 'pantry' is too narrow for the robot: no cell of it is more than 0.18 m from walls, " \
         "unknown space and furniture (the most it has is 0.10 m): the search refuses it"
HOME_UNDER_TABLE = "home: (1.55, 2.25) is not a free cell (a wall, unknown space or under a mapped object): the " \
                   "robot cannot start there"
OVERLAP = "rooms[1].polygon: room 'living' overlaps kitchen on {} cells"
OUTSIDE_MAP = "objects[{}].footprint: point (4.1, 1.6) lies outside the map [0, 4] x [0, 3]"
TYPO_TYPE = "rooms[1].type: unknown room type 'dinning room': did you mean 'dining room'?"
TYPO_CLASS = "objects[0].class: unknown object class 'dining tabel': did you mean 'dining table'?"
# the shelf: rows 23-24, cols 13-22 (20 cells); cols 13-19 kitchen, 20 the wall (0.1 m from the
# kitchen: within the 0.15 m margin), 21-22 living room: 4 cells = 0.04 m², 20 % of it, beyond
CROSSES = "objects[1].footprint: object 'shelf_1' reaches 0.04 m² (20% of it) more than 0.15 m beyond its room " \
          "'kitchen', into room 'living', over 2 occupied cell(s): it crosses a wall: eq. (2) puts its prior there"
SHELF = {"id": "shelf_1", "class": "bookshelf", "box": {"x": 1.8, "y": 0.6, "yaw": 0.0, "length": 1.0, "width": 0.2}}
# cols 36-39 of rows 14-15; its corner (4.1, 1.6) lies beyond the map's right edge x = 4
SPILLS = {"id": "tv_1", "class": "tv", "box": {"x": 3.85, "y": 1.5, "yaw": 0.0, "length": 0.5, "width": 0.2}}
PANTRY = {"id": "pantry", "type": "pantry", "polygon": box(3.5, 0.1, 3.7, 1.0), "entrance": [3.55, 0.55]}


def _set(path, value):
    def edit(doc):
        target = doc
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = value
    return edit


CASES = {
    "entrance on a wall": (_set(("rooms", 0, "entrance"), [0.55, 2.45]), True, [ENTRANCE_ON_A_WALL], []),
    # rows 24-25, cols 3-4 are not mapped
    "entrance in unknown space": (_set(("rooms", 0, "entrance"), [0.35, 0.55]), True,
                                  ["rooms[0].entrance: (0.35, 0.55) lies in unknown space (not mapped): a search "
                                   "cannot start there"], []),
    "entrance under furniture": (_set(("rooms", 0, "entrance"), [1.55, 2.25]), True,
                                 ["rooms[0].entrance: (1.55, 2.25) lies under mapped object 'table_1': a search "
                                  "cannot start there"], []),
    # row 1 touches the border wall; row 2 is the first whose 8 neighbours are free
    "entrance too close to a wall": (_set(("rooms", 0, "entrance"), [1.05, 2.85]), True,
                                     ["rooms[0].entrance: (1.05, 2.85) is within 0.18 m of a wall, unknown space or "
                                      "furniture: a robot of radius 0.18 m cannot stand there; the nearest cell it "
                                      "fits on is (1.05, 2.75): a search cannot start there"], []),
    "entrance cut off": (lambda doc: None, False, [CUT_OFF.format("home")], []),
    "home on a wall": (_set(("home",), {"x": 0.65, "y": 2.35, "yaw": 0.0}), True,
                       ["home: (0.65, 2.35) is not a free cell (a wall, unknown space or under a mapped object): the "
                        "robot cannot start there"], []),
    "home too close to a wall": (_set(("home",), {"x": 1.05, "y": 0.15, "yaw": 0.0}), True,
                                 ["home: (1.05, 0.15) is within 0.18 m of a wall, unknown space or furniture: a robot "
                                  "of radius 0.18 m cannot stand there; the nearest cell it fits on is (1.05, 0.25): "
                                  "the robot cannot start there"], []),
    # the closet shut with the home inside: the kitchen and the living room outvote it
    "home cut off": (_set(("home",), {"x": 3.55, "y": 2.35, "yaw": 0.0}), False,
                     ["home: (3.55, 2.35): home cannot be reached from the other rooms by a robot of radius 0.18 m "
                      "(no path between them keeps the radius)",
                      "rooms[2].entrance: (3.55, 2.55): the entrance of 'bath' cannot be reached from the other rooms "
                      "by a robot of radius 0.18 m (no path between them keeps the radius)"], []),
    # with a home the default start is home: only `--start entrance` and the like refuse it
    "room without an entrance": (lambda doc: doc["rooms"][1].pop("entrance"), True, [], [NO_ENTRANCE]),
    "room without an entrance, world without a home": (lambda doc: doc["rooms"][1].pop("entrance") and
                                                       doc.pop("home"), True, [NO_ENTRANCE_NO_HOME], []),
    "room too narrow": (lambda doc: doc["rooms"].append(dict(PANTRY)), True, [NARROW], []),
    # kitchen's cols 18-19 (2 x 28 cells) also in the living room's polygon
    "overlapping rooms": (lambda doc: doc["rooms"][1]["polygon"].__setitem__(0, [1.8, 0.1]) or
                          doc["rooms"][1]["polygon"].__setitem__(-1, [1.8, 2.9]), True, [OVERLAP.format(56)], []),
    "furniture outside the map": (lambda doc: doc["objects"].append(SPILLS), True, [OUTSIDE_MAP.format(1)], []),
    "furniture across a wall": (lambda doc: doc["objects"].append(SHELF), True, [], [CROSSES]),
    # the bathroom's 49 cells and its door's 4 in no room: 53 of 1005 free cells, 5.3 %; the cell
    # nearest their centroid (row 4.04, col 34.70) is (4, 35)
    "free space in no room": (lambda doc: doc["rooms"].pop(2), True, [],
                              ["rooms: 5.3% of the free space (0.53 m², 53 cells) lies in no room: no target is "
                               "looked for there; the largest part (0.53 m², 1 part(s) in all) is around (3.55, 2.55), "
                               "within [3.10, 3.90] x [2.20, 2.90]"]),
    "misspelt room type": (_set(("rooms", 1, "type"), "dinning room"), True, [TYPO_TYPE], []),
    "misspelt class": (_set(("objects", 0, "class"), "dining tabel"), True, [TYPO_CLASS], []),
    "an alias for a class": (_set(("objects", 0, "class"), "sofa"), True,
                             ["objects[0].class: object class 'sofa': write 'couch', the vocabulary's name for it (the "
                              "priors are looked up by the name as written)"], []),
}


@pytest.mark.parametrize("case", list(CASES))
def test_each_fault_is_one_line(tmp_path, case):
    edit, door, errors, warnings = CASES[case]
    assert check(tmp_path, changed(edit), closet_door=door) == (errors, warnings)


def all_faults():
    doc = base_doc()
    doc["home"] = {"x": 1.55, "y": 2.25, "yaw": 0.0}  # under the table
    kitchen, living, bath = doc["rooms"]
    kitchen["polygon"] = box(0.1, 0.1, 2.0, 2.5)  # rows 1-4 left out
    kitchen["entrance"] = [0.55, 2.45]  # the pillar
    living["polygon"] = [[1.8, 0.1]] + LIVING[1:-1] + [[1.8, 2.9]]  # over the kitchen's cols 18-19
    living["type"] = "dinning room"
    del living["entrance"]
    doc["rooms"].append(dict(PANTRY))
    doc["objects"][0]["class"] = "dining tabel"
    doc["objects"] += [SHELF, SPILLS]
    return doc


def test_every_fault_in_one_run(tmp_path):
    errors, warnings = check(tmp_path, all_faults(), closet_door=False)
    # rows 1-4 x cols 1-17 in no room (cols 18-19 are the living room's): 68 of 1001 free cells
    # (the shut door's 4 are walls), 6.8 %; nearest the centroid (row 2.5, col 9): (2, 9), first of a tie
    stray = ("rooms: 6.8% of the free space (0.68 m², 68 cells) lies in no room: no target is looked for there; the "
             "largest part (0.68 m², 1 part(s) in all) is around (0.95, 2.75), within [0.10, 1.80] x [2.50, 2.90]")
    # the kitchen now stops at row 4: the living room's polygon shares its cols 18-19 on rows 5-28
    assert sorted(errors) == sorted([OUTSIDE_MAP.format(2), OVERLAP.format(48), HOME_UNDER_TABLE, ENTRANCE_ON_A_WALL,
                                     CUT_OFF.format("the other rooms"), NARROW, TYPO_TYPE, TYPO_CLASS])
    assert len(errors) == 8
    assert sorted(warnings) == sorted([stray, CROSSES, NO_ENTRANCE])


def test_cli_lists_every_fault_and_fails(tmp_path):
    from objsearch_cli.main import cli

    p = write(tmp_path, all_faults(), closet_door=False)
    r = CliRunner().invoke(cli, ["world", "check", str(p), "--set", "robot.radius_m=0.18"])
    assert r.exit_code == 1, r.output
    lines = r.stderr.splitlines()
    assert sum(line.startswith(f"error: {p}: ") for line in lines) == 8
    assert sum(line.startswith(f"warning: {p}: ") for line in lines) == 3
    assert lines[-1] == f"objsearch: error: {p}: 8 problem(s) found"
    assert "Traceback" not in r.output and r.stdout == ""


def test_cli_radius_from_the_profile(tmp_path):
    """A robot of radius 0.05 m fits the niche: the pantry is then a room like another."""
    from objsearch_cli.main import cli

    p = write(tmp_path, changed(lambda doc: doc["rooms"].append(dict(PANTRY))))
    assert CliRunner().invoke(cli, ["world", "check", str(p), "--set", "robot.radius_m=0.18"]).exit_code == 1
    r = CliRunner().invoke(cli, ["-q", "world", "check", str(p), "--set", "robot.radius_m=0.05"])
    assert r.exit_code == 0 and r.stdout == f"{p}: valid\n", r.output


def test_parse_errors_do_not_hide_the_rest(tmp_path):
    """A room that does not parse is left out; the others are still checked, under their own index."""
    doc = base_doc()
    doc["rooms"][0]["polygon"] = [[0, 0], [1, 1]]
    doc["rooms"][1]["type"] = "dinning room"
    doc["objects"].append({"id": "t2", "class": "dining tabel", "confidence": 2.0})
    # what follows from the bad room is not said again: its table outside every room, its floor in
    # no room; the home (on that floor) is fine
    assert check(tmp_path, doc) == (["rooms[0].polygon: expected a list of at least 3 [x, y] points",
                                     "objects[1].confidence: expected a probability in [0, 1], got 2.0",
                                     TYPO_TYPE], [])


def test_suggest():
    from objsearch.vocabulary import load_vocabulary

    v = load_vocabulary()
    assert v.suggest("dinning room") == ["dining room"]
    assert v.suggest("dining tabel") == ["dining table"]
    assert v.suggest("Kichen") == ["kitchen"]
    assert v.suggest("dining bench") == []  # ratio 0.75: a name of its own, not a typo


@pytest.mark.parametrize("world", [EXAMPLE, *sorted((ROOT / "examples" / "houses").glob("*/world.yaml"))],
                         ids=lambda p: p.parent.name)
def test_the_examples_pass(world):
    from objsearch_cli.main import cli

    r = CliRunner().invoke(cli, ["-q", "world", "check", str(world)])
    assert r.exit_code == 0 and r.stdout == f"{world}: valid\n", r.output


def test_what_check_passes_a_search_runs_on(tmp_path):
    """The hand-drawn house, valid, from each start: a whole simulated search finds the cup."""
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.simulation import Placement, run_episode

    p = write(tmp_path, base_doc())
    assert check_world(p, robot_radius_m=R)[0] == []
    world = load_world(p)
    prof = load_profile("default")
    assert prof.config.robot_radius_m == R
    cup = Placement("cup", 1.5, 2.2)  # on the table
    for start in ("home", "entrance"):
        rec = run_episode(world, load_priors(PRIORS), cup, prof.config, prof.make_planner(), seed=0, start=start,
                          robot=prof.robot)
        assert rec["shortest_m"] is not None and rec["found"], rec


def large_world(folder):
    """1000 x 1000 cells (0.05 m), two rooms joined by a 2 m door, 200 chairs well inside them; also
    benchmarks/world_check.py's world."""
    g = np.full((1000, 1000), ".")
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = g[:, 500] = "#"
    g[480:520, 500] = "."
    write_ascii_map(folder, "\n".join("".join(r) for r in g), resolution=0.05)
    objects = [{"id": f"o{i}", "class": "chair", "box": {"x": 2.0 + (i % 20) * 1.1, "y": 2.0 + (i // 20) * 4.5,
                                                         "yaw": 0.3, "length": 0.5, "width": 0.5}} for i in range(200)]
    doc = {"map": "map.yaml", "home": {"x": 10.5, "y": 27.0},
           "rooms": [{"id": "a", "type": "kitchen", "polygon": box(0.05, 0.05, 25.0, 49.95), "entrance": [12.5, 27.0]},
                     {"id": "b", "type": "bedroom", "polygon": box(25.0, 0.05, 49.95, 49.95), "entrance": [30.0, 25.0]}],
           "objects": objects}
    p = folder / "world.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_a_large_world_checks_clean(tmp_path):
    """The large world: no error and no warning (how long the check takes is
    benchmarks/world_check.py's to measure, docs/performance.md)."""
    from objsearch.vocabulary import load_vocabulary

    assert check_world(large_world(tmp_path), robot_radius_m=R, vocabulary=load_vocabulary()) == ([], [])


def test_plot_a_bare_map(tmp_path):
    from objsearch.mapio import load_map
    from objsearch.plotting import grid_step_m, plot_map
    from objsearch_cli.main import cli

    assert (grid_step_m(4.0), grid_step_m(25.0), grid_step_m(30.0), grid_step_m(0.5)) == (0.2, 1.0, 2.0, 0.1)
    m = write_ascii_map(tmp_path, art(), resolution=0.1)
    info = plot_map(load_map(m), tmp_path / "direct.png")
    # every cell is mapped (the border is wall): the whole 4 m x 3 m, 25 lines at most: 0.2 m
    assert info["grid_m"] == 0.2 and info["title"] == "map.yaml: 40 x 30 cells of 0.1 m, grid 0.2 m"
    out = tmp_path / "map.png"
    r = CliRunner().invoke(cli, ["world", "plot", str(m), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "grid every 0.2 m" in r.stderr
    r = CliRunner().invoke(cli, ["world", "plot", str(m), "-o", str(out)])
    assert r.exit_code == 1 and "Traceback" not in r.output  # no --overwrite
    r = CliRunner().invoke(cli, ["world", "plot", str(m), "-o", str(out), "--overwrite", "--grid-m", "1"])
    assert r.exit_code == 0, r.output
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".")]  # no temporary file left
    r = CliRunner().invoke(cli, ["world", "plot", str(m), "-o", str(out), "--overwrite", "--grid-m", "0.001"])
    assert r.exit_code == 1 and "grid_m: 0.001 m draws 4000 lines" in r.stderr and "Traceback" not in r.output


def test_part_of_a_room_out_of_reach(tmp_path):
    """The closet shut inside the living room: its 5 x 5 cells the robot fits on (rows 2-6, cols
    33-37: 0.25 m²) are out of reach, the rest of the room is not: a warning, not an error."""
    doc = base_doc()
    doc["rooms"].pop(2)
    doc["rooms"][1]["polygon"] = LIVING[:6] + [[3.9, 2.9], [2.0, 2.9]]
    p = write(tmp_path, doc, closet_door=False)
    w = load_world(p)
    fits = int((w.passable(R) & (w.room_labels == 1)).sum())
    errors, warnings = check_world(p, robot_radius_m=R)
    assert errors == []
    assert warnings == [f"{p}: rooms[1]: {100 * 25 / fits:.1f}% of the cells of room 'living' the robot fits on "
                        "(0.25 m²) cannot be reached from home by a robot of radius 0.18 m: the search may plan a "
                        "look from there"]
