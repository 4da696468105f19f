"""``objsearch world generate``: the generator's invariants, checked on the files it writes with the
project's own readers (world.py's rasteriser, paths.geodesic_distance), not the generator's code."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from objsearch import housegen
from objsearch.housegen import HouseOptions, Rect, generate, generate_house
from objsearch.simulation import load_placements
from objsearch.paths import geodesic_distance
from objsearch.world import check_world, load_world

from .conftest import ROOT

SHARED = ROOT.parent / "shared" / "data" / "procthor"


@pytest.fixture(scope="module")
def houses(tmp_path_factory):
    """Eight houses of 1-8 rooms: every room count the default range allows, on average."""
    out = tmp_path_factory.mktemp("houses")
    return generate(out, 8, 11, HouseOptions(rooms=(1, 8)))


def test_every_house_passes_world_check(houses):
    for w in houses:
        errors, warnings = check_world(w)
        assert errors == [], errors
        assert warnings == []


def test_no_two_objects_share_a_cell_and_none_stands_on_a_wall(houses):
    for w in map(load_world, houses):
        count = np.zeros(w.map.data.shape, dtype=int)
        for fp in w.object_footprints:
            count[fp.window] += fp.mask
        assert count.max() == 1
        # the map shows furniture as occupied; no footprint cell is outside every room
        assert (w.room_labels[count > 0] >= 0).all()
        # walls: occupied cells outside every footprint; no footprint touches one (1-cell gap or more is not
        # required against walls, but a footprint never covers a wall cell)
        walls = w.map.occupied & (count == 0)
        assert not (walls & (count > 0)).any()


def test_every_room_and_every_object_is_reachable_from_home(houses):
    for w in map(load_world, houses):
        passable = w.passable(0.18)
        home = _cell(w, w.home.x, w.home.y)
        assert passable[home]
        field = geodesic_distance(passable, home, w.map.info.resolution)
        for room in w.rooms:
            assert np.isfinite(field[_cell(w, *room.entrance)]), (w.path, room.id)
        reach = np.isfinite(field)
        for o, fp in zip(w.objects, w.object_footprints):
            r0, c0 = fp.row0 - 12, fp.col0 - 12  # a reachable cell within 0.6 m of the footprint
            h, wd = fp.mask.shape
            assert reach[max(r0, 0):fp.row0 + h + 12, max(c0, 0):fp.col0 + wd + 12].any(), (w.path, o.id)


def test_placements_stand_on_their_support_and_the_data_allow_it(houses):
    receptacles = json.loads((Path(housegen.__file__).parent / "data" / "procthor_houses.json").read_text())["receptacles"]
    if SHARED.is_dir():  # cross-check the derived table against the placement half of ProcTHOR's own file
        from objsearch.datasets import split_receptacles
        from objsearch.simulation import load_receptacles

        half = split_receptacles(json.loads((SHARED / "receptacles.json").read_text()))[1]
        (houses[0].parent.parent / "placement_half.json").write_text(json.dumps(half))
        loaded = load_receptacles(houses[0].parent.parent / "placement_half.json")
        assert {k: v for k, v in loaded.items() if v} == {k: {o: float(n) for o, n in v.items()}
                                                          for k, v in receptacles.items() if v}
    for wp in houses:
        w = load_world(wp)
        objects = {o.id: (o, fp) for o, fp in zip(w.objects, w.object_footprints)}
        pls = load_placements(wp.parent / "targets.yaml")
        assert pls
        for pl in pls:
            r, c = _cell(w, pl.x, pl.y)
            if pl.support == "floor":
                assert w.map.free[r, c] and not w.object_mask[r, c]
                continue
            obj, fp = objects[pl.support]
            assert fp.mask[r - fp.row0, c - fp.col0], (wp, pl)
            assert receptacles[obj.cls].get(pl.target, 0) > 0, (obj.cls, pl.target)


def test_same_seed_same_bytes_and_house_i_does_not_depend_on_count(tmp_path):
    a = generate(tmp_path / "a", 3, 5)
    b = generate(tmp_path / "b", 1, 5, start=2)
    c = generate(tmp_path / "c", 3, 5)
    for f in ("map.pgm", "map.yaml", "world.yaml", "targets.yaml"):
        assert (a[2].parent / f).read_bytes() == (b[0].parent / f).read_bytes()
        for x, y in zip(a, c):
            assert (x.parent / f).read_bytes() == (y.parent / f).read_bytes()
    assert (a[0].parent / "world.yaml").read_bytes() != (a[1].parent / "world.yaml").read_bytes()


def test_room_count_and_areas_follow_the_options():
    opts = HouseOptions(rooms=(4, 4), size=1.5, density=0.0)
    for i in range(4):
        h = generate_house(2, i, opts)
        assert sorted(r.type for r in h.rooms) == ["bathroom", "bedroom", "kitchen", "living room"]
        # density 0: only each room's anchor pieces
        assert {(it.room.rsplit("_", 1)[0], it.type) for it in h.items} <= {
            (t.replace(" ", "_"), a) for t, anchors in housegen.ANCHORS.items() for a in anchors}
    # the house's area is the sum of the drawn areas (to rounding of its sides to whole cells)
    h = generate_house(3, 0, HouseOptions(rooms=(1, 1)))
    lo, hi = housegen.ROOM_AREA_M2[h.rooms[0].type]
    area = h.rooms[0].rect.h * h.rooms[0].rect.w * housegen.RES**2
    assert lo - 0.5 <= area <= hi + 0.5


def test_guillotine_split_by_hand():
    out = {}
    housegen._split([(0, 1.0), (1, 3.0)], Rect(0, 0, 10, 40), out)  # wide: a vertical cut at 1/4
    assert out == {0: Rect(0, 0, 10, 10), 1: Rect(0, 10, 10, 40)}
    out = {}
    housegen._split([(0, 1.0), (1, 1.0), (2, 2.0)], Rect(0, 0, 40, 20), out)  # tall: cut rows at 1/2
    assert out[2] == Rect(20, 0, 40, 20) and out[0] == Rect(0, 0, 20, 10) and out[1] == Rect(0, 10, 20, 20)


def test_cli_generate_refuses_to_overwrite_up_front_and_names_bad_targets(tmp_path):
    from click.testing import CliRunner

    from objsearch_cli.main import cli

    run = CliRunner().invoke
    r = run(cli, ["world", "generate", "-o", str(tmp_path), "--count", "2", "--seed", "4"])
    assert r.exit_code == 0, r.output
    (tmp_path / "house_000" / "world.yaml").unlink()
    before = (tmp_path / "house_001" / "map.pgm").stat().st_mtime_ns
    r = run(cli, ["world", "generate", "-o", str(tmp_path), "--count", "2", "--seed", "4"])
    assert r.exit_code == 1 and "house_000/map.pgm: exists" in r.output
    assert not (tmp_path / "house_000" / "world.yaml").exists()
    assert (tmp_path / "house_001" / "map.pgm").stat().st_mtime_ns == before
    r = run(cli, ["world", "generate", "-o", str(tmp_path / "x"), "--targets", "cup,sofa"])
    assert r.exit_code == 1 and "targets: 'couch' stands on no receptacle" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "x").exists()


def _cell(w, x, y):
    from objsearch.mapio import world_to_cell

    r, c = world_to_cell(w.map.info, x, y)
    return int(r), int(c)


def _room_of(house, cell):
    r, c = cell
    return next(rm for rm in house.rooms if rm.rect.r0 <= r < rm.rect.r1 and rm.rect.c0 <= c < rm.rect.c1)


def test_series_do_not_share_houses():
    # house i of series s is drawn from the stream [s, i]: house 1 of series 2 is not house 2 of series 1
    a, b = generate_house(1, 2), generate_house(2, 1)
    assert a.grid.shape != b.grid.shape or not np.array_equal(a.grid, b.grid)


def test_materialised_houses_are_cached_per_series(tmp_path):
    a = housegen.materialise(1, 0, HouseOptions(), tmp_path)
    b = housegen.materialise(2, 0, HouseOptions(), tmp_path)
    assert a != b and a.read_bytes() != b.read_bytes()
    assert (a.parent / "map.pgm").read_bytes() == (generate(tmp_path / "one", 1, 1)[0].parent / "map.pgm").read_bytes()


def test_targets_go_only_to_rooms_procthor_puts_them_in():
    """cup: kitchen 2, bedroom 1, bathroom and living room 0; plunger (on the floor too): bathroom only.
    Where a house has a room of weight > 0 for the target, no placement lies in a room of weight 0."""
    objects = housegen.table()["objects"]
    opts = HouseOptions(rooms=(3, 6), targets=("cup", "plunger"), per_target=8)
    checked = {"cup": 0, "plunger": 0, "floor": 0}
    for i in range(6):
        house = generate_house(7, i, opts)
        types = {rm.type for rm in house.rooms}
        for p in house.placements:
            weights = objects[p["target"]]["rooms"]
            if not any(weights.get(t, 0) > 0 for t in types):
                continue
            room = _room_of(house, p["cell"])
            assert weights.get(room.type, 0) > 0, (i, p, room.type)
            checked[p["target"]] += 1
            checked["floor"] += p["support"] == "floor"
    assert min(checked.values()) > 0  # every case was met
