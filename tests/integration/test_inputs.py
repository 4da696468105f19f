"""Bad input, item by item (issue 17): one line naming the file and the field, exit 1, nothing written."""

from __future__ import annotations

import json
import math
import struct
import time

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from objsearch.errors import InputError
from objsearch.fileio import load_yaml, loads_json, read_jsonl, read_yaml_mapping
from objsearch.world import check_world, load_world, self_intersects

from objsearch_cli.main import cli

from ..conftest import EXAMPLE, box, write_ascii_map, write_world

ROOM_ART = """
    ########
    #......#
    #......#
    #......#
    #......#
    ########
"""


@pytest.fixture
def run():
    def _run(*args, input=None):
        return CliRunner().invoke(cli, [str(a) for a in args], input=input, catch_exceptions=False)
    return _run


def one_line_error(r, *words, code=1):
    """Exit ``code``, exactly one line on stderr containing every word, no traceback."""
    assert r.exit_code == code, (r.exit_code, r.output)
    assert "Traceback" not in r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 or code == 2, r.stderr
    for w in words:
        assert str(w) in r.stderr, (w, r.stderr)


# -- YAML ---------------------------------------------------------------------------------------


def test_yaml_duplicate_key_is_refused(tmp_path):
    p = tmp_path / "d.yaml"
    p.write_text("a: 1\nb: 2\na: 3\n")
    with pytest.raises(InputError, match=r"d.yaml: not valid YAML \(line 3\): duplicate key 'a'"):
        read_yaml_mapping(p)
    # nested mappings too; merge keys are not duplicates
    with pytest.raises(InputError, match="duplicate key 'x'"):
        load_yaml("top: {x: 1, x: 2}")
    assert load_yaml("base: &b {x: 1}\nd: {<<: *b, y: 2}") == {"base": {"x": 1}, "d": {"x": 1, "y": 2}}


def test_yaml_alias_bomb_is_refused_quickly():
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 9):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        lines.append(f"{cur}: &{cur} [{', '.join(['*' + prev] * 9)}]")
    t0 = time.process_time()
    with pytest.raises(InputError, match="alias") as e:
        load_yaml("\n".join(lines), "bomb.yaml")
    assert time.process_time() - t0 < 10  # not a timing assertion on speed: a hang guard
    assert len(str(e.value)) < 200  # the message does not print the expansion
    # a few aliases are fine
    assert load_yaml("a: &x [1, 2]\nb: *x") == {"a": [1, 2], "b": [1, 2]}


def test_yaml_alias_cycle_and_deep_nesting():
    with pytest.raises(InputError, match="refers to itself"):
        load_yaml("a: &a [*a]")
    with pytest.raises(InputError, match="nested more than|nesting depth"):
        load_yaml("[" * 100_000 + "]" * 100_000, "deep.yaml")  # libyaml's composer segfaults on this
    assert load_yaml('a: "' + "[" * 500 + '"') == {"a": "[" * 500}  # brackets in strings are no nesting


def test_yaml_non_utf8_and_size_limit(tmp_path):
    p = tmp_path / "w.yaml"
    p.write_bytes(b"map: m.yaml\nrooms: \xff\xfe\n")
    with pytest.raises(InputError, match=r"w.yaml: line 2: not UTF-8"):
        read_yaml_mapping(p)
    big = tmp_path / "big.yaml"
    with open(big, "wb") as fh:
        fh.truncate(50 * 2**20)
    with pytest.raises(InputError, match="MiB limit"):
        read_yaml_mapping(big, "world file")


# -- JSON / JSON Lines ---------------------------------------------------------------------------


def test_json_nesting_constants_and_bytes(tmp_path):
    with pytest.raises(InputError, match="nested too deeply"):
        loads_json("[" * 100_000 + "]" * 100_000, "x.json")
    for bad in ('{"q": Infinity}', '{"q": NaN}', '{"q": 1e400}'):
        with pytest.raises(InputError, match="not valid JSON"):
            loads_json(bad, "x.json")
    p = tmp_path / "v.jsonl"
    p.write_bytes(b'{"x": 1, "y": 2}\n{"x": "\xff"}\n')
    with pytest.raises(InputError, match=r"v.jsonl: line 2: not UTF-8"):
        read_jsonl(p)
    p.write_text("")
    with pytest.raises(InputError, match="v.jsonl: no viewpoints"):
        read_jsonl(p, "viewpoints")
    assert read_jsonl(p, required=False) == []


# -- worlds ----------------------------------------------------------------------------------------


def _world(tmp_path, **extra):
    m = write_ascii_map(tmp_path, ROOM_ART, resolution=1.0)
    doc = {"map": m.name, "rooms": [{"id": "k", "type": "kitchen", "polygon": box(1, 1, 7, 5)}],
           "objects": [{"id": "t", "class": "table", "footprint": box(2, 2, 3, 3)}]}
    doc.update(extra)
    p = tmp_path / "world.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


@pytest.mark.parametrize("home, word", [
    ({"x": float("nan"), "y": 1}, "home"), ({"x": 1.5, "y": float("inf")}, "home"),
    ({"x": 1.5, "y": 1.5, "yaw": "north"}, "home"), ({"x": 1.5, "y": 1.5, "yaw": [1]}, "home"),
    (True, "home"), ({"x": 50, "y": 1.5}, "outside the map"), ({"x": 0.5, "y": 0.5}, "not a free cell"),
    ({"x": 2.5, "y": 2.5}, "not a free cell"),
])
def test_world_home_is_validated(tmp_path, home, word):
    errors, _ = check_world(_world(tmp_path, home=home))
    assert errors and "home" in errors[0] and word in errors[0], errors


@pytest.mark.parametrize("obj, field", [
    ({"id": "b", "class": "tv", "box": {"x": 3, "y": 3, "yaw": float("nan"), "length": 1, "width": 1}}, "box"),
    ({"id": "b", "class": "tv", "box": {"x": 3, "y": 3, "yaw": "a", "length": 1, "width": 1}}, "box"),
    ({"id": "b", "class": "tv", "box": {"x": 3, "y": 3, "yaw": [0], "length": 1, "width": 1}}, "box"),
    ({"id": "b", "class": "tv", "box": {"x": True, "y": 3, "length": 1, "width": 1}}, "box"),
    ({"id": "b", "class": "   "}, "class"),
    ({"id": ["b"], "class": "tv", "footprint": box(3, 3, 4, 4)}, "id"),
])
def test_world_objects_are_validated(tmp_path, obj, field):
    errors, _ = check_world(_world(tmp_path, objects=[obj]))
    assert errors and f"objects[0].{field}" in errors[0], errors


def test_world_types_and_lists(tmp_path):
    errors, _ = check_world(_world(tmp_path, rooms=[{"id": "k", "type": "   ", "polygon": box(1, 1, 7, 5)}]))
    assert errors and "rooms[0].type" in errors[0]
    errors, _ = check_world(_world(tmp_path, objects=""))
    assert errors and "objects: expected a list" in errors[0]
    # an entrance: without one (and without a home) the search has nowhere to start
    errors, _ = check_world(_world(tmp_path, objects=None,
                                   rooms=[{"id": "k", "type": "kitchen", "polygon": box(1, 1, 7, 5), "entrance": [5.5, 3.5]}]))
    assert errors == []


def test_map_yaml_given_as_world(tmp_path, run):
    errors, warnings = check_world(EXAMPLE.parent / "map.yaml")
    assert len(errors) == 1 and "map_server map YAML" in errors[0] and warnings == []
    r = run("search", EXAMPLE.parent / "map.yaml", "--target", "cup", "-o", tmp_path / "out")
    one_line_error(r, "map.yaml", "not a world file")
    assert not (tmp_path / "out").exists()


def test_self_intersection_sweep_matches_all_pairs_and_is_fast():
    def all_pairs(poly):
        def orient(a, b, c):
            v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)
        n = len(poly)
        e = [(poly[i], poly[(i + 1) % n]) for i in range(n)]
        for i in range(n):
            for j in range(i + 2, n):
                if i == 0 and j == n - 1:
                    continue
                (a, b), (c, d) = e[i], e[j]
                if orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0:
                    return True
        return False

    rng = np.random.default_rng(3)
    for _ in range(500):
        pts = [tuple(v) for v in rng.integers(0, 5, size=(int(rng.integers(3, 10)), 2)).astype(float)]
        assert self_intersects(pts) == all_pairs(pts), pts
    th = np.linspace(0, 2 * math.pi, 20_000, endpoint=False)
    circle = np.column_stack([np.cos(th), np.sin(th)])
    assert not self_intersects(circle)
    bowtie = circle.copy()
    bowtie[[10, 10_010]] = bowtie[[10_010, 10]]
    assert self_intersects(bowtie)


# -- images and arrays -------------------------------------------------------------------------------


def _map_yaml(tmp_path, image):
    y = tmp_path / "m.yaml"
    y.write_text(f"image: {image}\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return y


def test_image_headers_checked_before_decoding(tmp_path, run):
    import zlib

    png = tmp_path / "huge.png"
    ihdr = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 0, 0, 0, 0)
    chunk = struct.pack(">I", len(ihdr)) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk)
    r = run("map", "show", _map_yaml(tmp_path, png.name))
    one_line_error(r, "huge.png", "100000 x 100000", "limit")
    pgm = tmp_path / "big.pgm"
    pgm.write_bytes(b"P5\n12000 12000\n255\n")  # the header is enough: no pixels are read
    r = run("map", "show", _map_yaml(tmp_path, pgm.name))
    one_line_error(r, "big.pgm", "12000 x 12000", "limit")
    neg = tmp_path / "neg.pgm"
    neg.write_text("P2\n2 1\n255\n-5 10\n")
    r = run("map", "show", _map_yaml(tmp_path, neg.name))
    one_line_error(r, "neg.pgm", "non-negative")


def _png_header(path, width, height):
    import zlib

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = lambda kind, data: struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", b"\x78\x9c" + b"\0" * 64))
    return path


def test_detector_images_checked_from_the_header_before_decoding(tmp_path, run, monkeypatch):
    import cv2

    from objsearch import detector

    # 80 MP: under OpenCV's own limit (2**30), so the old reader decoded it (240 MB of pixels)
    big = _png_header(tmp_path / "big.png", 10_000, 8_000)
    junk_model = tmp_path / "m.onnx"
    junk_model.write_bytes(b"junk")
    r = run("detect", big, "--model", junk_model, "--plot", tmp_path / "plots")
    one_line_error(r, "big.png", "10000 x 8000 pixels", "limit")  # before the model loads
    assert not (tmp_path / "plots").exists() and r.stdout == ""
    with pytest.raises(InputError, match="big.png: 10000 x 8000 pixels is above the limit of 50,000,000"):
        detector.read_image(big)
    small = tmp_path / "ok.png"
    cv2.imwrite(str(small), np.full((6, 9, 3), 7, np.uint8))
    assert detector.image_size(small) == (9, 6) and detector.read_image(small).shape == (6, 9, 3)
    monkeypatch.setattr(detector, "MAX_IMAGE_BYTES", 64)
    with pytest.raises(InputError, match="ok.png: 0.0 MiB is above the 0 MiB limit"):
        detector.read_image(small)
    monkeypatch.undo()
    (tmp_path / "text.png").write_text("not an image")
    for name, words in [("text.png", "cannot read the image"), ("none.png", "image not found")]:
        with pytest.raises(InputError if name == "text.png" else FileNotFoundError, match=f"{name}: {words}"):
            detector.read_image(tmp_path / name)


def test_npy_header_checked_before_loading(tmp_path, run):
    pm = tmp_path / "cup.yaml"
    assert run("probmap", EXAMPLE, "--target", "cup", "-o", pm).exit_code == 0
    doc = yaml.safe_load(pm.read_text())
    npy = tmp_path / doc["image"]
    from numpy.lib import format as npformat
    with open(npy, "wb") as fh:
        npformat.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (50_000, 50_000)})
    doc["width"] = doc["height"] = 50_000
    pm.write_text(yaml.safe_dump(doc))
    r = run("viewpoints", "generate", pm)
    one_line_error(r, "cup.yaml", "limit")


# -- writers -------------------------------------------------------------------------------------


def test_overwrite_is_checked_for_every_output_before_any_work(run, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "heatmap.png").write_text("old")
    r = run("search", EXAMPLE, "--target", "cup", "-o", out)
    one_line_error(r, "heatmap.png", "exists")
    assert sorted(p.name for p in out.iterdir()) == ["heatmap.png"]  # nothing new written
    pm = tmp_path / "cup.yaml"
    assert run("probmap", EXAMPLE, "--target", "cup", "-o", pm).exit_code == 0
    pm2 = tmp_path / "tv.yaml"
    assert run("probmap", EXAMPLE, "--target", "tv", "-o", pm2).exit_code == 0
    fig = tmp_path / "fig"
    fig.mkdir()
    (fig / "tv.png").write_text("old")
    r = run("plot", pm, pm2, "-o", fig)
    one_line_error(r, "tv.png", "exists")
    assert sorted(p.name for p in fig.iterdir()) == ["tv.png"]


def test_output_equal_to_an_input_is_refused(run, tmp_path):
    import shutil

    for f in ("map.yaml", "map.pgm", "world.yaml"):
        shutil.copy(EXAMPLE.parent / f, tmp_path / f)
    before = (tmp_path / "map.pgm").read_bytes()
    r = run("map", "grid", tmp_path / "map.yaml", "-o", tmp_path / "map.pgm", "--overwrite")
    one_line_error(r, "map.pgm", "input")
    r = run("world", "plot", tmp_path / "world.yaml", "-o", tmp_path / "map.pgm", "--overwrite")
    one_line_error(r, "map.pgm", "input")
    r = run("probmap", tmp_path / "world.yaml", "--target", "cup", "-o", tmp_path / "world.yaml", "--overwrite")
    one_line_error(r, "world.yaml", "input")
    assert (tmp_path / "map.pgm").read_bytes() == before
    assert yaml.safe_load((tmp_path / "world.yaml").read_text())["map"] == "map.yaml"


def test_dash_output_is_stdout_or_refused(run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = run("map", "grid", EXAMPLE.parent / "map.yaml", "-o", "-")
    assert r.exit_code == 0
    import io
    g = np.load(io.BytesIO(r.stdout_bytes))
    assert g.shape == (500, 500) and g.dtype == np.int8
    r = run("search", EXAMPLE, "--target", "cup", "-o", "-")
    one_line_error(r, "-o -")
    r = run("probmap", EXAMPLE, "--target", "cup", "-o", "-")
    one_line_error(r, "-o -")
    assert list(tmp_path.iterdir()) == []


# -- streams: viewpoints, selections, goals --------------------------------------------------------


@pytest.fixture(scope="module")
def scored_pipeline(tmp_path_factory):
    d = tmp_path_factory.mktemp("pipe")
    r = CliRunner()
    pm = d / "cup.yaml"
    assert r.invoke(cli, ["probmap", str(EXAMPLE), "--target", "cup", "-o", str(pm)]).exit_code == 0
    gen = r.invoke(cli, ["viewpoints", "generate", str(pm), "--seed", "1"])
    scored = r.invoke(cli, ["viewpoints", "score", str(pm), "-"], input=gen.stdout)
    sel = r.invoke(cli, ["viewpoints", "select", "-", "--from", "5.2,-3.5"], input=scored.stdout)
    assert sel.exit_code == 0
    return pm, scored.stdout, json.loads(sel.stdout)


@pytest.mark.parametrize("mutate, field", [
    (lambda s: s["best_segments"][0].update(yaw="north"), "best_segments[0]: yaw"),
    (lambda s: s.update(best=[1]), "best"),
    (lambda s: s.update(best_segments=5), "best_segments"),
    (lambda s: s["best"].pop("y"), "best: y: missing"),
    (lambda s: s["best"].update(x=None), "best: x: missing"),
])
def test_goals_validates_the_selection(run, scored_pipeline, mutate, field):
    sel = json.loads(json.dumps(scored_pipeline[2]))
    mutate(sel)
    r = run("goals", "-", "--format", "json", input=json.dumps(sel) + "\n")
    one_line_error(r, "<stdin>: record 1", field)
    assert r.stdout == ""


def test_goals_never_writes_nan(run, scored_pipeline):
    text = json.dumps(scored_pipeline[2]).replace('"x": ' + json.dumps(scored_pipeline[2]["best"]["x"]), '"x": NaN', 1)
    r = run("goals", "-", input=text + "\n")
    one_line_error(r, "<stdin>", "NaN")
    assert r.stdout == ""


@pytest.mark.parametrize("mutate, field", [
    (lambda v: v["segments"][0].update(yaw=float("inf")), "Infinity"),
    (lambda v: v["segments"][0].update(p=-0.1), "segments[0]: p"),
    (lambda v: v.update(p=-1), "p: expected a value in [0, 1]"),
    (lambda v: v.update(id=1e30), "id"),
    (lambda v: v.update(id="abc"), "id"),
    (lambda v: v.update(probmap=0), "probmap"),
    (lambda v: v["segments"][0].update(q=float("inf")), "Infinity"),
])
def test_select_validates_scored_records(run, scored_pipeline, mutate, field):
    recs = [json.loads(line) for line in scored_pipeline[1].splitlines()]
    mutate(recs[0])
    r = run("viewpoints", "select", "-", "--from", "5.2,-3.5", input="\n".join(json.dumps(x) for x in recs) + "\n")
    one_line_error(r, "<stdin>", field)
    assert r.stdout == ""


def test_empty_stream_is_an_error_not_silence(run, scored_pipeline):
    pm = scored_pipeline[0]
    r = run("viewpoints", "score", pm, "-", input="")
    one_line_error(r, "<stdin>", "no viewpoints")
    r = run("goals", "-", input="\n\n")
    one_line_error(r, "<stdin>", "no selection")


# -- profiles and options ----------------------------------------------------------------------------


@pytest.mark.parametrize("text, field", [
    ("belief: {rho: ''}", "belief.rho"), ("belief: {rho: null}", "belief.rho"),
    ("planner: {params: {sigma: x}}", "planner.params: sigma"), ("planner: {params: {beta: [1, 2]}}", "planner.params: beta"),
    ("belief: {sigma_m: 1e308}", "belief.sigma_m"), ("stop: {max_looks: 0}", "stop.max_looks"),
    ("robot: {radius_m: -1}", "robot.radius_m"), ("robot: {speed_mps: 1e30}", "robot.speed_mps"),
    ("sensor: {segments: 2.5}", "sensor.segments"), ("sensor: {occlusion: 1}", "sensor.occlusion"),
    ("planner: {params: {distance: 3}}", "planner.params: distance"),
    ("planner: {params: {sigma_mode: both}}", "planner.params: sigma_mode"), ("sensor: [1]", "sensor"), ("meta: 5", "meta"),
    ("planner: {name: rate, params: {horizon: 0}}", "planner.params.horizon"), ("planner: [rate]", "planner"),
    # a profile of objsearch before 0.2 (one search section) is checked the same
    ("search: {rho: 2}", "belief.rho"), ("search: {beta: -1}", "search: beta"),
    ("search: {selection: ahead, horizon: 0}", "search: horizon"), ("search: {selection: rate, beta: -1}", "search: beta"),
    ("search: [1]", "search"),
])
def test_profile_ranges(tmp_path, text, field):
    from objsearch.profile import load_profile

    p = tmp_path / "p.yaml"
    p.write_text(text + "\n")
    with pytest.raises(InputError, match=f"p.yaml: {field}"):
        load_profile(p)


def test_profile_ranges_are_documented():
    from objsearch.profile import RANGES, range_text

    doc = (EXAMPLE.parent.parent.parent / "docs" / "formats.md").read_text()
    rows = {}  # a table row may document several keys of one range: | `robot.p_detect`, `robot.p_false` | [0, 1] |
    for line in doc.splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) >= 2 and cells[0].startswith("`"):
            for k in cells[0].split(","):
                rows[k.strip().strip("`")] = cells[1]
    for key in RANGES:
        assert (rows.get(key) or "").startswith(range_text(key).split(" in ")[1]), (key, rows.get(key))


@pytest.mark.parametrize("args, key", [
    (["--set", "robot.radius_m=nan"], "robot.radius_m"), (["--set", "robot.radius_m=-1"], "robot.radius_m"),
    (["--set", "sensor.d_max_m=1e9"], "sensor.d_max_m"), (["--set", "sensor.segments=100000000"], "sensor.segments"),
    (["--planner", "utility", "--set", "planner.beta=-1"], "planner.params: beta"),
    (["--set", "belief.rho=0"], "belief.rho"), (["--set", "robot.p_detect=2"], "robot.p_detect"),
])
def test_search_setting_ranges(run, tmp_path, args, key):
    # a setting out of its range is a data error now (--set's value is read as the profile's): one line naming the key
    r = run("search", EXAMPLE, "--target", "cup", "-o", tmp_path / "o", *args)
    one_line_error(r, key, "expected")
    assert not (tmp_path / "o").exists()


def test_probmap_sigma_range(run, tmp_path):
    # the map's settings come from the profile as the search's do (issue #29): a value out of its
    # range is a data error naming the key and its range, and nothing is written
    r = run("probmap", EXAMPLE, "--target", "cup", "--set", "belief.sigma_m=1e9", "-o", tmp_path / "c.yaml")
    one_line_error(r, "belief.sigma_m", "[0, 5]")
    assert not (tmp_path / "c.yaml").exists()
    r = run("probmap", EXAMPLE, "--target", "cup", "--sigma-m", "0.5", "-o", tmp_path / "c.yaml")
    assert r.exit_code == 2 and "--sigma-m" in r.stderr  # the old option is gone: one way to set it


def test_quiet_anywhere_and_compact_json(run, tmp_path):
    r = run("map", "show", EXAMPLE.parent / "map.yaml", "--json")
    assert r.exit_code == 0 and r.stdout.count("\n") == 1 and json.loads(r.stdout)["width"] == 500
    loud = run("probmap", EXAMPLE, "--target", "cup", "-o", tmp_path / "a.yaml")
    assert loud.stderr
    for args in (["-q", "probmap", EXAMPLE, "--target", "cup", "-o", tmp_path / "b.yaml"],
                 ["probmap", EXAMPLE, "--target", "cup", "-q", "-o", tmp_path / "c.yaml"],
                 ["probmap", EXAMPLE, "--target", "cup", "-o", tmp_path / "d.yaml", "--quiet"]):
        r = run(*args)
        assert r.exit_code == 0 and r.stderr == "", args


def test_internal_errors_are_one_line_and_traceback_with_debug(run, monkeypatch):
    import objsearch.mapio

    def boom(*a, **k):
        raise ZeroDivisionError("x")

    monkeypatch.setattr(objsearch.mapio, "load_map", boom)
    r = run("map", "show", EXAMPLE.parent / "map.yaml")
    one_line_error(r, "internal error", "ZeroDivisionError", "--debug", code=70)
    with pytest.raises(ZeroDivisionError):
        run("map", "show", EXAMPLE.parent / "map.yaml", "--debug")


# -- the command line, as a new user tries it ------------------------------------------------------------


def test_target_typos_and_sources(run, tmp_path):
    r = run("simulate", EXAMPLE, "--placements", EXAMPLE.parent / "targets.yaml", "--targets", "cupp")
    one_line_error(r, "'cupp'", "nearest known: cup")
    assert r.stdout == ""
    r = run("simulate", EXAMPLE, "--placements", EXAMPLE.parent / "targets.yaml", "--targets", "bed")
    one_line_error(r, "targets.yaml", "none of target(s) bed")
    r = run("search", EXAMPLE, "--target", "giraffe", "-o", tmp_path / "o")
    one_line_error(r, "'giraffe'", "object–object source", "no object–room source")
    assert "nearest object–room targets" in r.stderr and "giraffe," not in r.stderr.split("targets:")[1]


def test_benchmark_refuses_start_and_same_file_report(run, tmp_path):
    r = run("benchmark", EXAMPLE, "--start", "home", "-o", tmp_path / "b")
    assert r.exit_code == 2 and "--starts" in r.stderr
    r = run("benchmark", EXAMPLE, "-o", tmp_path / "b", "--report", EXAMPLE)
    one_line_error(r, "world.yaml", "input")
    assert not (tmp_path / "b").exists()
    r = run("benchmark", "--help")
    assert "--report docs/results.md" not in r.stdout and "benchmarks/results.sh" in r.stdout


def test_vocabulary_alias_chain_is_linear_and_cycles_are_named(tmp_path):
    from objsearch.vocabulary import load_vocabulary

    p = tmp_path / "v.yaml"
    aliases = {f"n{i}": f"n{i + 1}" for i in range(20_000)}
    p.write_text(yaml.safe_dump({"canonical": ["n20000"], "aliases": aliases}))
    v = load_vocabulary(p)
    assert v.map("n0") == v.map("n12345") == "n20000" and not v.unknown
    aliases["n20000"] = "n7"
    p.write_text(yaml.safe_dump({"aliases": aliases}))
    with pytest.raises(InputError, match=r"aliases: cycle n7 -> n8 -> n9 -> \.\.\. -> n20000 -> n7"):
        load_vocabulary(p)


# -- tune-beta -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("spec, word", [("0:inf:1", "START:STOP:STEP"), ("0:1:1e-300", "at most 200"),
                                        ("-8.5,0,1", "[0, 1000]"), ("0,1,1e9", "[0, 1000]"), ("a,b", "START")])
def test_tune_beta_grid_is_validated(run, tmp_path, spec, word):
    r = run("tune-beta", EXAMPLE, "--betas", spec, "-o", tmp_path / "p.yaml")
    one_line_error(r, "--betas", word)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("rows, word", [
    (["x,cup,3"], "row 2: beta/distance_m"), (["1,,3"], "row 2: target: empty"), (["1e9,cup,3"], "row 2: beta"),
    (["-8.5,cup,3"], "row 2: beta"), (["1,cup,-3"], "row 2: distance_m"), (["1,cup,nan"], "row 2: distance_m"),
])
def test_tune_beta_measurements_are_validated(run, tmp_path, rows, word):
    m = tmp_path / "m.csv"
    m.write_text("\n".join(["beta,target,distance_m"] + rows + ["0,cup,4", "2,cup,5", "3,cup,6"]) + "\n")
    r = run("tune-beta", "--measurements", m, "-o", tmp_path / "p.yaml")
    one_line_error(r, "m.csv", word)
    assert not (tmp_path / "p.yaml").exists()


def test_tune_beta_weak_fit_needs_force_and_keeps_small_p(run, tmp_path):
    rng = np.random.default_rng(1)
    m = tmp_path / "m.csv"
    rows = ["beta,target,distance_m"] + [f"{b},cup,{20 + 0.02 * (b - 1.5) ** 2 + rng.normal(0, 3):.4f}"
                                         for b in np.arange(0, 3.01, 0.5) for _ in range(8)]
    m.write_text("\n".join(rows) + "\n")
    r = run("tune-beta", "--measurements", m, "-o", tmp_path / "p.yaml")
    assert r.exit_code == 1 and "R^2 < 0.2" in r.stderr and not (tmp_path / "p.yaml").exists()
    r = run("tune-beta", "--measurements", m, "-o", tmp_path / "p.yaml", "--force")
    assert r.exit_code == 0
    meta = yaml.safe_load((tmp_path / "p.yaml").read_text())["meta"]
    assert meta["forced"] is True and any("R^2" in w for w in meta["fit"]["warnings"])
    # a strong fit: p far below 1e-6 must not be written as 0.0
    rows = ["beta,target,distance_m"] + [f"{b},cup,{20 + 3 * (b - 1.5) ** 2 + rng.normal(0, 0.1):.4f}"
                                         for b in np.arange(0, 3.01, 0.5) for _ in range(8)]
    m.write_text("\n".join(rows) + "\n")
    r = run("tune-beta", "--measurements", m, "-o", tmp_path / "q.yaml")
    assert r.exit_code == 0, r.stderr
    p = yaml.safe_load((tmp_path / "q.yaml").read_text())["meta"]["fit"]["f_test_p"]
    assert 0 < p < 1e-6


@pytest.mark.slow
def test_tune_beta_streams_episodes_and_resume_equals_uninterrupted(run, tmp_path):
    pl = tmp_path / "pl.yaml"
    pl.write_text("placements:\n- {target: cup, x: 6.90, y: 0.85}\n- {target: remote, x: 1.70, y: -1.50}\n")
    args = ["tune-beta", EXAMPLE, "--placements", pl, "--betas", "0,1,2", "--seeds", "1", "--holdout-seeds", "0",
            "--jobs", "1", "--force"]
    r = run(*args, "-o", tmp_path / "a.yaml")
    assert r.exit_code == 0, r.stderr
    full = (tmp_path / "a.episodes.jsonl").read_text().splitlines()
    assert len(full) == 6 and all(json.loads(x)["beta"] in (0, 1, 2) for x in full)
    # interrupted after three episodes and a half-written fourth line
    cut = tmp_path / "b.episodes.jsonl"
    cut.write_text("\n".join(full[:3]) + "\n" + full[3][:20])
    r = run(*args, "-o", tmp_path / "b.yaml", "--episodes", cut)
    one_line_error(r, "b.episodes.jsonl", "exists")  # not resumed by accident
    r = run(*args, "-o", tmp_path / "b.yaml", "--episodes", cut, "--resume")
    assert r.exit_code == 0, r.stderr and "resuming" in r.stderr
    a = yaml.safe_load((tmp_path / "a.yaml").read_text())
    b = yaml.safe_load((tmp_path / "b.yaml").read_text())
    assert {k: v for k, v in a.items() if k != "meta"} == {k: v for k, v in b.items() if k != "meta"}
    assert a["planner"]["params"]["beta"] == b["planner"]["params"]["beta"] and a["meta"]["fit"] == b["meta"]["fit"]
    assert sorted(cut.read_text().splitlines()) == sorted(full)


# -- COCO --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("mutate, words", [
    (lambda x: x["images"][0].update(id="abc"), ["images[0]: id"]),
    (lambda x: x["images"][0].update(id=1e30), ["images[0]: id"]),
    (lambda x: x["categories"][0].update(id=2**63), ["categories[0]: id"]),
    (lambda x: x.update(categories=[]), ["categories: empty"]),
    (lambda x: x["annotations"][0].update(image_id=1.7), ["annotations: image_id", "1.7"]),
    (lambda x: x["annotations"][0].update(category_id=1e30), ["annotations: category_id"]),
    (lambda x: x.update(annotations={"a": 1}), ["annotations: expected a JSON array"]),
    (lambda x: x.update(annotations=None), ["annotations: expected a JSON array"]),
    (lambda x: x["categories"][0].update(name=None), ["categories[0]: name"]),
    (lambda x: x["images"].append(dict(x["images"][0])), ["images: id", "appears 2 times"]),
])
def test_coco_fields_are_validated(run, tmp_path, mutate, words):
    from ..conftest import DATA

    doc = json.loads((DATA / "coco" / "instances_val2014_100.json").read_text())
    mutate(doc)
    (tmp_path / "c.json").write_text(json.dumps(doc))
    r = run("-q", "priors", "build", "--coco", tmp_path / "c.json", "-o", tmp_path / "p.json")
    one_line_error(r, "c.json", *words)
    assert not (tmp_path / "p.json").exists()


# -- interruptions, full disks, read-only folders --------------------------------------------------------


def test_sigterm_removes_the_temp_file(tmp_path):
    import subprocess
    import sys

    script = (
        "import sys, time\n"
        "from objsearch.fileio import atomic_text\n"
        f"with atomic_text({str(tmp_path / 'out.txt')!r}) as fh:\n"
        "    fh.write('half'); fh.flush(); print('writing', flush=True); time.sleep(60)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "writing"
    assert any(x.name.startswith(".out.txt.") for x in tmp_path.iterdir())  # the temp file exists meanwhile
    p.terminate()
    assert p.wait(timeout=30) == 143
    p.stdout.close()
    assert list(tmp_path.iterdir()) == []


def test_full_disk_and_read_only_folder_name_the_output(run, tmp_path, monkeypatch):
    import errno
    import tempfile

    import objsearch.fileio as fio

    real_open = open

    def full_disk_open(path, mode="r", *a, **k):
        fh = real_open(path, mode, *a, **k)
        if "w" in mode and ".tmp" in str(path):
            def write(data):
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
            fh.write = write
        return fh

    monkeypatch.setattr("builtins.open", full_disk_open)
    out = tmp_path / "w.json"
    r = run("world", "show", EXAMPLE, "--json")  # reads only: unaffected
    assert r.exit_code == 0
    with pytest.raises(OSError, match="No space left on device") as e:
        with fio.atomic_text(out) as fh:
            fh.write("x")
    assert e.value.filename == str(out) and list(tmp_path.iterdir()) == []
    monkeypatch.setattr("builtins.open", real_open)

    def read_only(*a, **k):
        raise PermissionError(errno.EROFS, "Read-only file system", str(tmp_path / ".g.npy.xyz.tmp.npy"))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    r = run("map", "grid", EXAMPLE.parent / "map.yaml", "-o", tmp_path / "g.npy")
    one_line_error(r, f"{tmp_path / 'g.npy'}: Read-only file system")
    assert ".tmp" not in r.stderr


def test_progress_bar_only_on_a_terminal_and_not_with_quiet(monkeypatch, capsys):
    import io
    import sys

    import click

    from objsearch_cli.options import progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    for quiet, tty, shown in ((False, True, True), (True, True, False), (False, False, False)):
        err = Tty() if tty else io.StringIO()
        monkeypatch.setattr(sys, "stderr", err)
        with click.Context(cli, obj={"quiet": quiet}):
            with progress(total=3, desc="simulate", unit="episode") as bar:
                for _ in range(3):
                    bar.update(1)
        assert ("simulate:" in err.getvalue() and "/3" in err.getvalue()) == shown, (quiet, tty, err.getvalue())


def test_simulate_progress_names_the_placement(run, tmp_path):
    pl = tmp_path / "pl.yaml"
    pl.write_text("placements:\n- {target: cup, x: 6.9, y: 0.85}\n")
    r = run("simulate", EXAMPLE, "--placements", pl, "-v", "--protocol", "room")
    assert r.exit_code == 0, r.stderr
    assert "[1/1] rate cup at (6.9, 0.85) seed 0" in r.stderr  # the default profile's planner
    r = run("simulate", EXAMPLE, "--placements", pl, "--protocol", "room")
    assert "[1/1]" not in r.stderr and json.loads(r.stdout)["target"] == "cup"


# -- priors -----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.update(proxies=-1), "proxies"),
    (lambda d: d.update(sources=1e308), "sources"),
    (lambda d: d["sources"][0]["givens"].update(cup=1e308), "givens['cup']"),
    (lambda d: d["sources"][0]["classes"].append(5), "classes"),
    (lambda d: d.update(smoothing=[1]), "smoothing"),
    (lambda d: d["sources"][0].update(meta=3), "meta"),
])
def test_priors_file_fields(run, tmp_path, mutate, field):
    from ..conftest import PRIORS

    doc = json.loads(PRIORS.read_text())
    mutate(doc)
    (tmp_path / "p.json").write_text(json.dumps(doc))
    r = run("priors", "table", tmp_path / "p.json", "--kind", "object-room")
    one_line_error(r, "p.json", field)
    assert r.stdout == ""


def test_priors_build_refuses_empty_counts_and_merge_refuses_doubling(run, tmp_path):
    from ..conftest import PRIORS

    csv = tmp_path / "scene.csv"
    csv.write_text("image,scene_type,object\n1,,cup\n2,,bed\n")
    r = run("-q", "priors", "build", "--scene-objects", csv, "-o", tmp_path / "p.json")
    one_line_error(r, "scene.csv", "no counts")
    r = run("priors", "merge", PRIORS, PRIORS, "-o", tmp_path / "m.json")
    one_line_error(r, "given twice")
    (tmp_path / "copy.json").write_text(PRIORS.read_text())
    r = run("priors", "merge", PRIORS, tmp_path / "copy.json", "-o", tmp_path / "m.json")
    one_line_error(r, "copy.json", "double")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy.json", "scene.csv"]


# -- NYU-Depth V2 .mat ------------------------------------------------------------------------------------------


def _nyu(path, scenes=("bedroom", "kitchen"), names=("bed", "cup"), labels=None, numeric=None, labels_as=None):
    import h5py

    from ..test_priors import write_nyu_mat

    if labels is None:
        labels = np.zeros((len(scenes), 4, 3), dtype=np.uint16)
        labels[:, 0, 0] = 1
    write_nyu_mat(path, list(scenes), list(names), labels)
    if numeric or labels_as is not None:
        with h5py.File(path, "a") as f:
            if numeric:
                del f[numeric]
                f.create_dataset(numeric, data=np.arange(len(scenes), dtype=float)[None, :])
            if isinstance(labels_as, str) and labels_as == "group":
                del f["labels"]
                f.create_group("labels")
            elif labels_as is not None:
                del f["labels"]
                labels_as = np.asarray(labels_as)
                f.create_dataset("labels", data=labels_as)
    return path


@pytest.mark.parametrize("kw, words", [
    ({"numeric": "sceneTypes"}, ["sceneTypes", "MATLAB strings"]),
    ({"numeric": "names"}, ["names", "MATLAB strings"]),
    ({"labels_as": "group"}, ["labels", "a group"]),
    ({"labels_as": np.float64(3.0)}, ["labels", "3-D integer"]),
    ({"labels_as": np.full((2, 4, 3), 0.5)}, ["labels", "3-D integer"]),
    ({"labels": np.full((2, 4, 3), -1, dtype=np.int16)}, ["labels[0]", "negative"]),
    ({"labels_as": np.zeros((0, 4, 3), np.uint16)}, ["labels", "no label images"]),
])
def test_nyu_mat_fields(run, tmp_path, kw, words):
    p = _nyu(tmp_path / "nyu.mat", **kw)
    r = run("-q", "priors", "build", "--nyu", p, "-o", tmp_path / "p.json")
    one_line_error(r, "nyu.mat", *words)
    assert not (tmp_path / "p.json").exists()


def test_nyu_mat_corrupted_byte(run, tmp_path):
    p = _nyu(tmp_path / "nyu.mat")
    raw = bytearray(p.read_bytes())
    rng = np.random.default_rng(0)
    codes = set()
    for _ in range(20):
        bad = bytearray(raw)
        bad[int(rng.integers(512, len(raw)))] ^= 0xFF
        p.write_bytes(bytes(bad))
        r = run("-q", "priors", "build", "--nyu", p, "-o", tmp_path / "p.json", "--overwrite")
        assert r.exit_code in (0, 1) and "Traceback" not in r.output, r.output
        if r.exit_code:
            assert len(r.stderr.strip().splitlines()) == 1 and "nyu.mat" in r.stderr
        codes.add(r.exit_code)
    assert 1 in codes


def test_coco_key_names_nested_in_values_do_not_mislead_the_scanner(run, tmp_path):
    from ..conftest import DATA

    doc = json.loads((DATA / "coco" / "instances_val2014_100.json").read_text())

    def build(d, name):
        (tmp_path / f"{name}.json").write_text(json.dumps(d))
        r = run("-q", "priors", "build", "--coco", tmp_path / f"{name}.json", "-o", tmp_path / f"{name}.out.json")
        assert r.exit_code == 0, r.stderr
        return json.loads((tmp_path / f"{name}.out.json").read_text())["sources"][0]

    plain = build(doc, "plain")
    first = {"info": {"images": [{"id": 5}], "annotations": [], "categories": "x"},
             **{k: v for k, v in doc.items() if k != "info"}}
    inner = {**doc, "images": [dict(im, categories=[1]) for im in doc["images"]]}
    for name, d in (("first", first), ("inner", inner)):
        s = build(d, name)
        assert (s["givens"], s["pairs"]) == (plain["givens"], plain["pairs"]), name


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_simulate_with_workers_stops_cleanly_on_ctrl_c_and_sigterm(sig, code):
    import signal
    import subprocess
    import sys

    sig = getattr(signal, sig)
    p = subprocess.Popen([sys.executable, "-m", "objsearch_cli.main", "simulate", str(EXAMPLE), "--placements",
                          str(EXAMPLE.parent / "targets.yaml"), "--seeds", "3", "--jobs", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    first = p.stdout.readline()  # an episode has ended: the workers are busy
    assert json.loads(first)["target"]
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, (p.returncode, err)
    assert "Traceback" not in err and "BrokenPipeError" not in err and "KeyboardInterrupt" not in err, err
    assert all(json.loads(line) for line in out.splitlines())  # whole records only


def test_detection_labels_stay_inside_the_image():
    from objsearch_cli.detect_cmd import label_origin

    shape = (100, 200, 3)
    assert label_origin((50, 40, 90, 80), (60, 14), shape) == (50, 38)  # above the box
    x, y = label_origin((10, 0, 90, 80), (60, 14), shape)  # box at the top edge: label inside it
    assert y - 14 >= 0 and y <= 100
    x, y = label_origin((180, 50, 199, 80), (60, 14), shape)  # near the right edge: shifted left
    assert x + 60 <= 200


def test_an_object_the_priors_do_not_know_gets_the_background_its_notice_promises(tmp_path):
    """Eq. (2) by hand: a class with no p(o_τ | o_s) is no o_s of the sum, so its cells take the
    second line, p(o_τ | r*), as the notice says (they got confidence x background, 0.05 here)."""
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap

    from ..conftest import write_priors

    art = "\n".join(["#" * 8] + ["#" + "." * 6 + "#"] * 6 + ["#" * 8])
    m = write_ascii_map(tmp_path, art, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "k", "type": "kitchen", "polygon": box(1, 1, 7, 7)}],
                    objects=[{"id": "t", "class": "dining table", "confidence": 0.5, "footprint": box(2, 2, 4, 4)},
                             {"id": "d", "class": "dumbbell", "confidence": 0.5, "footprint": box(5, 5, 7, 7)}])
    # p(cup | kitchen) = (0 + 1) / (8 + 2) = 0.1; p(cup | dining table) = (5 + 1) / (8 + 2) = 0.6; dumbbell: none
    priors = load_priors(write_priors(
        tmp_path / "p.json", room_pairs={}, room_givens={"kitchen": 8, "bedroom": 8},
        obj_pairs={("cup", "dining table"): 5}, obj_givens={"dining table": 8, "cup": 9},
        classes_room={"cup"}, classes_obj={"cup", "dining table"}))
    pm, notices = build_probmap(load_world(w), priors, "cup", sigma_m=0.0)
    # 36 cells: the table's 4 at 0.5 * 0.6 = 0.3, the other 32 (the dumbbell's 4 among them) at 0.1; total 4.4
    expected = np.zeros((8, 8))
    expected[1:7, 1:7] = 0.1 / 4.4
    expected[4:6, 2:4] = 0.3 / 4.4  # table at x 2..4, y 2..4: image rows 4, 5, columns 2, 3
    np.testing.assert_allclose(pm.values, expected, rtol=0, atol=1e-15)
    assert any("dumbbell" in n and "background value" in n for n in notices), notices


@pytest.mark.parametrize("bad, words", [
    (["--start", "100,100"], ["world.yaml", "--start 100,100 lies outside the map"]),
    (["--index", "7"], ["targets.yaml", "--index 7 is out of range (0..2)"]),
])
def test_search_with_a_start_or_index_the_data_refuse_writes_nothing(run, tmp_path, bad, words):
    # both are found bad only against the world / placements: the probability map and goal list
    # are computed by then, and must not be left behind
    out = tmp_path / "out"
    r = run("-q", "search", EXAMPLE, "--target", "cup", "-o", out, *bad)
    one_line_error(r, *words)
    assert "--from" not in r.stderr
    assert not out.exists()
