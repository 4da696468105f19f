"""The real houses under examples/houses/ and the corpus manifest corpora/real.yaml.

Every house's world passes the library's validation, every hand placement of its targets stands on
free or support space inside a room, each room's entrance and the home pose are cells a robot can
stand on, and the manifest's splits are disjoint and hold every house.
"""

from pathlib import Path

import pytest
import yaml

from objsearch.mapio import world_to_cell
from objsearch.simulation import load_placements
from objsearch.world import check_world, load_world

ROOT = Path(__file__).resolve().parent.parent
HOUSES = sorted(p.parent for p in (ROOT / "examples" / "houses").glob("*/world.yaml"))
MANIFEST = ROOT / "corpora" / "real.yaml"
TARGETS = {"cup", "laptop", "bowl", "book", "remote", "bottle"}


def test_there_are_houses():
    assert len(HOUSES) >= 4, HOUSES


@pytest.fixture(scope="module", params=HOUSES, ids=lambda p: p.name)
def house(request):
    return request.param, load_world(request.param / "world.yaml")


#: warnings known and kept: plasys_house's rooms are its source's floor models, which leave a strip
#: between the kitchen and the hallway (and a smaller part) out of every room
KNOWN_WARNINGS = {"plasys_house": ["rooms: 3.1% of the free space (3.48 m², 1391 cells) lies in no room"]}


def test_world_is_valid(house):
    path, _ = house
    errors, warnings = check_world(path / "world.yaml")
    assert errors == []
    prefix = f"{path / 'world.yaml'}: "
    known = KNOWN_WARNINGS.get(path.name, [])
    assert len(warnings) == len(known)
    assert all(w.startswith(prefix + k) for w, k in zip(warnings, known)), warnings


def test_house_files(house):
    path, _ = house
    for name in ("map.pgm", "map.yaml", "targets.yaml", "PROVENANCE.md", "convert.py"):
        assert (path / name).is_file(), name
    assert any(p.name.upper().startswith("LICENSE") for p in path.iterdir()), "licence file"
    assert (path / "map.pgm").stat().st_size < 1_000_000


def _cell(world, x, y):
    r, c = world_to_cell(world.map.info, x, y)
    return int(r), int(c)


def test_placements_on_free_or_support_space_in_a_room(house):
    path, world = house
    placements = load_placements(path / "targets.yaml")
    doc = yaml.safe_load((path / "targets.yaml").read_text())["placements"]
    ids = {o.id for o in world.objects}
    counts = {}
    for p, raw in zip(placements, doc):
        counts[p.target] = counts.get(p.target, 0) + 1
        room = world.room_at(p.x, p.y)
        assert room is not None, f"{p} lies in no room"
        r, c = _cell(world, p.x, p.y)
        assert world.searchable(room.id)[r, c], f"{p}: not free or support space of {room.id}"
        if p.support not in (None, "floor"):
            assert p.support in ids, f"{p}: no object {p.support!r}"
            assert world.object_room(next(o for o in world.objects if o.id == p.support)) is not None
            fp = world.object_footprints[[o.id for o in world.objects].index(p.support)]
            rows, cols = fp.window
            assert rows.start <= r < rows.stop and cols.start <= c < cols.stop and fp.mask[r - rows.start, c - cols.start], \
                f"{p}: not on its support {p.support}"
            assert 0.0 < float(raw["z"]) < 2.0
        else:
            assert world.map.free[r, c], f"{p}: floor placement on a wall"
    assert set(counts) == TARGETS
    assert all(n == 3 for n in counts.values()), counts


def test_entrances_and_home_are_standable(house):
    _, world = house
    for room in world.rooms:
        assert room.entrance is not None, room.id
        r, c = _cell(world, *room.entrance)
        assert world.standable(room.id)[r, c], f"entrance of {room.id} is not standable"
    assert world.home is not None
    r, c = _cell(world, world.home.x, world.home.y)
    assert world.map.free[r, c] and not world.object_mask[r, c]


def _manifest_worlds():
    doc = yaml.safe_load(MANIFEST.read_text())
    splits = doc["splits"]
    out = {}
    for split, entries in splits.items():
        out[split] = set()
        for e in entries:
            assert "generate" not in e, "real.yaml holds real houses only"
            world = (MANIFEST.parent / e["world"]).resolve()
            assert world.is_file(), world
            assert (MANIFEST.parent / e["placements"]).resolve().is_file()
            out[split].add(world.parent)
    return out


def test_manifest_splits_disjoint_and_cover_every_house():
    splits = _manifest_worlds()
    assert set(splits) == {"tune", "test"}
    assert not splits["tune"] & splits["test"]
    covered = splits["tune"] | splits["test"]
    assert set(HOUSES) <= covered
    assert (ROOT / "examples" / "small_house") in splits["test"]
    assert covered - set(HOUSES) == {ROOT / "examples" / "small_house"}


def test_manifest_loads_with_the_library():
    from objsearch.corpus import load_corpus

    corpus = load_corpus(MANIFEST)
    assert set(corpus.splits) == {"tune", "test"}
    assert all(not spec.generated for specs in corpus.splits.values() for spec in specs)
    assert {spec.world.resolve().parent for spec in corpus.worlds("tune") + corpus.worlds("test")} >= set(HOUSES)
