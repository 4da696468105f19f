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
    """The grey level of each pixel of spectrum.png, read off the file by OpenCV (not by objsearch)."""
    import cv2

    g = cv2.imread(str(ROS1 / "spectrum.png"), cv2.IMREAD_UNCHANGED)
    assert g.shape == m.data.shape and g.dtype == np.uint8
    return g.astype(int)


def test_spectrum_is_the_grey_ramp_the_comments_assume():
    import cv2

    r, c = np.mgrid[0:16, 0:16]  # grey 255 - 16 r - (15 - c) at image row r, column c
    assert (cv2.imread(str(ROS1 / "spectrum.png"), cv2.IMREAD_UNCHANGED) == 255 - 16 * r - (15 - c)).all()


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


def _png(tmp_path, name, bgr_or_bgra, mode, occ=0.65, free=0.196):
    import cv2

    img = np.array([bgr_or_bgra], dtype=np.uint8)
    assert cv2.imwrite(str(tmp_path / f"{name}.png"), img)
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump({"image": f"{name}.png", "resolution": 0.1,
                                                           "origin": [0, 0, 0], "occupied_thresh": occ,
                                                           "free_thresh": free, "mode": mode}))
    return load_map(tmp_path / f"{name}.yaml").data.tolist()[0]


def test_rgba_in_trinary_and_scale_mode_by_hand(tmp_path):
    """map_server averages alpha in with the colour in trinary mode, leaves it out in scale mode,
    and makes a transparent pixel between the thresholds unknown in scale mode. Pixels (B, G, R, A):
    (0,0,0,255): avg 63.75 / 0 -> occ 0.75 / 1 -> 100 / 100
    (100,100,100,255): avg 138.75 -> occ 0.456 -> -1; scale avg 100 -> occ 0.608 -> 1 + 98 * 0.907 -> 89
    (100,100,100,0): avg 75 -> occ 0.706 -> 100; scale: occ 0.608, transparent -> -1
    (254,254,254,255): occ 0.003 / 0.004 -> 0 / 0
    (210,210,210,0): avg 157.5 -> occ 0.382 -> -1; scale occ 0.176 < 0.196 -> 0 (free although transparent)"""
    px = [(0, 0, 0, 255), (100, 100, 100, 255), (100, 100, 100, 0), (254, 254, 254, 255), (210, 210, 210, 0)]
    assert _png(tmp_path, "t", px, "trinary") == [100, -1, 100, 0, -1]
    assert _png(tmp_path, "s", px, "scale") == [100, 89, -1, 0, 0]


def test_rgb_in_scale_mode_reads_blue_as_alpha(tmp_path):
    """Noetic reads the last byte of a pixel as alpha; for OpenCV's BGR that is blue. (0, 150, 150)
    and (150, 150, 0) both average 100 (occ 0.608): the first has "alpha" 0 -> unknown."""
    px = [(0, 150, 150), (150, 150, 0)]
    assert _png(tmp_path, "s", px, "scale") == [-1, 89]
    assert _png(tmp_path, "t", px, "trinary") == [-1, -1]


def test_thresholds_are_exclusive_at_grey_102(tmp_path):
    """Grey 102: occ = 153 / 255 = 0.6 exactly. occ > occupied_thresh and occ < free_thresh are strict."""
    px = [(101,) * 3, (102,) * 3, (103,) * 3]
    # occupied_thresh 0.6: 101 (occ 0.604) occupied, 102 (0.6) not, 103 (0.596) not
    assert _png(tmp_path, "o", px, "trinary", occ=0.6, free=0.196) == [100, -1, -1]
    # free_thresh 0.6: 103 free, 102 not, 101 not
    assert _png(tmp_path, "f", px, "trinary", occ=0.65, free=0.6) == [-1, -1, 0]


def test_map_saver_thresholds_by_hand(tmp_path):
    """map_saver: 0 <= v <= 25 free (254), v >= 65 occupied (0), the rest (and -1) unknown (205)."""
    from objsearch.mapio import OccupancyMap

    data = np.array([[0, 25, 26, 64, 65, 100, -1]], dtype=np.int8)
    save_map(OccupancyMap(MapInfo(7, 1, 0.1, 0.0, 0.0, 0.0), data), tmp_path / "m.yaml")
    raw = (tmp_path / "m.pgm").read_bytes()
    assert list(raw[-7:]) == [254, 254, 205, 205, 0, 0, 205]
