"""Map layer: ROS 1 map_server semantics on the upstream fixtures, transforms, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from objsearch.errors import InputError, MissingFileError
from objsearch.mapio import MapInfo, cell_to_world, load_map, save_map, world_to_cell

from .conftest import DATA

ROS1 = DATA / "maps" / "ros1_map_server_test"


def spectrum_yaml(tmp_path, mode, negate=0, occ=0.65, free=0.196):
    p = tmp_path / f"spectrum_{mode}_{negate}.yaml"
    p.write_text(yaml.safe_dump({"image": str(ROS1 / "spectrum.png"), "resolution": 0.1, "origin": [0, 0, 0],
                                 "negate": negate, "occupied_thresh": occ, "free_thresh": free, "mode": mode}))
    return p


def grey_of(m):
    # spectrum.png holds grey level 255 - 16*r - (15 - c) at image row r, column c (read off the file)
    r, c = np.mgrid[0:16, 0:16]
    return 255 - 16 * r - (15 - c)


def test_spectrum_trinary_counts_by_hand(tmp_path):
    m = load_map(spectrum_yaml(tmp_path, "trinary"))
    g = grey_of(m)
    assert sorted(g.ravel()) == list(range(256))
    # occ = (255 - g) / 255 > 0.65  <=>  g < 89.25 -> grey 0..89 occupied (90 levels)
    # occ < 0.196 <=> g > 205.02 -> grey 206..255 free (50 levels); the other 116 unknown
    assert m.counts() == {"free": 50, "occupied": 90, "unknown": 116, "other": 0}
    assert (m.data[g <= 89] == 100).all() and (m.data[g >= 206] == 0).all()
    assert (m.data[(g >= 90) & (g <= 205)] == -1).all()


def test_spectrum_scale_values_by_hand(tmp_path):
    m = load_map(spectrum_yaml(tmp_path, "scale"))
    g = grey_of(m)
    # g = 100: occ = 155/255 = 0.60784; ratio = (0.60784 - 0.196) / 0.454 = 0.90715; 1 + 98 ratio = 89.9 -> 89
    assert m.data[g == 100][0] == 89
    # g = 205: occ = 0.19608 >= 0.196 so it is scaled: ratio = 0.000173 -> 1
    assert m.data[g == 205][0] == 1
    # g = 90: occ = 0.64706 -> ratio 0.99352 -> 98.36 -> 98
    assert m.data[g == 90][0] == 98
    assert m.data[g == 206][0] == 0 and m.data[g == 89][0] == 100


def test_spectrum_raw_is_the_byte_wrapped_to_int8(tmp_path):
    m = load_map(spectrum_yaml(tmp_path, "raw"))
    g = grey_of(m)
    assert m.data[g == 100][0] == 100
    assert m.data[g == 200][0] == 200 - 256  # int8 wrap, as OccupancyGrid.data carries it
    negated = load_map(spectrum_yaml(tmp_path, "raw", negate=1))
    assert negated.data[g == 200][0] == 55


def test_spectrum_negate_swaps_free_and_occupied(tmp_path):
    m = load_map(spectrum_yaml(tmp_path, "trinary", negate=1))
    g = grey_of(m)
    # negated average 255 - g: free when 255 - g >= 206 (g <= 49), occupied when 255 - g <= 89 (g >= 166)
    assert (m.data[g <= 49] == 0).all() and (m.data[g >= 166] == 100).all()
    assert m.counts()["free"] == 50 and m.counts()["occupied"] == 90


def test_ros1_testmap_and_negated_testmap2():
    m = load_map(ROS1 / "testmap.yaml")
    assert (m.info.width, m.info.height, m.info.resolution) == (10, 10, 0.1)
    assert (m.info.origin_x, m.info.origin_y, m.info.origin_yaw) == (2.0, 3.0, 1.0)
    import cv2

    img = cv2.imread(str(ROS1 / "testmap.png"), cv2.IMREAD_GRAYSCALE)
    assert ((img == 0) == (m.data == 100)).all() and ((img == 255) == (m.data == 0)).all()
    m2 = load_map(ROS1 / "testmap2.yaml")  # negate 1: black is free
    img2 = cv2.imread(str(ROS1 / "testmap2.png"), cv2.IMREAD_GRAYSCALE)
    assert ((img2 == 0) == (m2.data == 0)).all() and ((img2 == 255) == (m2.data == 100)).all()


def test_pgm_png_bmp_agree_on_nav2_testmap():
    base = DATA / "maps" / "nav2_map_server_test"
    m = load_map(base / "testmap.yaml")  # names testmap.png
    from objsearch.mapio import interpret, read_image_channels

    for ext in ("pgm", "bmp"):
        px, alpha = read_image_channels(base / f"testmap.{ext}")
        assert (interpret(px, alpha, "trinary", False, 0.65, 0.196) == m.data).all()


def test_ros_grid_row_zero_is_bottom(tmp_path):
    from .conftest import write_ascii_map

    y = write_ascii_map(tmp_path, "#..\n...\n..?")
    m = load_map(y)
    assert m.data[0, 0] == 100 and m.data[2, 2] == -1
    g = m.ros_grid()
    assert g.dtype == np.int8 and g[2, 0] == 100 and g[0, 2] == -1


def test_16bit_and_ascii_pgm(tmp_path):
    (tmp_path / "a.pgm").write_text("P2\n# comment\n3 1\n65535\n0 32768 65535\n")
    (tmp_path / "a.yaml").write_text("image: a.pgm\nresolution: 0.5\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    m = load_map(tmp_path / "a.yaml")
    # 32768 -> round(127.5) = 128 -> occ 0.498: unknown
    assert m.data.tolist() == [[100, -1, 0]]


@given(st.integers(1, 50), st.integers(1, 50), st.floats(0.01, 1.0), st.floats(-50, 50), st.floats(-50, 50),
       st.floats(-math.pi, math.pi), st.data())
@settings(max_examples=60, deadline=None)
def test_world_grid_round_trip(w, h, res, ox, oy, yaw, data):
    info = MapInfo(w, h, res, ox, oy, yaw)
    r = data.draw(st.integers(0, h - 1))
    c = data.draw(st.integers(0, w - 1))
    x, y = cell_to_world(info, r, c)
    assert tuple(map(int, world_to_cell(info, x, y))) == (r, c)


def test_cell_centre_convention():
    info = MapInfo(4, 3, 0.5, -1.0, 2.0, 0.0)
    # lower-left cell is image row 2, col 0: its centre is origin + half a cell
    assert cell_to_world(info, 2, 0) == (-0.75, 2.25)
    assert cell_to_world(info, 0, 3) == (-1.0 + 3.5 * 0.5, 2.0 + 2.5 * 0.5)


def test_save_map_round_trip(tmp_path):
    m = load_map(ROS1 / "testmap.yaml")
    save_map(m, tmp_path / "out.yaml")
    raw = (tmp_path / "out.pgm").read_bytes()
    assert raw.startswith(b"P5\n")
    back = load_map(tmp_path / "out.yaml")
    assert (back.data == m.data).all()
    assert set(np.unique(np.frombuffer(raw[-100:], np.uint8))) <= {0, 205, 254}


@pytest.mark.parametrize(
    "doc, field",
    [
        ({"resolution": 0.1, "origin": [0, 0, 0], "occupied_thresh": 0.65, "free_thresh": 0.2}, "image"),
        ({"image": "x.pgm", "origin": [0, 0, 0], "occupied_thresh": 0.65, "free_thresh": 0.2}, "resolution"),
        ({"image": "x.pgm", "resolution": -1, "origin": [0, 0, 0], "occupied_thresh": 0.65, "free_thresh": 0.2}, "resolution"),
        ({"image": "x.pgm", "resolution": float("nan"), "origin": [0, 0, 0], "occupied_thresh": 0.65, "free_thresh": 0.2}, "resolution"),
        ({"image": "x.pgm", "resolution": 0.1, "origin": [0, 0], "occupied_thresh": 0.65, "free_thresh": 0.2}, "origin"),
        ({"image": "x.pgm", "resolution": 0.1, "origin": [0, 0, 0], "occupied_thresh": 1.5, "free_thresh": 0.2}, "occupied_thresh"),
        ({"image": "x.pgm", "resolution": 0.1, "origin": [0, 0, 0], "occupied_thresh": 0.3, "free_thresh": 0.5}, "free_thresh"),
        ({"image": "x.pgm", "resolution": 0.1, "origin": [0, 0, 0], "occupied_thresh": 0.6, "free_thresh": 0.2, "mode": "fancy"}, "mode"),
    ],
)
def test_bad_yaml_fields_are_named(tmp_path, doc, field):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as exc:
        load_map(p)
    assert str(p) in str(exc.value) and field in str(exc.value)


def test_missing_image_and_not_a_mapping(tmp_path):
    with pytest.raises(MissingFileError, match="empty.pgm"):
        load_map(DATA / "maps" / "nav2" / "empty_room.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match="mapping"):
        load_map(tmp_path / "list.yaml")
    with pytest.raises(MissingFileError):
        load_map(tmp_path / "nope.yaml")


def test_truncated_and_undecodable_images(tmp_path):
    (tmp_path / "t.pgm").write_bytes(b"P5\n10 10\n255\n" + bytes(50))
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(InputError, match="truncated PGM"):
        load_map(tmp_path / "t.yaml")
    (tmp_path / "b.png").write_bytes(b"not a png at all")
    (tmp_path / "b.yaml").write_text("image: b.png\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(InputError, match="cannot decode"):
        load_map(tmp_path / "b.yaml")
