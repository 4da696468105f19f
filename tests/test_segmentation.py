"""Room segmentation, doors, the benchmark's metric, and `world init` on maps drawn in the test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from objsearch.errors import InputError, MissingFileError
from objsearch.segmentation import distance_watershed, find_doors, precision_recall, segment_rooms
from objsearch.world import check_world, load_world
from objsearch.worldinit import init_world, read_labels, read_rooms_image, write_world_init
from objsearch_cli.world_init_cmd import init

from .conftest import write_ascii_map

IPA = Path(__file__).resolve().parents[2] / "shared" / "data" / "ipa_maps"


def two_rooms(door_cells=8, size=20):
    """Two square rooms of ``size`` cells side by side, a wall between with a door of ``door_cells``."""
    w = 2 * size + 3
    rows = ["#" * w]
    top = (size - door_cells) // 2
    for r in range(size):
        mid = "." if top <= r < top + door_cells else "#"
        rows.append("#" + "." * size + mid + "." * size + "#")
    rows.append("#" * w)
    return "\n".join(rows)


def free_of(art):
    return np.array([[ch == "." for ch in line.strip()] for line in art.strip().splitlines()])


def test_two_rooms_and_their_door():
    art = two_rooms()
    free = free_of(art)
    labels = segment_rooms(free, 0.1)
    assert labels.max() == 2
    # the wall column splits them: the left room in one segment, the right in the other (the line
    # between them may run a cell or two either side of the door)
    left, right = labels[1:-1, 1:21], labels[1:-1, 22:42]
    assert (left == 1).mean() > 0.97 and (right == 2).mean() > 0.97
    doors = find_doors(labels, free, 0.1)
    assert len(doors) == 1
    d = doors[0]
    assert d.rooms == (1, 2)
    assert 7 <= d.cell[0] <= 14 and 20 <= d.cell[1] <= 22  # in the door's column, rows 7..14
    assert d.width_m == pytest.approx(0.8, abs=0.15)


def test_one_room_with_furniture_stays_one():
    art = [list(r) for r in two_rooms(door_cells=20).splitlines()]  # no wall left: one 41 x 20 room
    for r in range(8, 12):
        for c in range(10, 14):
            art[r][c] = "#"  # a table in the open
    free = free_of("\n".join("".join(r) for r in art))
    assert segment_rooms(free, 0.1).max() == 1


def test_metric_by_hand():
    truth = np.zeros((10, 30), int)
    truth[:, :20] = 1  # 200 cells
    truth[:, 20:] = 2  # 100 cells
    seg = np.zeros_like(truth)
    seg[:, :15] = 1  # 150 cells, all in room 1
    seg[:, 15:] = 2  # 150 cells: 50 in room 1, 100 in room 2
    r, p = precision_recall(truth, seg, min_cells=10)
    assert r == pytest.approx((150 / 200 + 100 / 100) / 2)
    assert p == pytest.approx((150 / 150 + 100 / 150) / 2)
    # rooms and segments of at most min_cells are left out, as the benchmark does: room 2 (100
    # cells) goes, so segment 2's best room is room 1, with 50 of its 150 cells
    assert precision_recall(truth, seg, min_cells=100) == pytest.approx((150 / 200, (1 + 50 / 150) / 2))


def test_no_free_space_gives_no_rooms():
    assert segment_rooms(np.zeros((5, 5), bool), 0.1).max() == 0
    assert distance_watershed(np.zeros((5, 5), bool), 0.1).max() == 0


def test_world_init_two_rooms(tmp_path):
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    labels = tmp_path / "labels.yaml"
    labels.write_text(yaml.safe_dump({"rooms": [{"type": "kitchen", "at": [1.0, 1.0]}],
                                      "objects": [{"class": "table", "at": [3.2, 1.0], "size": [0.6, 0.4], "yaw": 30}]}))
    out = tmp_path / "w"
    r = CliRunner().invoke(init, [str(m), "-o", str(out), "--labels", str(labels)])
    assert r.exit_code == 0, r.output
    assert "type unknown" in r.output  # the right room has no label point
    world_yaml = out / "world.yaml"
    assert check_world(world_yaml) == ([], [])
    w = load_world(world_yaml)
    assert [room.type for room in w.rooms] == ["kitchen", "unknown"]
    stand = w.passable(0.18)
    for room in w.rooms:
        from objsearch.mapio import world_to_cell

        row, col = world_to_cell(w.map.info, *room.entrance)
        assert stand[row, col], room
        assert w.room_at(*room.entrance).id == room.id
        # by its door: within 1 m of the door column's centre (x = 2.15 m)
        assert abs(room.entrance[0] - 2.15) < 1.0
    assert w.home is not None and stand[world_to_cell(w.map.info, w.home.x, w.home.y)]
    assert w.objects[0].cls == "table" and w.object_room(w.objects[0]) == w.rooms[1].id
    # refused without --overwrite, naming the file
    r = CliRunner().invoke(init, [str(m), "-o", str(out)])
    assert r.exit_code == 1 and "world.yaml: exists" in r.output


def test_labelled_home_is_the_dock(tmp_path):
    # the dock the user names, yaw in degrees in the labels, radians in world.yaml
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    labels = tmp_path / "labels.yaml"
    labels.write_text(yaml.safe_dump({"home": {"at": [3.0, 0.8], "yaw": 90}}))
    res = init_world(m, read_labels(labels), labels_path=labels)
    assert res.doc["home"] == {"x": 3.0, "y": 0.8, "yaw": pytest.approx(np.pi / 2, abs=1e-6)}


def test_polygons_give_back_the_segments(tmp_path):
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    res = init_world(m)
    assert len(res.iou) == 2 and min(res.iou) >= 0.95
    w = write_world_init(res, tmp_path)[0]
    world = load_world(w)
    for k in range(2):
        seg = res.labels == k + 1
        raster = world.room_labels == k
        assert (seg & raster).sum() / (seg | raster).sum() >= 0.95


def test_rooms_png_round_trip(tmp_path):
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    a = tmp_path / "a"
    b = tmp_path / "b"
    assert CliRunner().invoke(init, [str(m), "-o", str(a)]).exit_code == 0
    first = read_rooms_image(a / "rooms.png", (22, 43))
    # a user merges the two rooms: paints the right one (and the door) in the left one's grey
    import cv2

    img = cv2.imread(str(a / "rooms.png"), cv2.IMREAD_UNCHANGED)
    img[img > 0] = img[5, 5]
    cv2.imwrite(str(tmp_path / "merged.png"), img)
    r = CliRunner().invoke(init, [str(m), "-o", str(b), "--rooms", str(tmp_path / "merged.png")])
    assert r.exit_code == 0, r.output
    assert len(load_world(b / "world.yaml").rooms) == 1
    # unchanged, the image comes back as it went in
    r = CliRunner().invoke(init, [str(m), "-o", str(a), "--rooms", str(a / "rooms.png"), "--overwrite"])
    assert r.exit_code == 0, r.output
    assert np.array_equal(read_rooms_image(a / "rooms.png", (22, 43)), first)


@pytest.mark.parametrize("labels, field", [
    ({"rooms": [{"type": "kitchen", "at": [2.15, 0.05]}]}, "rooms[0].at"),      # in the wall
    ({"rooms": [{"type": "kitchen", "at": [99, 99]}]}, "rooms[0].at"),         # off the map
    ({"rooms": [{"type": "kitchen", "at": [1.0]}]}, "rooms[0].at"),
    ({"rooms": [{"at": [1.0, 1.0]}]}, "rooms[0].type"),
    ({"rooms": "kitchen"}, "rooms"),
    ({"objects": [{"class": "table", "at": [1, 1], "size": [0, 1]}]}, "objects[0].size"),
    ({"objects": [{"class": "table", "at": [1, 1], "size": [1, 1], "yaw": "north"}]}, "objects[0].yaw"),
    ({"objects": [{"at": [1, 1], "size": [1, 1]}]}, "objects[0].class"),
    ({"home": {"at": [2.15, 0.05]}}, "home.at"),                               # in the wall
    ({"home": {"at": [1.0, 1.0], "yaw": "north"}}, "home.yaw"),
    ({"home": {"at": [1.0, 1.0], "theta": 0}}, "home.theta"),
    ({"home": [1.0, 1.0]}, "home"),
])
def test_bad_labels_name_file_and_field(tmp_path, labels, field):
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    p = tmp_path / "labels.yaml"
    p.write_text(yaml.safe_dump(labels))
    r = CliRunner().invoke(init, [str(m), "-o", str(tmp_path / "w"), "--labels", str(p)])
    assert r.exit_code == 1
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and f"{p}: {field}:" in lines[0], r.output
    assert not (tmp_path / "w" / "world.yaml").exists()


def test_errors(tmp_path):
    with pytest.raises(MissingFileError, match="missing.yaml"):
        init_world(tmp_path / "missing.yaml")
    r = CliRunner().invoke(init, [str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "w")])
    assert r.exit_code == 1 and "missing.yaml: map YAML not found" in r.output
    m = write_ascii_map(tmp_path, "#####\n#####\n#####", resolution=0.1, name="walls")
    with pytest.raises(InputError, match="walls.yaml: the map has no free cell"):
        init_world(m)
    bad = tmp_path / "bad.yaml"
    bad.write_text("rooms: [{type: kitchen, at: [1, 2]\n")
    with pytest.raises(InputError, match="bad.yaml"):
        read_labels(bad)
    m2 = write_ascii_map(tmp_path, two_rooms(), resolution=0.1, name="m2")
    small = tmp_path / "small.png"
    import cv2

    cv2.imwrite(str(small), np.zeros((3, 3), np.uint8))
    with pytest.raises(InputError, match="small.png: size 3 x 3 differs"):
        init_world(m2, rooms_labels=read_rooms_image(small, (22, 43)))


#: measured by benchmarks/segmentation.py (docs/world-init.md)
FREIBURG52 = {"": (0.9335, 0.9903), "_furnitures": (0.9242, 0.9684)}


@pytest.mark.skipif(not IPA.is_dir(), reason="the IPA benchmark maps live in ../shared/data/ipa_maps (research "
                                             "licence: never copied into the project); absent here")
@pytest.mark.parametrize("suffix", ["", "_furnitures"])
def test_ipa_map_as_measured(suffix):
    import cv2

    from objsearch.segmentation import ground_truth_rooms

    gt = ground_truth_rooms(cv2.imread(str(IPA / "Freiburg52_scan_gt.png"), cv2.IMREAD_GRAYSCALE) > 250)
    free = cv2.imread(str(IPA / f"Freiburg52_scan{suffix}.png"), cv2.IMREAD_GRAYSCALE) > 250
    r, p = precision_recall(gt, segment_rooms(free, 0.05))
    assert r == pytest.approx(FREIBURG52[suffix][0], abs=0.01)
    assert p == pytest.approx(FREIBURG52[suffix][1], abs=0.01)


@pytest.mark.skipif(not IPA.is_dir(), reason="the IPA benchmark maps live in ../shared/data/ipa_maps (research "
                                             "licence: never copied into the project); absent here")
def test_ipa_map_to_a_valid_world(tmp_path):
    """A real building read as map_server reads it: every room's polygon gives its cells back and
    world check passes (rooms inside a ring corridor included)."""
    m = tmp_path / "map.yaml"
    m.write_text(f"image: {IPA / 'Freiburg52_scan.png'}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                 "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    res = init_world(m, world_dir=tmp_path)
    assert len(res.doc["rooms"]) >= 8 and min(res.iou) >= 0.95
    assert all("entrance" in r for r in res.doc["rooms"])
    w = write_world_init(res, tmp_path)[0]
    assert check_world(w)[0] == []


def test_two_label_points_in_one_open_space_share_it(tmp_path):
    m = write_ascii_map(tmp_path, two_rooms(door_cells=20), resolution=0.1)  # no wall left: one space
    labels = tmp_path / "labels.yaml"
    labels.write_text(yaml.safe_dump({"rooms": [{"type": "kitchen", "at": [0.6, 1.1]},
                                                {"type": "dining room", "at": [3.7, 1.1]}]}))
    out = tmp_path / "w"
    r = CliRunner().invoke(init, [str(m), "-o", str(out), "--labels", str(labels)])
    assert r.exit_code == 0, r.output
    assert "shared out among them" in r.output
    w = load_world(out / "world.yaml")
    assert check_world(out / "world.yaml")[0] == []
    assert sorted(room.type for room in w.rooms) == ["dining room", "kitchen"]
    assert w.room_at(0.6, 1.1).type == "kitchen" and w.room_at(3.7, 1.1).type == "dining room"
    # by path length: the line between them runs down the middle
    assert w.room_at(1.9, 1.1).type == "kitchen" and w.room_at(2.4, 1.1).type == "dining room"
    # painted rooms are the user's: two points in one of them is an error naming the field
    r = CliRunner().invoke(init, [str(m), "-o", str(tmp_path / "w2"), "--labels", str(labels),
                                  "--rooms", str(out / "rooms.png")])
    assert r.exit_code == 0, r.output
    import cv2

    img = cv2.imread(str(out / "rooms.png"), cv2.IMREAD_UNCHANGED)
    img[img > 0] = 255
    cv2.imwrite(str(tmp_path / "one.png"), img)
    r = CliRunner().invoke(init, [str(m), "-o", str(tmp_path / "w3"), "--labels", str(labels),
                                  "--rooms", str(tmp_path / "one.png")])
    assert r.exit_code == 1 and f"{labels}: rooms[1].at:" in r.output and "split the room in rooms.png" in r.output


def test_furniture_against_a_wall_is_in_its_room(tmp_path):
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    labels = tmp_path / "labels.yaml"
    # a cabinet half in the bottom wall (its cells there are no room's until claimed)
    labels.write_text(yaml.safe_dump({"objects": [{"class": "cabinet", "at": [1.0, 0.2], "size": [0.6, 0.35]}]}))
    out = tmp_path / "w"
    r = CliRunner().invoke(init, [str(m), "-o", str(out), "--labels", str(labels)])
    assert r.exit_code == 0, r.output
    assert check_world(out / "world.yaml")[0] == []
    w = load_world(out / "world.yaml")
    assert w.object_room(w.objects[0]) == w.room_at(1.0, 1.0).id


def test_a_room_the_robot_cannot_reach_is_left_out_with_a_notice(tmp_path):
    # no door between the two rooms: from the dock in the left one the right one is out of reach,
    # so it is no room of the world (its search could never look there) and world check passes
    m = write_ascii_map(tmp_path, two_rooms(door_cells=0), resolution=0.1)
    labels = tmp_path / "labels.yaml"
    labels.write_text(yaml.safe_dump({"rooms": [{"type": "kitchen", "at": [1.0, 1.0]}, {"type": "bedroom", "at": [3.2, 1.0]}],
                                      "home": {"at": [1.0, 1.0]}}))
    res = init_world(m, read_labels(labels), labels_path=labels)
    assert [r["type"] for r in res.doc["rooms"]] == ["kitchen"]
    assert any("the bedroom of rooms[1]" in n and "cannot be reached" in n for n in res.notices), res.notices
    w = write_world_init(res, tmp_path)[0]
    assert check_world(w)[0] == []


@pytest.mark.parametrize("gap_cells, joined", [(1, True), (8, True), (10, False)])
def test_furniture_off_its_room_joins_it_in_one_piece(gap_cells, joined):
    # 0.1 m cells, 10 rows: a room in columns 0-9, then a gap of no room (a wall, a strip no robot
    # fits in), then a 0.4 m x 0.4 m cabinet. A gap of 1 cell: the cabinet borders the room within
    # 3 cells; 8 cells: its nearest room cell is 0.9 m off, within CLAIM_REACH_M (1.0 m); 10
    # cells: 1.1 m, too far. A claimed cabinet and the gap between (a room is one polygon) are
    # the room's, in one 4-connected piece.
    import cv2

    from objsearch.mapio import MapInfo
    from objsearch.world import MappedObject
    from objsearch.worldinit import _claim_furniture, _one_piece

    c0 = 10 + gap_cells
    info = MapInfo(width=c0 + 6, height=10, resolution=0.1, origin_x=0.0, origin_y=0.0)
    area = np.zeros((10, c0 + 6), np.int32)
    area[:, :10] = 1
    # columns c0..c0+3, rows 3-6 (row 0 is the top, y 0.9-1.0 m): y from 0.3 to 0.7 m
    cabinet = MappedObject("c", "cabinet", 1.0, ((c0 * 0.1, 0.3), (c0 * 0.1 + 0.4, 0.3),
                                                  (c0 * 0.1 + 0.4, 0.7), (c0 * 0.1, 0.7)))
    out = _one_piece(_claim_furniture(area, [cabinet], info))
    assert (out[3:7, c0:c0 + 4] == (1 if joined else 0)).all()
    assert (out[:, :10] == 1).all() and out[:, c0 + 4:].max() == 0
    assert cv2.connectedComponents((out == 1).astype(np.uint8), connectivity=4)[0] == 2  # background + one piece
