"""Whole commands through click's CliRunner: exact exit codes, data on stdout, nothing half-written."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from objsearch_cli.main import cli

from ..conftest import DATA, EXAMPLE, PRIORS


@pytest.fixture
def run():
    def _run(*args, input=None):
        return CliRunner().invoke(cli, [str(a) for a in args], input=input, catch_exceptions=False)
    return _run


def test_version_and_help_for_every_command(run):
    r = run("--version")
    assert r.exit_code == 0 and "objsearch" in r.output
    def walk(group, path):
        for name, cmd in group.commands.items():
            res = run(*path, name, "--help")
            assert res.exit_code == 0, (path, name)
            if not hasattr(cmd, "commands"):
                assert "objsearch " in res.output, f"{' '.join(path + [name])} --help has no shell example"
            else:
                walk(cmd, path + [name])
    walk(cli, [])


@pytest.mark.parametrize("command", ["search", "simulate", "benchmark", "tune-beta", "serve-robot"])
def test_settings_help_and_profile_show_state_the_shipped_profiles_values(command, run):
    # the settings are no longer options of their own: --profile/--planner/--set on each command,
    # and `objsearch profile show` prints every value of the shipped profiles/*.yaml
    from pathlib import Path

    import objsearch

    params = {p.name: p for p in cli.commands[command].params}
    helps = {k: " ".join(p.help.split()) for k, p in params.items() if getattr(p, "help", None)}
    assert "profile" in params and "sets" in params and ("planner" in params or "planners" in params), command
    default = "paper" if command == "tune-beta" else "default"  # beta belongs to eq. (7): tune-beta tunes the paper's
    assert f"[default: {default}]" in helps["profile"] and "profile show" in helps["profile"], helps["profile"]
    assert "--set planner.beta=2" in helps["sets"], helps["sets"]
    for gone in ("beta", "sigma", "distance", "update", "selection", "rooms", "horizon", "stop", "max_time_s",
                 "calibration", "sigma_mode", "detect_s", "p_detect", "strategy", "d_min_m"):
        assert gone not in params, (command, gone)
    shipped = Path(objsearch.__file__).parent / "profiles"
    for name in ("default", "paper"):
        doc = yaml.safe_load((shipped / f"{name}.yaml").read_text())
        r = run("profile", "show", "--profile", name)
        assert r.exit_code == 0, r.output
        shown = yaml.safe_load(r.stdout)
        for sec, part in doc.items():
            for key, value in part.items():
                got = shown[sec][key]
                if key == "params":  # every parameter the file gives, the planner's defaults besides
                    assert {k: got[k] for k in value} == value, (name, got, value)
                else:
                    assert got == value, (name, sec, key, got, value)


def test_map_show_json_and_grid(run, tmp_path):
    r = run("map", "show", DATA / "maps" / "ros1_map_server_test" / "testmap.yaml", "--json")
    assert r.exit_code == 0
    s = json.loads(r.stdout)
    assert s["width"] == 10 and s["cells"]["free"] + s["cells"]["occupied"] == 100
    out = tmp_path / "g.npy"
    r = run("map", "grid", DATA / "maps" / "ros1_map_server_test" / "testmap.yaml", "-o", out)
    assert r.exit_code == 0 and r.stdout == ""
    g = np.load(out)
    assert g.dtype == np.int8 and g.shape == (10, 10)
    r = run("map", "grid", DATA / "maps" / "ros1_map_server_test" / "testmap.yaml", "-o", out)
    assert r.exit_code == 1 and "exists" in r.stderr and str(out) in r.stderr


def test_missing_image_is_one_line_no_output(run, tmp_path):
    out = tmp_path / "g.npy"
    r = run("map", "grid", DATA / "maps" / "nav2" / "empty_room.yaml", "-o", out)
    assert r.exit_code == 1
    assert r.stderr.count("\n") == 1 and "empty_room.yaml" in r.stderr and "image" in r.stderr
    assert "Traceback" not in r.output and not out.exists() and list(tmp_path.iterdir()) == []


def test_world_commands(run, tmp_path):
    r = run("world", "check", EXAMPLE)
    assert r.exit_code == 0 and "valid" in r.stdout
    r = run("world", "show", EXAMPLE, "--json")
    s = json.loads(r.stdout)
    assert len(s["rooms"]) == 6 and len(s["objects"]) == 31
    r = run("world", "plot", EXAMPLE, "-o", tmp_path / "w.png")
    assert r.exit_code == 0 and (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
    bad = tmp_path / "bad.yaml"
    bad.write_text("map: nope.yaml\nrooms: []\n")
    r = run("world", "check", bad)
    assert r.exit_code == 1 and "nope.yaml" in r.stderr


def test_priors_commands(run, tmp_path):
    out = tmp_path / "p.json"
    r = run("priors", "build", "--coco", DATA / "coco" / "instances_val2014_100.json",
            "--scene-objects", DATA / "scene_objects" / "test654_scene_objects13.csv", "-o", out)
    assert r.exit_code == 0, r.stderr
    r = run("priors", "table", out, "--kind", "object-room")
    lines = r.stdout.splitlines()
    assert lines[0] == "target,given,count_both,count_given,probability"
    assert "bed,bedroom,154,191," in r.stdout
    r = run("priors", "show", PRIORS, "--target", "cup", "--json")
    d = json.loads(r.stdout)
    # iTHOR's 20 kitchens all hold a cup; Housekeep adds 0.5 x its 10 annotators' votes (priors/MANIFEST.md)
    kitchen = d["object_room"][0]
    assert kitchen["given"] == "kitchen" and kitchen["count_given"] == 25 and 20 < kitchen["count_both"] < 25
    r = run("priors", "show", PRIORS, "--target", "cupp")
    assert r.exit_code == 1 and "nearest known: cup" in r.stderr
    r = run("priors", "build", "-o", tmp_path / "x.json")
    assert r.exit_code == 2


def test_pipeline_probmap_viewpoints_goals(run, tmp_path):
    pm = tmp_path / "cup.yaml"
    r = run("probmap", EXAMPLE, "--target", "cup", "-o", pm)
    assert r.exit_code == 0 and "dining_room" in r.stderr
    meta = yaml.safe_load(pm.read_text())["objsearch"]
    # rooms by mass (the default profile, docs/method.md): the kitchen, the bedroom, then the dining room
    assert meta["room"] == "kitchen" and [r["id"] for r in meta["rooms_ranked"][:3]] == ["kitchen", "bedroom", "dining_room"]
    gen = run("viewpoints", "generate", pm, "--seed", 4)
    assert gen.exit_code == 0 and "coverage" in gen.stderr
    assert gen.stdout == run("viewpoints", "generate", pm, "--seed", 4).stdout  # byte for byte
    scored = run("viewpoints", "score", pm, "-", input=gen.stdout)
    recs = [json.loads(line) for line in scored.stdout.splitlines()]
    assert all(len(r["segments"]) == 8 and r["p"] > 0 for r in recs)
    # eq. (5)-(6) recounted cell by cell from the written map by the reference implementation
    from objsearch.probmap import load_probmap
    from objsearch.visibility import SensorModel, reference_look
    from objsearch.world import load_world

    pmap, world = load_probmap(pm), load_world(EXAMPLE)
    for rec in recs[:3]:
        p_sum, n, sp, sn = reference_look(pmap.values, world.searchable(meta["room"]), world.opaque,
                                          world.map.info.resolution, SensorModel(), rec["row"], rec["col"])
        assert rec["cells"] == n and rec["p"] == pytest.approx(p_sum / n, rel=1e-9)
        assert [s["p"] for s in rec["segments"]] == pytest.approx([a / b if b else 0.0 for a, b in zip(sp, sn)], rel=1e-9)
    sel = run("viewpoints", "select", "-", "--from", "5.2,-3.5", "--distance", "path", input=scored.stdout)
    assert sel.exit_code == 0
    chosen = json.loads(sel.stdout)
    assert chosen["best"]["id"] == chosen["ranking"][0]["id"] and chosen["best_segments"]
    goals = run("goals", "-", "--format", "csv", input=sel.stdout)
    rows = goals.stdout.splitlines()
    assert rows[0].startswith("seq,x,y,yaw,frame_id") and len(rows) == 1 + len(chosen["best_segments"])
    r = run("plot", pm, "--overlay", "-", "-o", tmp_path / "fig", input=sel.stdout)
    assert r.exit_code == 0 and (tmp_path / "fig" / "cup.png").exists()
    # the rate selection, recounted from the scored records: mass = mean p x cells, seconds =
    # straight-line d / 0.2 m/s + turn from yaw 0 / 0.5 rad/s + 20 s per look (the paper profile)
    sel = run("viewpoints", "select", "-", "--from", "5.2,-3.5,0", "--selection", "rate", input=scored.stdout)
    assert sel.exit_code == 0, sel.stderr
    chosen = json.loads(sel.stdout)

    def rate(rec, seg):
        turn = abs((seg["yaw"] + math.pi) % (2 * math.pi) - math.pi)
        return seg["p"] * seg["cells"] / (math.hypot(rec["x"] - 5.2, rec["y"] + 3.5) / 0.2 + turn / 0.5 + 20.0)

    best = max(((rate(r, g), r["id"], g["q"]) for r in recs for g in r["segments"]), key=lambda t: (t[0], -t[1], -t[2]))
    assert (chosen["best"]["id"], chosen["best_segments"][0]["q"]) == best[1:]
    assert chosen["best"]["rate"] == pytest.approx(best[0]) and len(chosen["best_segments"]) == 1
    goals = run("goals", "-", "--format", "yaml", input=sel.stdout)
    assert goals.exit_code == 0 and len(yaml.safe_load(goals.stdout)["goals"]) == 1


def test_bad_pipeline_input(run, tmp_path):
    pm = tmp_path / "cup.yaml"
    run("probmap", EXAMPLE, "--target", "cup", "-o", pm)
    r = run("viewpoints", "score", pm, "-", input='{"x": 7.0, "y": -2.0}\nnot json\n')
    assert r.exit_code == 1 and "line 2" in r.stderr
    r = run("viewpoints", "select", "-", "--from", "100,100", "--probmap", pm, input='{"id":0,"x":7,"y":-2,"row":1,"col":1,"p":0.1}\n')
    assert r.exit_code == 1 and "outside the map" in r.stderr
    r = run("viewpoints", "select", "-", "--from", "abc", input="")
    assert r.exit_code == 2
    r = run("probmap", EXAMPLE, "--target", "cup", "--room", "garage", "-o", tmp_path / "g.yaml")
    assert r.exit_code == 1 and "garage" in r.stderr and not (tmp_path / "g.yaml").exists()


@pytest.mark.parametrize("command", ["sim-robot", "search"])
def test_an_option_off_the_data_is_a_data_error_naming_option_and_file(run, command, tmp_path):
    """docs/cli.md's exit codes: a value outside its fixed range is a usage error (2), a value
    checked against a file (a placement that is not there, a start off the map) a data error (1)."""
    placements = EXAMPLE.parent / "targets.yaml"
    base = [command, EXAMPLE, "--placements", placements]
    base += ["--port", "0"] if command == "sim-robot" else ["--target", "cup", "-o", tmp_path]
    pls = yaml.safe_load(placements.read_text())["placements"]
    n = len(pls) if command == "sim-robot" else sum(p["target"] == "cup" for p in pls)  # search counts the target's
    cases = [(["--index", str(n)], ["--index", str(placements)])]
    if command == "sim-robot":
        cases.append((["--index", "0", "--start", "100,100"], ["--start", str(EXAMPLE)]))
    for extra, words in cases:
        r = CliRunner().invoke(cli, [str(a) for a in base + extra])
        assert r.exit_code == 1 and "Traceback" not in r.output and "Usage:" not in r.output, r.output
        errors = [x for x in r.stderr.splitlines() if x.startswith("objsearch: error:")]  # notices may precede it
        assert len(errors) == 1 and all(w in errors[0] for w in words), (extra, r.stderr)
    r = CliRunner().invoke(cli, [str(a) for a in base + ["--index", "-1"]])
    assert r.exit_code == 2  # outside the option's own range: still a usage error


def test_an_output_into_a_missing_folder_is_refused_before_any_work(run, tmp_path):
    """Issue #29: -o into a folder that does not exist is refused (one line naming the folder, exit
    1, no folder created), like every other bad output; an output folder itself (search -o out/,
    plot -o figures/) is still created when its parent exists."""
    missing = tmp_path / "nonexistent" / "dir"
    pm = tmp_path / "cup.yaml"
    assert run("probmap", EXAMPLE, "--target", "cup", "-o", pm).exit_code == 0
    cases = [("world", "plot", EXAMPLE, "-o", missing / "x.png"),
             ("probmap", EXAMPLE, "--target", "cup", "-o", missing / "cup.yaml"),
             ("probmap", EXAMPLE, "--targets", "cup,tv", "-o", missing / "maps"),
             ("plot", pm, "-o", missing / "figures"),
             ("search", EXAMPLE, "--target", "cup", "-o", missing / "out"),
             ("priors", "merge", PRIORS, "-o", missing / "p.json"),
             ("priors", "build", "--coco", DATA / "coco" / "instances_val2014_100.json", "-o", missing / "p.json"),
             ("world", "generate", "-o", missing / "houses"),
             ("probmap", "evaluate", EXAMPLE, "-o", missing / "q.csv")]
    for args in cases:
        r = run(*args)
        assert r.exit_code == 1, (args, r.output)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "does not exist" in lines[0] and str(missing.parent) in lines[0], (args, r.stderr)
        assert not missing.parent.exists()
    r = run("plot", pm, "-o", tmp_path / "figures")
    assert r.exit_code == 0 and (tmp_path / "figures" / "cup.png").exists()


def test_start_and_target_messages_say_what_is_expected(run, tmp_path):
    r = run("search", EXAMPLE, "--target", "cup", "--start", "kitchen", "-o", tmp_path / "o")
    assert r.exit_code == 2 and "expected entrance, home or X,Y[,YAW] (metres, yaw in radians)" in r.stderr
    r = run("search", EXAMPLE, "--target", "cup,laptop", "-o", tmp_path / "o")
    assert r.exit_code == 2 and "one target" in r.stderr and "nearest" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_search_error_comes_before_any_note(run, tmp_path):
    """Issue #29: an error found against the files (--index past the placements) is the one line on
    stderr: the notes about the priors come only once everything is computed."""
    r = run("search", EXAMPLE, "--target", "cup", "--index", "99", "-o", tmp_path / "o")
    assert r.exit_code == 1
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and "--index 99" in r.stderr
    assert not (tmp_path / "o").exists()
    r = run("search", EXAMPLE, "--target", "cup", "-o", tmp_path / "o")
    assert r.exit_code == 0 and "note:" in r.stderr and "p(cup | room)" in r.stderr and "share of the mass" in r.stderr
