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


@pytest.fixture(scope="module", params=["home", "procthor"])
def houses(tmp_path_factory, request):
    """Eight houses of 1-8 rooms of each style: every room count the default range allows, on average."""
    out = tmp_path_factory.mktemp(f"houses_{request.param}")
    return generate(out, 8, 11, HouseOptions(rooms=(1, 8), style=request.param))


def test_every_house_passes_world_check(houses):
    for w in houses:
        errors, warnings = check_world(w)
        assert errors == [], errors
        if "houses_procthor" in str(w):
            # the old generator lets furniture cut off a pocket of floor; world check's coverage check
            # (newer than it) warns. Kept: the procthor style must stay byte for byte what it was.
            warnings = [m for m in warnings if "cannot be reached from home" not in m]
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
            style = housegen.STYLES["home" if "houses_home" in str(wp) else "procthor"]
            assert obj.cls not in style.not_supports, (obj.cls, pl.target)
            assert receptacles[style.support_proxy.get(obj.cls, obj.cls)].get(pl.target, 0) > 0, (obj.cls, pl.target)


def test_same_seed_same_bytes_and_house_i_does_not_depend_on_count(tmp_path):
    a = generate(tmp_path / "a", 3, 5)
    b = generate(tmp_path / "b", 1, 5, start=2)
    c = generate(tmp_path / "c", 3, 5)
    for f in ("map.pgm", "map.yaml", "world.yaml", "targets.yaml"):
        assert (a[2].parent / f).read_bytes() == (b[0].parent / f).read_bytes()
        for x, y in zip(a, c):
            assert (x.parent / f).read_bytes() == (y.parent / f).read_bytes()
    assert (a[0].parent / "world.yaml").read_bytes() != (a[1].parent / "world.yaml").read_bytes()


@pytest.mark.parametrize("style", ["home", "procthor"])
def test_room_count_and_areas_follow_the_options(style):
    opts = HouseOptions(rooms=(4, 4), size=1.5, density=0.0, style=style)
    for i in range(4):
        h = generate_house(2, i, opts)
        assert sorted(r.type for r in h.rooms) == ["bathroom", "bedroom", "kitchen", "living room"]
        # density 0: only each room's anchor pieces
        assert {(it.room.rsplit("_", 1)[0], it.type) for it in h.items} <= {
            (t.replace(" ", "_"), a) for t, anchors in housegen.ANCHORS.items() for a in anchors}
    # the house's area is the sum of the drawn areas (to rounding of its sides to whole cells)
    for i in range(3):
        h = generate_house(3, i, HouseOptions(rooms=(1, 1), style=style))
        lo, hi = housegen.STYLES[style].room_area_m2[h.rooms[0].type]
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
    c = housegen.materialise(1, 0, HouseOptions(style="procthor"), tmp_path)
    assert len({a, b, c}) == 3 and len({a.read_bytes(), b.read_bytes(), c.read_bytes()}) == 3
    assert (a.parent / "map.pgm").read_bytes() == (generate(tmp_path / "one", 1, 1)[0].parent / "map.pgm").read_bytes()
    # the procthor series keeps the cache folder name of the old generator (no style in it)
    assert c.parent.parent.name == "s1_1-8_1.0_1.0_cup.laptop.bowl.book.remote.bottle_3"


@pytest.mark.parametrize("style", ["home", "procthor"])
def test_targets_go_only_to_rooms_procthor_puts_them_in(style):
    """cup: kitchen 2, bedroom 1, bathroom and living room 0; plunger (on the floor too): bathroom only.
    Where a house has a room of weight > 0 for the target, no placement lies in a room of weight 0
    (home: a dining room takes the larger of kitchen's and living room's weights, an office bedroom's
    and living room's, a corridor living room's)."""
    objects = housegen.table()["objects"]
    proxy = {"dining room": ("kitchen", "living room"), "home office": ("bedroom", "living room"),
             "corridor": ("living room",)}
    weight = lambda w, t: max(w.get(x, 0) for x in proxy.get(t, (t,)))  # noqa: E731
    opts = HouseOptions(rooms=(3, 6), targets=("cup", "plunger"), per_target=8, style=style)
    checked = {"cup": 0, "plunger": 0, "floor": 0}
    for i in range(8):
        house = generate_house(7, i, opts)
        types = {rm.type for rm in house.rooms}
        for p in house.placements:
            weights = objects[p["target"]]["rooms"]
            if not any(weight(weights, t) > 0 for t in types):
                continue
            room = _room_of(house, p["cell"])
            assert weight(weights, room.type) > 0, (i, p, room.type)
            checked[p["target"]] += 1
            checked["floor"] += p["support"] == "floor"
    assert min(checked.values()) > 0  # every case was met


def test_procthor_style_is_the_old_generator_byte_for_byte(tmp_path):
    """Houses 0-2 of series 1001 (corpora/default.yaml's tune split): the digest of their files as the
    generator before styles wrote them (taken from that code, commit 5bc807d's objsearch/housegen.py).

    Bytes may be compared here, unlike the search's floats: the generator lays out whole 5 cm cells
    (integers drawn from numpy's seeded Generator), writes every coordinate as cells × 0.05 m rounded
    to the millimetre and the map as that grid, so no library's summation order reaches the files;
    a differing digest is a changed house."""
    import hashlib

    h = hashlib.sha256()
    for w in generate(tmp_path, 3, 1001, HouseOptions(style="procthor")):
        for f in ("map.pgm", "map.yaml", "world.yaml", "targets.yaml"):
            h.update((w.parent / f).read_bytes())
    assert h.hexdigest() == "5a5e55c6097373a7b1d9d9e97fcef40310eb6ad315f7747e6b74218f5fb4e1de"


def test_home_room_program_shares_over_many_draws():
    """8-room houses: 4 fixed rooms, a corridor with p = 0.6, then 3 or 4 draws from bedroom 0.35,
    dining room 0.2, office 0.2, bathroom 0.15, living room 0.1 (a second dining room or office
    becomes a bedroom). By hand: P(dining room) = P(office) = 0.6 (1 - 0.8³) + 0.4 (1 - 0.8⁴) = 0.5290;
    mean bedrooms = 1 + 0.6 (3·0.35 + 2 (3·0.2 - 0.488)) + 0.4 (4·0.35 + 2 (4·0.2 - 0.5904)) = 2.4921
    (a second dining room or office draw is a bedroom); mean bathrooms = 1 + 0.15 (0.6·3 + 0.4·4) = 1.51."""
    rng = np.random.default_rng(0)
    n = 4000
    progs = [housegen.room_program(8, rng, housegen.HOME) for _ in range(n)]
    assert all(len(p) == 8 and p[:4] == ["living room", "kitchen", "bedroom", "bathroom"] for p in progs)
    assert all(p.count("dining room") <= 1 and p.count("home office") <= 1 and p.count("corridor") <= 1 for p in progs)
    share = lambda t: sum(t in p for p in progs) / n  # noqa: E731
    mean = lambda t: sum(p.count(t) for p in progs) / n  # noqa: E731
    assert abs(share("corridor") - 0.6) < 0.025  # 4 sigma of a binomial share of 4000: 0.031
    assert abs(share("dining room") - 0.5290) < 0.03 and abs(share("home office") - 0.5290) < 0.03
    assert abs(mean("bedroom") - 2.4921) < 0.05 and abs(mean("bathroom") - 1.51) < 0.04
    # no corridor below five rooms; ProcTHOR's program is unchanged for procthor
    assert not any("corridor" in housegen.room_program(4, rng, housegen.HOME) for _ in range(200))
    assert {t for _ in range(200) for t in housegen.room_program(8, rng, housegen.PROCTHOR)} == {
        "living room", "kitchen", "bedroom", "bathroom"}


def test_visible_share_from_the_entrance_is_calibrated(tmp_path):
    """Measured with the simulator's own rule on the written files (objsearch.housestats): the tune
    houses show 17/36 = 47 % (docs/corpus.md); home houses land near it, procthor's near 90 %
    (the issue's 91 %). 16 houses each of series 3 (about 250 placements): a binomial share's
    standard error is 3 points, the bounds are wide for the houses' own spread."""
    from objsearch.housestats import house_stats, pooled
    from objsearch.profile import load_profile

    sensor = load_profile().config.sensor
    assert housegen.SEEN_RANGE_M == (sensor.d_min_m, sensor.d_max_m)
    share = {}
    for style in ("home", "procthor"):
        ws = generate(tmp_path / style, 16, 3, HouseOptions(style=style))
        share[style] = pooled(house_stats(load_world(w), load_placements(w.parent / "targets.yaml"), sensor)
                              for w in ws).visible_share
    assert 0.35 <= share["home"] <= 0.60, share
    assert share["procthor"] >= 0.80, share


def test_generator_visibility_is_the_simulators(tmp_path):
    """housegen.seen_from on the generator's grid says what target_visible_any says on the written world."""
    from objsearch.profile import load_profile
    from objsearch.simulation import target_visible_any

    sensor = load_profile().config.sensor
    n = {True: 0, False: 0}
    for i in range(4):
        h = generate_house(5, i, HouseOptions(rooms=(4, 7)))
        w = load_world(housegen.write_house(h, tmp_path / str(i)))
        opaque = housegen.opaque_cells(h.grid, h.items)
        assert (opaque == w.opaque).all()
        for p, pl in zip(h.placements, load_placements(tmp_path / str(i) / "targets.yaml")):
            room = next(r for r in h.rooms if r.id == w.room_at(pl.x, pl.y).id)
            (r, c) = p["cell"]
            mine = bool(housegen.seen_from(opaque, room.entrance, Rect(r, c, r + 1, c + 1))[0, 0])
            assert mine == target_visible_any(w, sensor, *w.room_at(pl.x, pl.y).entrance, pl, w.opaque), p
            n[mine] += 1
    assert min(n.values()) > 5  # both cases met


def test_home_houses_have_corridors_that_rooms_open_onto():
    corridors = 0
    for i in range(12):
        h = generate_house(9, i, HouseOptions(rooms=(6, 8)))
        for c in (r for r in h.rooms if r.type == "corridor"):
            corridors += 1
            assert 1.0 - 1e-9 <= min(c.rect.h - 2, c.rect.w - 2) * housegen.RES <= 1.4 + 1e-9
            assert len(c.doors) >= 2
            # every room sharing a long enough wall with it has a door onto it
            for r in h.rooms:
                if r is not c and housegen._shared_wall(c.rect, r.rect):
                    assert any(d[2] == r.id for d in c.doors), (i, r.id)
    assert corridors >= 4


def test_manifest_style_key(tmp_path):
    from objsearch.corpus import load_corpus
    from objsearch.errors import InputError

    assert load_corpus(ROOT / "corpora" / "default.yaml").options.style == "procthor"
    assert load_corpus(ROOT / "corpora" / "home.yaml").options.style == "home"
    m = tmp_path / "c.yaml"
    m.write_text("splits: {test: [{generate: {seed: 1, count: 2}}]}\n")
    assert load_corpus(m).options.style == "home"  # the default
    m.write_text("generator: {style: thor}\nsplits: {test: [{generate: {seed: 1, count: 2}}]}\n")
    with pytest.raises(InputError, match=r"generator\.style: expected one of home, procthor, got 'thor'"):
        load_corpus(m)


def test_cli_style_choices_are_the_registry():
    from objsearch_cli.main import cli

    cmd = cli.commands["world"].commands["generate"]
    opt = next(p for p in cmd.params if p.name == "style")
    assert list(opt.type.choices) == list(housegen.STYLES) and opt.default == housegen.DEFAULT_STYLE
