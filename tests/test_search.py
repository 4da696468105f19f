"""The search loop and the simulator on tiny worlds."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from objsearch.planners import make_planner
from objsearch.priors import load_priors
from objsearch.search import SearchConfig, SearchLoop, update_bayes, update_halve
from objsearch.simulation import Placement, run_episode
from objsearch.visibility import SensorModel
from objsearch.world import load_world
from objsearch_cli.main import cli

from .conftest import EXAMPLE, box, write_ascii_map, write_priors, write_world

ART = """
    ##############
    #............#
    #............#
    #............#
    #............#
    ##############
"""


@pytest.fixture
def hall(tmp_path):
    m = write_ascii_map(tmp_path, ART, resolution=0.5)
    rooms = [{"id": "west", "type": "kitchen", "polygon": box(0.5, 0.5, 3.5, 2.5), "entrance": [1.0, 1.5]},
             {"id": "east", "type": "bedroom", "polygon": box(3.5, 0.5, 6.5, 2.5), "entrance": [6.0, 1.5]}]
    world = load_world(write_world(tmp_path, m, rooms))
    pri = load_priors(write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 9, ("cup", "bedroom"): 1},
                                   room_givens={"kitchen": 10, "bedroom": 10}, obj_pairs={}, obj_givens={},
                                   classes_room={"cup"}, classes_obj={"cup"}))
    cfg = SearchConfig(sensor=SensorModel(0.6, 2.0, 58.0, 8), robot_radius_m=0.1, rho=0.85)
    return world, pri, cfg


def never_firing(world, pri, cfg, start, rng, split_after=None, planner="utility", params=None):
    """A whole search with a detector that never fires, from pose ``start`` (x, y, yaw), planned by
    ``planner`` with ``params``; with ``split_after`` the state is saved after that many looks and
    restored into a fresh loop with a fresh planner (seeded differently, so only the saved state can
    carry on). Returns the looks (room, row, col, q) and the loop."""
    loop = SearchLoop(world, pri, "cup", cfg, make_planner(planner, params), rng=rng)
    (x, y, yaw), looks = start, []
    while (step := loop.plan(x, y, yaw)) is not None:
        for seg in step.segments:
            assert not loop.looked(step, seg, False)
            looks.append((step.room, step.viewpoint.row, step.viewpoint.col, seg.q))
            yaw = seg.yaw
        x, y = step.viewpoint.x, step.viewpoint.y
        if split_after is not None and len(looks) >= split_after:
            saved = json.loads(json.dumps(loop.state()))
            loop = SearchLoop(world, pri, "cup", cfg, make_planner(planner, params), rng=rng + 1000)
            loop.restore(saved)
            split_after = None
    return looks, loop


def _spl(rec):
    """SPL by its definition: success x l / max(p, l), 1 when seen from the start (l = p = 0)."""
    if not rec["success"]:
        return 0.0
    longest = max(rec["distance_m"], rec["shortest_m"])
    return pytest.approx(rec["shortest_m"] / longest if longest > 0 else 1.0, abs=1e-4)


def test_eq10_and_bayes_by_hand():
    p = np.array([[0.4, 0.6]])
    np.testing.assert_allclose(update_halve(p, np.array([0])), [[0.2, 0.6]])
    # miss rate 0.5: explored 0.4 -> 0.2, Z = 1 - 0.5 * 0.4 = 0.8 -> [0.25, 0.75]
    np.testing.assert_allclose(update_bayes(p, np.array([0]), 0.5), [[0.25, 0.75]])


def test_rooms_in_eq1_order_and_never_firing_detector_covers_everything(hall):
    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", cfg, rng=0)
    assert loop.s.room_order == ["west", "east"]  # p = 10/12 > 2/12
    x, y = 1.0, 1.5
    visited = []
    while (step := loop.plan(x, y)) is not None:
        visited.append(step.room)
        for seg in step.segments:
            assert not loop.looked(step, seg, detected=False)
        x, y = step.viewpoint.x, step.viewpoint.y
    assert not loop.found
    assert visited[0] == "west" and visited[-1] == "east" and visited == sorted(visited, key=["west", "east"].index)
    assert loop.s.rooms_searched == ["west", "east"]
    # every room was left because it was covered (C > rho), not given up early
    assert loop.coverage("west") > 0.85 and loop.coverage("east") > 0.85


def test_found_in_the_first_room(hall):
    world, pri, cfg = hall
    rec = run_episode(world, pri, Placement("cup", 2.0, 1.5), cfg, seed=1, start=(1.0, 1.5, 0.0))
    assert rec["found"] and rec["rooms_searched"] == 1 and rec["segments"] >= 1
    assert rec["first_room"] == "west"
    assert rec["spl"] == _spl(rec)


def test_resume_gives_the_same_result(hall):
    world, pri, cfg = hall
    looks, _ = never_firing(world, pri, cfg, (1.0, 1.5, 0.0), 5)
    assert never_firing(world, pri, cfg, (1.0, 1.5, 0.0), 5, split_after=3)[0] == looks


def _simulate(tmp_path, placement: str, *args) -> list[dict]:
    """``objsearch simulate`` on the example house with one placement; its records."""
    pl = tmp_path / "pl.yaml"
    pl.write_text(f"placements:\n- {placement}\n")
    r = CliRunner().invoke(cli, ["simulate", str(EXAMPLE), "--placements", str(pl), *args], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines()]


def test_records_name_the_profile_that_produced_them(tmp_path):
    place = "{target: cup, x: 6.9, y: 0.85, support: KitchenTable_01_001}"
    default, = _simulate(tmp_path, place, "--seeds", "1")
    utility, = _simulate(tmp_path, place, "--seeds", "1", "--planner", "utility")
    paper, = _simulate(tmp_path, place, "--seeds", "1", "--profile", "paper")
    # the profile's name and its settings' digest follow the planner (cli/search_cmd.py simulate's help)
    assert list(default)[3:6] == ["planner", "profile", "settings"]
    assert (default["planner"], default["profile"]) == ("rate", "default")  # the default profile's planner
    assert (utility["planner"], utility["profile"]) == ("utility", "default")
    assert (paper["planner"], paper["profile"]) == ("utility", "paper")
    # the same planner under two profiles: different settings, different searches
    assert len({default["settings"], utility["settings"], paper["settings"]}) == 3
    assert (utility["segments"], utility["time_s"]) != (paper["segments"], paper["time_s"])
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["search", str(EXAMPLE), "--target", "cup", "-o", str(out)], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    line = json.loads(r.stdout.splitlines()[-1])
    assert (line["planner"], line["profile"]) == ("rate", "default")
    assert json.loads((out / "episode.json").read_text())["profile"] == "default"


def test_simulate_command_records(tmp_path):
    recs = _simulate(tmp_path, "{target: cup, x: 6.9, y: 0.85, support: KitchenTable_01_001}", "--planner", "utility",
                     "--planner", "random", "--seeds", "1")
    assert [x["planner"] for x in recs] == ["utility", "random"]
    for rec in recs:
        assert {"target", "x", "y", "planner", "profile", "settings", "seed", "found", "distance_m", "time_s", "coverage", "viewpoints",
                "segments", "rooms_searched", "spl"} <= set(rec)
        # the paper profile's clock: 0.2 m/s, 20 s per look, and a turn of at most pi at 0.5 rad/s per look
        fixed = rec["distance_m"] / 0.2 + 20.0 * rec["segments"]
        assert fixed - 1e-2 <= rec["time_s"] <= fixed + rec["segments"] * math.pi / 0.5 + 1e-2
        assert 1 <= rec["viewpoints"] <= rec["segments"] and rec["rooms_searched"] >= 1
        assert rec["spl"] == _spl(rec)

def test_search_main_command(tmp_path):
    r = CliRunner().invoke(cli, ["search", str(EXAMPLE), "--target", "cup", "-o", str(tmp_path / "out")], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    for f in ("cup.yaml", "cup.npy", "heatmap.png", "goals.yaml", "episode.png", "episode.json"):
        assert (tmp_path / "out" / f).exists(), f
    rec = json.loads(r.stdout)
    written = json.loads((tmp_path / "out" / "episode.json").read_text())
    assert {k: v for k, v in written.items() if k != "path"} == rec and len(written["path"]) >= 1
    assert np.load(tmp_path / "out" / "cup.npy").sum() == pytest.approx(1.0)
    import yaml

    goals = yaml.safe_load((tmp_path / "out" / "goals.yaml").read_text())["goals"]
    assert goals and [g["seq"] for g in goals] == list(range(len(goals)))
    assert len({(g["x"], g["y"]) for g in goals}) == 1  # one viewpoint, one pose per best segment
    assert rec["target"] == "cup" and rec["first_room"] == "kitchen"  # p(cup | kitchen) = 0.955 ranks first


def test_target_in_the_second_room_is_found_after_the_first_is_covered(hall):
    world, pri, cfg = hall
    trace = []
    rec = run_episode(world, pri, Placement("cup", 6.0, 1.5), cfg, seed=2, start=(1.0, 1.5, 0.0), trace=trace)
    assert rec["found"] and rec["first_room"] == "west" and rec["rooms_searched"] == 2
    rooms = [t["room"] for t in trace]
    assert rooms[0] == "west" and rooms[-1] == "east" and rooms == sorted(rooms, key=["west", "east"].index)
    assert trace[-1]["detected"] and not any(t["detected"] for t in trace[:-1])


def test_benchmark_command_writes_tables(tmp_path):
    pl = tmp_path / "targets.yaml"
    pl.write_text("placements:\n- {target: cup, x: 6.9, y: 0.85, support: KitchenTable_01_001}\n"
                  "- {target: remote, x: -0.6, y: -1.2, support: SofaC_01_001}\n")
    out = tmp_path / "bench"
    r = CliRunner().invoke(cli, ["benchmark", str(EXAMPLE), "--placements", str(pl), "--planner", "utility", "--planner",
                                 "random", "--seeds", "1", "--jobs", "1", "--protocol", "room", "-o", str(out),
                                 "--report", str(tmp_path / "results.md")], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(recs) == 4 and all(x["first_room"] == x["target_room"] for x in recs)
    md = (tmp_path / "results.md").read_text()
    assert "Table I" in md and "paper (paper, Table I) | 157.87 | 1.44" in md
    # the ratio row, recomputed from the episodes: mean over utility's / mean over random's
    row = next(line for line in md.splitlines() if line.startswith("| utility / random (objsearch) |"))
    got = [float(x) for x in row.strip("|").split("|")[1:]]
    for value, key in zip(got, ("time_s", "distance_m", "coverage", "viewpoints", "segments")):
        mean = lambda s: np.mean([x[key] for x in recs if x["planner"] == s])
        assert value == pytest.approx(mean("utility") / mean("random"), abs=0.006), key
    assert (out / "summary.csv").read_text().startswith("start,planner,n,found")
    assert (out / "distributions.png").exists()


def test_tune_beta_on_measurements(tmp_path):
    rng = np.random.default_rng(7)
    rows = ["beta,target,distance_m,placement"]
    for b in np.arange(0, 3.01, 0.25):
        for j in range(6):
            rows.append(f"{b},cup,{10 + 5 * j + 2 * (b - 1.2) ** 2 + rng.normal(0, 0.3):.4f},p{j}")
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n")
    r = CliRunner().invoke(cli, ["tune-beta", "--measurements", str(tmp_path / "m.csv"), "-o", str(tmp_path / "prof.yaml"),
                                 "--plot", str(tmp_path / "fit.png"), "--report", str(tmp_path / "fit.md")],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    import yaml

    prof = yaml.safe_load((tmp_path / "prof.yaml").read_text())
    assert prof["planner"]["name"] == "utility" and abs(prof["planner"]["params"]["beta"] - 1.2) < 0.1
    assert prof["meta"]["fit"]["groups"] == 6
    (tmp_path / "flat.csv").write_text("beta,target,distance_m\n0,cup,3\n1,cup,3\n2,cup,3\n3,cup,3\n")
    r = CliRunner().invoke(cli, ["tune-beta", "--measurements", str(tmp_path / "flat.csv"), "-o", str(tmp_path / "p2.yaml")])
    assert r.exit_code == 1 and "no measurable effect" in r.stderr and not (tmp_path / "p2.yaml").exists()


def test_trace_writes_a_png_per_look_and_a_gif(tmp_path):
    pl = tmp_path / "pl.yaml"
    pl.write_text("placements:\n- {target: remote, x: -0.6, y: -1.2, support: SofaC_01_001}\n")
    r = CliRunner().invoke(cli, ["simulate", str(EXAMPLE), "--placements", str(pl), "--trace", str(tmp_path / "tr")],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    rec = json.loads(r.stdout)
    (folder,) = (tmp_path / "tr").iterdir()
    assert len(list(folder.glob("step_*.png"))) == rec["segments"]
    assert (folder / "episode.gif").read_bytes()[:6] == b"GIF89a"
    from PIL import Image

    with Image.open(folder / "episode.gif") as gif:
        assert gif.size[0] >= 800  # 590 px wide made its labels illegible


def test_look_from_here_switch_looks_before_moving(hall):
    from objsearch.profile import load_profile

    world, pri, cfg = hall
    # the utility planner's look_from_here, set on a profile that does not set it
    paper = load_profile("paper")
    here = load_profile("paper", sets=["planner.look_from_here=true"])
    assert (here.planner, here.params["look_from_here"]) == ("utility", True)
    assert not paper.make_planner().look_from_here and here.make_planner().wants_here
    assert here.digest() != paper.digest()
    loop = SearchLoop(world, pri, "cup", cfg, here.make_planner(), rng=0)
    step = loop.plan(1.25, 1.25)
    assert (step.viewpoint.x, step.viewpoint.y) == (1.25, 1.25)  # the robot's own cell centre


# -- the rate selection ([beyond]: probability mass per second of robot time) -----------------


def _rate_loop(hall, masses, robot, yaw=0.0):
    """A loop confined to the hall's west room whose map holds ``masses`` {(x, y): p} and nothing else."""
    from objsearch.mapio import world_to_cell
    from objsearch.search import RobotModel

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", cfg, "rate", rng=3, room="west", robot=RobotModel(**robot))
    sp = loop.space("west")
    prob = np.zeros(sp.prob.shape)
    for (x, y), p in masses.items():
        r, c = world_to_cell(world.map.info, x, y)
        prob[r - sp.origin[0], c - sp.origin[1]] = p
    loop.s.prob["west"] = prob.ravel()
    return loop


def _sees(step, x, y, sensor):
    import math

    v, seg = step.viewpoint, step.segments[0]
    d = math.hypot(x - v.x, y - v.y)
    off = (math.atan2(y - v.y, x - v.x) - seg.yaw + math.pi) % (2 * math.pi) - math.pi
    return sensor.d_min_m <= d <= sensor.d_max_m and abs(off) <= math.radians(sensor.fov_deg) / 2


def test_rate_looks_from_where_it_stands_when_looking_is_cheap_and_drives_when_it_is_dear(hall):
    # The robot stands at the centre of cell (1.25, 1.75). P1 (mass 0.2) is 1 m straight ahead: segment 0
    # of its own cell sees it. P2 (mass 0.8) is 2.24 m away, beyond d_max = 2 m: only a viewpoint the
    # robot drives to sees it.
    cfg = hall[2]
    masses = {(2.25, 1.75): 0.2, (3.25, 0.75): 0.8}
    # a slow robot with a quick detector: here 0.2 / 2 s = 0.1 per s; any drive of >= 0.24 m at 0.02 m/s
    # costs >= 12 s, so P2 gives at most 0.8 / 14 s = 0.057 per s
    step = _rate_loop(hall, masses, {"speed_mps": 0.02, "detect_s": 2.0}).plan(1.25, 1.75, 0.0)
    assert (step.viewpoint.x, step.viewpoint.y) == (1.25, 1.75) and [s.q for s in step.segments] == [0]
    assert _sees(step, 2.25, 1.75, cfg.sensor)
    # the paper's robot (20 s a look, 0.2 m/s): here 0.2 / 20 s = 0.01 per s; P2 from any cell of the
    # room (< 3.5 m, a turn < pi) gives > 0.8 / (17.5 + 20 + 6.3) s = 0.018 per s
    step = _rate_loop(hall, masses, {"speed_mps": 0.2, "detect_s": 20.0}).plan(1.25, 1.75, 0.0)
    assert (step.viewpoint.x, step.viewpoint.y) != (1.25, 1.75) and len(step.segments) == 1
    assert _sees(step, 3.25, 0.75, cfg.sensor)


def test_rate_choice_is_the_best_of_a_direct_recount(hall):
    """A second implementation: regenerate the same candidates, sum p over each segment's cells, and
    check that the planned segment has the highest mass / seconds, from several poses and headings."""
    import math

    from objsearch.mapio import cell_to_world
    from objsearch.viewpoints import generate
    from objsearch.visibility import segment_cells, wrap_angle

    world, _, cfg = hall
    rng = np.random.default_rng(11)
    rows, cols = np.nonzero(world.searchable("west"))
    xs, ys = cell_to_world(world.map.info, rows, cols)
    masses = {(float(x), float(y)): float(rng.random() ** 4) for x, y in zip(xs, ys)}
    robot = {"speed_mps": 0.2, "turn_radps": 0.5, "detect_s": 5.0}
    for x, y, yaw in [(1.75, 1.25, 1.0), (1.25, 1.75, -2.5), (2.75, 0.75, 3.0), (0.75, 2.25, 0.2)]:
        loop = _rate_loop(hall, masses, robot)
        sp = loop.space("west")
        gen = generate(sp, rho=cfg.rho, rng=np.random.default_rng(3), first_cell=world_to_cell_int(world, x, y))
        best = (-1.0, None)
        for v in gen.viewpoints:
            for q, psi in enumerate(cfg.sensor.segment_yaws()):
                cells = segment_cells(sp.scene, sp.stencil, int(sp.scene.flat(v.row, v.col)), q, False)
                mass = float(sp.scene.prob[cells].sum())
                t = math.hypot(v.x - x, v.y - y) / 0.2 + abs(float(wrap_angle(psi - yaw))) / 0.5 + 5.0
                if mass > 0 and mass / t > best[0] + 1e-12:
                    best = (mass / t, (v.row, v.col, q))
        step = loop.plan(x, y, yaw)
        assert (step.viewpoint.row, step.viewpoint.col, step.segments[0].q) == best[1], (x, y, yaw)


def world_to_cell_int(world, x, y):
    from objsearch.mapio import world_to_cell

    r, c = world_to_cell(world.map.info, x, y)
    return int(r), int(c)


def test_rate_counts_a_viewpoint_once_per_stop_and_resumes(hall):
    world, pri, cfg = hall
    looks, loop = never_firing(world, pri, cfg, (1.0, 1.5, 0.0), 4, planner="rate")
    stops = [k for k in range(len(looks)) if k == 0 or looks[k][:3] != looks[k - 1][:3]]
    assert not loop.found and loop.coverage("west") > 0.85 and loop.coverage("east") > 0.85
    assert loop.s.viewpoints == len(stops) < len(looks)  # several looks from one stop count once
    assert never_firing(world, pri, cfg, (1.0, 1.5, 0.0), 4, split_after=4, planner="rate")[0] == looks


def test_selection_is_validated(tmp_path):
    from objsearch.errors import InputError
    from objsearch.profile import load_profile

    (tmp_path / "p.yaml").write_text("planner: {name: fastest}\n")
    with pytest.raises(InputError, match=r"planner: unknown 'fastest' \(known: utility, greedy, shubina, nearest, random, "
                                         r"rate, lookahead, oracle, uniform\)"):
        load_profile(tmp_path / "p.yaml")
    # a profile of objsearch before 0.2 (one search section) is read, and checked, too
    (tmp_path / "o.yaml").write_text("search: {selection: fastest}\n")
    with pytest.raises(InputError, match="o.yaml: search.selection: expected utility, rate or ahead"):
        load_profile(tmp_path / "o.yaml")
    for name, doc, key in (("q.yaml", "planner: {name: rate, params: {rooms: all}}\n", "planner.params"),
                           ("s.yaml", "search: {selection: rate, rooms: all}\n", "search"),
                           ("u.yaml", "search: {selection: utility, rooms: all}\n", "search")):
        (tmp_path / name).write_text(doc)
        with pytest.raises(InputError, match=f"{name}: {key}: rooms: expected one of in_order, joint, got 'all'"):
            load_profile(tmp_path / name)
    (tmp_path / "r.yaml").write_text("robot: {speed_mps: 0}\n")
    with pytest.raises(InputError, match=r"r.yaml: robot.speed_mps: expected a number in \(0, 10\], got 0"):
        load_profile(tmp_path / "r.yaml")
    r = CliRunner().invoke(cli, ["simulate", str(EXAMPLE), "--placements", str(EXAMPLE.parent / "targets.yaml"),
                                 "--set", "robot.detect_s=-1"])
    assert r.exit_code == 1 and r.stdout == ""
    assert "robot.detect_s: expected a number in [0, 3600], got -1" in r.stderr


def test_simulate_paper_protocol_with_rate(tmp_path):
    recs = _simulate(tmp_path, "{target: remote, x: 1.7, y: -1.5, support: CoffeeTable_01_001}", "--protocol", "room",
                     "--planner", "rate", "--seeds", "2")
    assert [x["planner"] for x in recs] == ["rate"] * 2
    assert all(x["first_room"] == x["target_room"] == "living_room" and x["rooms_searched"] == 1 for x in recs)


def test_paper_comparison_ratios_by_hand():
    from objsearch.benchmark import paper_comparison

    def rec(planner, d, segs):
        return {"start": "entrance", "planner": planner, "time_s": 10.0 * segs, "distance_m": d, "coverage": 0.5,
                "viewpoints": 2.0, "segments": segs}

    records = [rec("rate", 1.0, 2), rec("rate", 3.0, 4), rec("random", 8.0, 9), rec("random", 8.0, 9)]
    rows = {line.split(" | ")[0].strip("| "): line for line in paper_comparison(records).splitlines()}
    # rate: distance (1 + 3) / 2 = 2 m, segments 3; random: 8 m, 9 segments
    assert rows["rate / random (objsearch)"] == "| rate / random (objsearch) | 0.33 | 0.25 | 1.00 | 1.00 | 0.33 |"
    # the paper's ratios: 157.87 / 395.31, 1.44 / 4.41, 0.19 / 0.28, 1.42 / 2.16, 1.75 / 9.09
    assert rows["paper / random (paper, Tables I / III)"].endswith("| 0.40 | 0.33 | 0.68 | 0.66 | 0.19 |")
    assert "rate (objsearch, this house)" in rows and "random (paper, Table III)" in rows


def test_joint_rooms_start_where_the_robot_is_when_driving_is_dear(hall):
    # p(cup | kitchen) = 10/12, p(cup | bedroom) = 2/12 (alpha = 1): room shares 0.83 (west) and 0.17 (east).
    # The robot stands in the east room, >= 2.5 m from any west viewpoint.
    from objsearch.search import RobotModel

    world, pri, cfg = hall
    joint = make_planner("rate", {"rooms": "joint"})
    # 0.02 m/s and 2 s a look: an east look from here earns 0.17 f / 2 s; a west one at most
    # 0.83 f' / (2.5 / 0.02 + 2) s, for segments showing fractions f, f' of similar rooms
    slow = SearchLoop(world, pri, "cup", cfg, joint, rng=0, robot=RobotModel(speed_mps=0.02, detect_s=2.0))
    assert slow.room == "west"  # eq. (1)'s first room, until the first plan
    assert slow.plan(6.25, 1.25, 0.0).room == "east"
    # the paper's robot: 0.17 f / 20 s here against 0.83 f' / (17.5 + 20) s across the wall: go west
    dear = SearchLoop(world, pri, "cup", cfg, make_planner("rate", {"rooms": "joint"}), rng=0, robot=RobotModel())
    assert dear.plan(6.25, 1.25, 0.0).room == "west"
    in_order = SearchLoop(world, pri, "cup", cfg, "rate", rng=0, robot=RobotModel(speed_mps=0.02, detect_s=2.0))
    assert in_order.plan(6.25, 1.25, 0.0).room == "west"  # eq. (1) first, wherever the robot is


def test_joint_rooms_never_firing_covers_every_room_and_resumes(hall):
    world, pri, cfg = hall
    joint = {"planner": "rate", "params": {"rooms": "joint"}}
    looks, loop = never_firing(world, pri, cfg, (1.25, 1.25, 0.0), 2, **joint)
    assert loop.joint
    assert not loop.found and loop.room is None
    assert loop.coverage("west") > 0.85 and loop.coverage("east") > 0.85
    assert sorted(loop.s.rooms_searched) == ["east", "west"] and sorted(loop.rooms_done()) == ["east", "west"]
    assert never_firing(world, pri, cfg, (1.25, 1.25, 0.0), 2, split_after=5, **joint)[0] == looks
    # mid-search, a room the robot merely left is not done: after the first look neither room is
    early = SearchLoop(world, pri, "cup", cfg, make_planner("rate", {"rooms": "joint"}), rng=2)
    step = early.plan(1.25, 1.25, 0.0)
    early.looked(step, step.segments[0], False)
    assert early.plan(step.viewpoint.x, step.viewpoint.y, 0.0) is not None and early.rooms_done() == []


def test_ratio_intervals_by_hand():
    from objsearch.benchmark import ratio_intervals

    def rec(planner, target, seed, d, segs):
        return {"start": "entrance", "planner": planner, "target": target, "x": 0.0, "y": 0.0, "seed": seed,
                "time_s": 10.0 * segs, "distance_m": d, "segments": segs}

    # every pair has half random's distance and a quarter of its segments: the interval is a point
    records = [rec("random", t, k, 2.0 + k, 4.0 * (1 + k)) for t in ("cup", "bowl") for k in range(3)]
    records += [rec("rate", t, k, (2.0 + k) / 2, 1.0 + k) for t in ("cup", "bowl") for k in range(3)]
    rows = ratio_intervals(records).splitlines()
    assert rows[2] == "| rate / random | 6 | 0.25 [0.25, 0.25] | 0.50 [0.50, 0.50] | 0.25 [0.25, 0.25] |"
    # one pair far off: rate's distances sum to 1 + 1.5 + 2 + 1 + 1.5 + 40 = 47 against random's 18,
    # ratio 2.61; a third of the resamples (5/6)^6 leave that pair out and give exactly 0.5
    records[-1]["distance_m"] = 40.0
    cell = ratio_intervals(records).splitlines()[2].split(" | ")[3]
    mean, lo, hi = (float(v) for v in cell.replace("[", "").replace("]", "").replace(",", "").split())
    assert mean == 2.61 and lo == 0.5 and hi > mean


def test_tune_beta_refuses_the_rate_selection(tmp_path):
    r = CliRunner().invoke(cli, ["tune-beta", str(EXAMPLE), "--planner", "rate", "-o", str(tmp_path / "p.yaml")])
    assert r.exit_code == 1 and "has no beta to tune" in r.stderr and not (tmp_path / "p.yaml").exists()


def test_a_state_whose_maps_do_not_fit_the_rooms_windows_is_refused(hall):
    import json

    from objsearch.errors import InputError

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", cfg, rng=0)
    loop.plan(*world.room(loop.room).entrance)
    saved = json.loads(json.dumps(loop.state()))
    room = next(iter(saved["prob"]))
    saved["prob"][room] = saved["prob"][room] + [0.0]  # e.g. a whole-map array from an older version
    with pytest.raises(InputError, match=f"prob.{room}"):
        SearchLoop(world, pri, "cup", cfg, rng=0).restore(saved)


def test_distribution_groups_plot_found_episodes_and_count_misses(tmp_path):
    from objsearch.benchmark import distribution_groups, plot_distributions

    recs = [{"start": "entrance", "planner": "utility", "found": True, "distance_m": 1.0, "time_s": 30.0},
            {"start": "entrance", "planner": "utility", "found": False, "distance_m": 40.0, "time_s": 900.0},
            {"start": "entrance", "planner": "random", "found": False, "distance_m": 9.0, "time_s": 99.0},
            {"start": "entrance", "planner": "utility", "found": True, "distance_m": 3.0, "time_s": 50.0}]
    groups = distribution_groups(recs)
    assert [(n, [r["distance_m"] for r in f], m) for n, f, m in groups] == [
        ("utility\nentrance", [1.0, 3.0], 1), ("random\nentrance", [], 1)]
    plot_distributions(recs, tmp_path / "d.png")  # a planner that never found draws an empty box
    assert (tmp_path / "d.png").stat().st_size > 0


# ---------------------------------------------------------------------------------------------
# stop: budget, the second pass


def test_the_second_pass_goes_to_the_room_with_most_weighted_mass_and_forgets_coverage(hall):
    from dataclasses import replace

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", replace(cfg, stop="budget"), "utility", rng=0)
    assert loop.s.room_order == ["west", "east"]  # eq. (1): kitchen 9 of 10, bedroom 1 of 10
    step = loop.plan(1.0, 1.5, 0.0)
    loop.looked(step, step.segments[0], False)
    loop.space("east")
    assert loop.coverage("west") > 0
    w_west, w_east = loop.room_weight("west"), loop.room_weight("east")
    assert w_west > 4 * w_east > 0
    # west keeps half its mass (0.5 of 1), east all of it (1): weighted, west 0.5 w_west > east w_east, but
    # unweighted east would come first, and so it would least-mass-first
    loop.s.prob["west"] = loop.s.prob["west"] * (0.5 / loop.s.prob["west"].sum())
    loop.s.room_index, loop.s.closed = 2, ["west"]
    assert loop._next_pass()
    assert loop.s.room_order == ["west", "east"] and loop.s.room_index == 0 and loop.s.passes == 2
    assert loop.coverage("west") == 0.0 and loop.s.closed == [] and loop.s.last_stop is None
    # now east holds more weighted mass: it comes first in the third pass
    loop.s.looks += 1
    loop.s.prob["west"] = loop.s.prob["west"] * (0.1 * w_east / w_west / loop.s.prob["west"].sum())
    assert loop._next_pass()
    assert loop.s.room_order == ["east", "west"] and loop.s.passes == 3
    # a pass without a look ends the search
    assert not loop._next_pass()


def test_no_plan_once_the_robot_time_reaches_the_budget_exactly(hall):
    from dataclasses import replace

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", replace(cfg, max_time_s=30.0), "utility", rng=0)
    assert loop.plan(1.0, 1.5, 0.0, elapsed_s=29.999) is not None
    assert loop.plan(1.0, 1.5, 0.0, elapsed_s=30.0) is None


POCKET = "\n".join(["#" * 41] + ["#" + "." * 20 + "#" + "." * 7 + "#" + "." * 10 + "#"] * 15 + ["#" * 41])


def test_viewpoints_stand_only_where_the_robot_can_drive(tmp_path):
    # 0.1 m cells: the kitchen's floor (columns 1-28) is cut by a wall at column 21 with no door, so
    # its right part (x 2.2-2.9 m) is a pocket the robot never reaches; the bedroom (x 3.0-4.0 m)
    # has no door at all. Before, a viewpoint in either was a goal the simulator "reached" by a
    # straight line through the wall.
    m = write_ascii_map(tmp_path, POCKET, resolution=0.1)
    rooms = [{"id": "kitchen", "type": "kitchen", "polygon": box(0.1, 0.1, 2.9, 1.6)},
             {"id": "bedroom", "type": "bedroom", "polygon": box(3.0, 0.1, 4.0, 1.6)}]
    world = load_world(write_world(tmp_path, m, rooms, home={"x": 1.0, "y": 0.85, "yaw": 0.0}), check=False)
    reach = world.reachable(0.18)
    # the part home is in: free columns 1-20 less the cells whose centre is within 0.18 m of a wall
    # cell's centre (one cell, 0.1 m, on each side): columns 2-19, rows 2-14
    rows, cols = np.nonzero(reach)
    assert (cols.min(), cols.max(), rows.min(), rows.max()) == (2, 19, 2, 14) and reach.sum() == 18 * 13
    assert world.reachable(0.18, start=(3.5, 0.8)).sum() == 8 * 13  # from inside the bedroom: its own part
    pri = load_priors(write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 1, ("cup", "bedroom"): 9},
                                   room_givens={"kitchen": 10, "bedroom": 10}, obj_pairs={}, obj_givens={},
                                   classes_room={"cup"}, classes_obj={"cup"}))
    cfg = SearchConfig(sensor=SensorModel(0.6, 2.0, 58.0, 8), robot_radius_m=0.18, rho=0.85)
    looks, loop = never_firing(world, pri, cfg, (1.0, 0.85, 0.0), 3)
    assert loop.s.room_order == ["kitchen"]  # the likelier bedroom cannot be reached
    assert looks and all(reach[r, c] for _, r, c, _ in looks)
