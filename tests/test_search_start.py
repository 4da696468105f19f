"""search and simulate for a real robot (issue #25, item 5): the default start is the world's home,
a start off the free space is refused, yaw is in radians, and a search without placements (or
with --overwrite over an earlier run) leaves exactly this run's files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from objsearch.errors import InputError
from objsearch.simulation import check_start, default_start
from objsearch.world import load_world
from objsearch_cli.main import cli

from .conftest import box, write_ascii_map, write_priors, write_world

# 0.5 m cells: x = 0.25 + 0.5 col, y = 0.25 + 0.5 (rows - 1 - row); '?' unknown at the north-east
ART = """
    ##############
    #..........???
    #............#
    #............#
    #............#
    ##############
"""
ROOMS = [{"id": "west", "type": "kitchen", "polygon": box(0.5, 0.5, 3.5, 2.5), "entrance": [1.0, 1.5]},
         {"id": "east", "type": "bedroom", "polygon": box(3.5, 0.5, 6.5, 2.5), "entrance": [6.0, 1.5]}]
TABLE = {"id": "table_1", "class": "table", "footprint": box(2.0, 1.0, 3.0, 2.0)}
HOME = {"x": 6.0, "y": 1.0, "yaw": 3.1416}
RADIUS = 0.1  # the hand-written profile's robot_radius_m below


@pytest.fixture
def house(tmp_path):
    """A two-room world with a home pose, a table, targets.yaml beside it, priors and a profile."""
    m = write_ascii_map(tmp_path, ART, resolution=0.5)
    write_world(tmp_path, m, ROOMS, [TABLE], home=HOME)
    write_world(tmp_path, m, ROOMS, [TABLE], name="nohome.yaml")
    (tmp_path / "targets.yaml").write_text("placements:\n- {target: cup, x: 1.25, y: 1.25}\n")
    pri = write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 9, ("cup", "bedroom"): 1},
                       room_givens={"kitchen": 10, "bedroom": 10}, obj_pairs={}, obj_givens={},
                       classes_room={"cup"}, classes_obj={"cup"})
    prof = tmp_path / "tiny.yaml"
    prof.write_text(yaml.safe_dump({"sensor": {"d_min_m": 0.6, "d_max_m": 2.0}, "robot": {"radius_m": RADIUS}}))
    return tmp_path, pri, prof


def _run(house, *args, world="world.yaml", command="search"):
    folder, pri, prof = house
    words = [command, str(folder / world), "--priors", str(pri), "--profile", str(prof)]
    if command == "search":
        words += ["--target", "cup"]
    return CliRunner().invoke(cli, words + [str(a) for a in args])


def test_the_default_start_is_home_else_the_entrance_with_a_note(house):
    folder = house[0]
    world = load_world(folder / "world.yaml")
    assert default_start(world) == ("home", None)
    assert default_start(world, in_room=True) == ("entrance", None)  # the paper's protocol
    name, notice = default_start(load_world(folder / "nohome.yaml"))
    assert name == "entrance" and "no home pose" in notice and "nohome.yaml" in notice
    outs = {}
    for key, world_file, args in (("default", "world.yaml", ()), ("home", "world.yaml", ("--start", "home")),
                                  ("entrance", "world.yaml", ("--start", "entrance")),
                                  ("nohome", "nohome.yaml", ())):
        r = _run(house, "-o", folder / key, *args, world=world_file)
        assert r.exit_code == 0, r.output
        outs[key] = (json.loads(r.stdout), r.stderr)
    assert outs["default"][0] == outs["home"][0]
    assert outs["default"][0]["distance_m"] != outs["entrance"][0]["distance_m"]  # home is in the far room
    assert "no home pose" not in outs["default"][1]
    assert outs["nohome"][0] == outs["entrance"][0]
    assert "the world has no home pose: the search starts at the entrance" in outs["nohome"][1]


def test_simulate_starts_at_home_too_and_says_which(house):
    folder = house[0]
    recs = {}
    for key, world_file, args in (("default", "world.yaml", ()), ("nohome", "nohome.yaml", ()),
                                  ("room", "world.yaml", ("--protocol", "room"))):
        r = _run(house, "--placements", folder / "targets.yaml", *args, world=world_file, command="simulate")
        assert r.exit_code == 0, r.output
        recs[key] = (json.loads(r.stdout.splitlines()[0]), r.stderr)
    assert recs["default"][0]["start"] == "home" and "no home pose" not in recs["default"][1]
    assert recs["nohome"][0]["start"] == "entrance" and "no home pose" in recs["nohome"][1]
    assert recs["room"][0]["start"] == "entrance" and "no home pose" not in recs["room"][1]


@pytest.mark.parametrize("xy, why", [
    ((0.25, 1.25), "lies on a wall or obstacle"),
    ((6.25, 2.25), "unknown space"),
    ((2.5, 1.5), "lies under mapped object 'table_1'"),
    ((0.75, 0.75), "is within 0.6 m of a wall, unknown space or furniture"),
    ((9.0, 1.0), "lies outside the map"),
])
def test_a_start_off_the_free_space_is_refused_naming_why(house, xy, why):
    world = load_world(house[0] / "world.yaml")
    with pytest.raises(InputError, match=r"--start [-\d.]+,[-\d.]+ ") as exc:
        check_start(world, *xy, robot_radius_m=0.6, name="--start")
    assert why in str(exc.value) and f"{xy[0]:g},{xy[1]:g}" in str(exc.value)
    check_start(world, 1.25, 1.25, 1.0, robot_radius_m=0.6)  # the free middle of the west room
    with pytest.raises(InputError, match="in degrees"):
        check_start(world, 1.25, 1.25, 90.0)


@pytest.mark.parametrize("command", ["search", "simulate"])
def test_the_cli_refuses_a_start_in_a_wall_and_a_yaw_in_degrees(house, command):
    folder = house[0]
    extra = ["-o", folder / "o"] if command == "search" else ["--placements", folder / "targets.yaml"]
    r = _run(house, "--start", "0.25,1.25", *extra, command=command)
    assert r.exit_code == 1 and r.stdout == ""
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "--start 0.25,1.25 is not on the free space" in r.stderr and "wall" in r.stderr
    r = _run(house, "--start", "1.25,1.25,90", *extra, command=command)
    assert r.exit_code == 2 and "yaw 90 is in radians" in r.stderr and "in degrees? 90 deg is 1.5708 rad" in r.stderr
    assert not (folder / "o").exists()
    r = _run(house, "--start", "1.25,1.25,1.5708", *extra, command=command)  # a yaw in radians is taken
    assert r.exit_code == 0, r.output


def test_search_without_placements_writes_the_map_and_goals_and_says_so(house):
    folder = house[0]
    r = _run(house, "-o", folder / "with")
    assert r.exit_code == 0, r.output
    full = json.loads(r.stdout)
    (folder / "targets.yaml").rename(folder / "elsewhere.yaml")
    r = _run(house, "-o", folder / "without")
    assert r.exit_code == 0, r.output
    assert "no simulated search was run: no targets.yaml beside" in r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 1
    line = json.loads(lines[0])
    # the same keys as with placements, less the placement and the metrics
    assert line == {k: full[k] for k in ("target", "planner", "profile", "settings", "seed")}
    assert list(line) == [k for k in full if k in line]
    assert sorted(p.name for p in (folder / "without").iterdir()) == ["cup.npy", "cup.yaml", "goals.yaml",
                                                                      "heatmap.png"]
    goals = yaml.safe_load((folder / "without" / "goals.yaml").read_text())["goals"]
    assert goals == yaml.safe_load((folder / "with" / "goals.yaml").read_text())["goals"] and goals
    # placements of other targets only: the same, with the reason
    (folder / "other.yaml").write_text("placements:\n- {target: book, x: 1.25, y: 1.25}\n")
    r = _run(house, "-o", folder / "other", "--placements", folder / "other.yaml")
    assert r.exit_code == 0 and json.loads(r.stdout) == line
    assert f"no simulated search was run: no placement of cup in {folder / 'other.yaml'}" in r.stderr
    # a --placements file that does not exist is an error, not a search without one
    r = _run(house, "-o", folder / "missing", "--placements", folder / "nope.yaml")
    assert r.exit_code == 1 and "nope.yaml: --placements: file not found" in r.stderr
    assert not (folder / "missing").exists()


def test_overwrite_removes_the_episode_of_an_earlier_run_only_once_this_run_succeeded(house, monkeypatch):
    folder = house[0]
    out = folder / "out"
    r = _run(house, "-o", out)
    assert r.exit_code == 0 and (out / "episode.json").is_file() and (out / "episode.png").is_file()
    (out / "notes.txt").write_text("mine\n")
    (out / "laptop.yaml").write_text("not search's output of this target\n")
    (folder / "targets.yaml").rename(folder / "elsewhere.yaml")
    r = _run(house, "-o", out)  # without --overwrite: refused, nothing touched
    assert r.exit_code == 1 and (out / "episode.json").is_file()
    # a run that fails while writing leaves the earlier episode in place
    import objsearch.plotting

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(objsearch.plotting, "plot_probmap", broken)
    r = _run(house, "-o", out, "--overwrite")
    assert r.exit_code != 0 and (out / "episode.json").is_file() and (out / "episode.png").is_file()
    monkeypatch.undo()
    r = _run(house, "-o", out, "--overwrite")
    assert r.exit_code == 0, r.output
    assert "removed episode.png, episode.json of an earlier run" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["cup.npy", "cup.yaml", "goals.yaml", "heatmap.png",
                                                     "laptop.yaml", "notes.txt"]


def test_start_help_states_the_units(house):
    for command in ("search", "simulate"):
        r = CliRunner().invoke(cli, [command, "--help"])
        text = " ".join(r.output.split())
        assert "yaw in radians" in text and "default: home if the world has one, else entrance" in text, command
    assert math.isclose(2 * math.pi, __import__("objsearch.simulation").simulation.MAX_YAW_RAD)


def test_sim_robot_refuses_a_start_its_robot_cannot_stand_on():
    # (-9.325, 2.525) is an occupied cell of the example house's outer wall
    ex = Path(__file__).resolve().parents[1] / "examples" / "small_house"
    r = CliRunner().invoke(cli, ["sim-robot", str(ex / "world.yaml"), "--placements", str(ex / "targets.yaml"),
                                 "--index", "0", "--start", "-9.325,2.525", "--port", "0"])
    assert r.exit_code == 1 and "--start -9.325,2.525" in r.output and "lies on a wall" in r.output, r.output
