"""Worlds: rasterising rooms and objects, and every bad input world check must report."""

from __future__ import annotations

import numpy as np
import pytest

from objsearch.errors import InputError
from objsearch.world import check_world, load_world, self_intersects

from .conftest import EXAMPLE, box, write_ascii_map, write_world

ART = """
    ##########
    #....#...#
    #....#...#
    #........#
    #....#...#
    ##########
"""


def test_rasterise_by_cell_centres(tmp_path):
    m = write_ascii_map(tmp_path, ART, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5)},
                                        {"id": "b", "type": "bedroom", "polygon": box(5, 1, 9, 5)}],
                    objects=[{"id": "t", "class": "table", "footprint": box(2, 2, 4, 3)}])
    world = load_world(w)
    # room a covers cell centres x in 1.5..4.5, y in 1.5..4.5: 4 x 4 cells; image rows 1..4 (y = 6 - row - 0.5)
    assert (world.room_labels == 0).sum() == 16
    assert (world.room_labels == 1).sum() == 16
    assert world.object_mask.sum() == 2  # centres (2.5, 2.5) and (3.5, 2.5)
    assert world.object_mask[3, 2] and world.object_mask[3, 3]
    s = world.summary()
    assert s["rooms"][0]["area_m2"] == 16 and s["rooms"][0]["free_area_m2"] == 16
    # room b: column 5 is the wall between the rooms except its door at row 3
    assert s["rooms"][1]["free_area_m2"] == 13
    assert world.object_room(world.objects[0]) == "a"


def test_example_house_is_valid():
    errors, warnings = check_world(EXAMPLE)
    assert errors == [] and warnings == []
    w = load_world(EXAMPLE)
    assert [r.id for r in w.rooms] == ["bedroom", "playroom", "living_room", "exercise_room", "dining_room", "kitchen"]
    assert len(w.objects) == 31
    # every annotated object lies inside a room
    assert all(w.object_room(o) for o in w.objects)


def test_self_intersection():
    assert self_intersects([(0, 0), (1, 1), (1, 0), (0, 1)])
    assert not self_intersects([(0, 0), (1, 0), (1, 1), (0, 1)])


@pytest.mark.parametrize(
    "rooms, objects, expected",
    [
        ([{"id": "a", "type": "kitchen", "polygon": [[1, 1], [4, 4], [4, 1], [1, 4]]}], [], "intersects itself"),
        ([{"id": "a", "type": "kitchen", "polygon": box(1, 1, 50, 4)}], [], "outside the map"),
        ([{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5)}, {"id": "b", "type": "bedroom", "polygon": box(3, 1, 9, 5)}], [], "overlaps"),
        ([{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5)}], [{"id": "t", "class": "table", "footprint": box(6, 2, 8, 3)}], "outside every room"),
        ([{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5)}], [{"id": "t", "class": "table", "confidence": 2, "footprint": box(2, 2, 3, 3)}], "confidence"),
        ([{"id": "a", "polygon": box(1, 1, 5, 5)}], [], "type"),
        ([{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5), "entrance": [8, 2]}], [], "entrance"),
    ],
)
def test_bad_worlds_name_the_field(tmp_path, rooms, objects, expected):
    m = write_ascii_map(tmp_path, ART, resolution=1.0)
    w = write_world(tmp_path, m, rooms=rooms, objects=objects)
    errors, _ = check_world(w)
    assert any(expected in e and str(w) in e for e in errors), errors
    with pytest.raises(InputError, match=expected):
        load_world(w)


def test_unknown_keys_warn_and_room_without_free_space(tmp_path):
    m = write_ascii_map(tmp_path, "#####\n#####\n#####", resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "a", "type": "kitchen", "polygon": box(0, 0, 5, 3), "colour": "red"}])
    errors, warnings = check_world(w)
    assert any("colour" in x and "unknown key" in x for x in warnings)
    assert any("no free cell" in e for e in errors)


def test_missing_map_is_reported(tmp_path):
    (tmp_path / "w.yaml").write_text("map: nowhere.yaml\nrooms: []\n")
    errors, _ = check_world(tmp_path / "w.yaml")
    assert "nowhere.yaml" in errors[0]


def test_box_footprint(tmp_path):
    m = write_ascii_map(tmp_path, ART, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5)}],
                    objects=[{"id": "t", "class": "tv", "box": {"x": 3, "y": 3, "yaw": 0, "length": 2, "width": 2}}])
    world = load_world(w)
    assert world.object_mask.sum() == 4
    # the 2 x 2 box at (3, 3): x, y in [2, 4] -> cell centres x 2.5, 3.5 (columns 2, 3) and y 2.5,
    # 3.5 (image rows 6 - 1 - 3 = 2 and 3 on this 6-row map)
    assert sorted(map(tuple, np.argwhere(world.object_mask).tolist())) == [(2, 2), (2, 3), (3, 2), (3, 3)]


@pytest.mark.parametrize("yaw, cells", [
    # 4 m long along x, 2 m wide: x in [1, 5], y in [2, 4] -> columns 1-4, image rows 2-3
    (0.0, [(r, c) for r in (2, 3) for c in (1, 2, 3, 4)]),
    # turned 90 degrees the length runs along y: x in [2, 4], y in [1, 5] -> columns 2-3, rows 1-4
    (1.5707963267948966, [(r, c) for r in (1, 2, 3, 4) for c in (2, 3)]),
])
def test_box_footprint_yaw_by_hand(tmp_path, yaw, cells):
    m = write_ascii_map(tmp_path, ART, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "a", "type": "kitchen", "polygon": box(1, 1, 5, 5)}],
                    objects=[{"id": "t", "class": "tv", "box": {"x": 3, "y": 3, "yaw": yaw, "length": 4, "width": 2}}])
    world = load_world(w)
    assert sorted(map(tuple, np.argwhere(world.object_mask).tolist())) == cells
