"""The search loop and the simulator on tiny worlds."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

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
    assert 0 < rec["spl"] <= 1 and rec["first_room"] == "west"


def test_resume_gives_the_same_result(hall):
    world, pri, cfg = hall

    def run(split_after=None):
        loop = SearchLoop(world, pri, "cup", cfg, rng=5)
        x, y, looks = 1.0, 1.5, []
        while (step := loop.plan(x, y)) is not None:
            for seg in step.segments:
                loop.looked(step, seg, False)
                looks.append((step.viewpoint.row, step.viewpoint.col, seg.q))
            x, y = step.viewpoint.x, step.viewpoint.y
            if split_after is not None and len(looks) >= split_after:
                saved = json.loads(json.dumps(loop.state()))
                loop = SearchLoop(world, pri, "cup", cfg, rng=999)
                loop.restore(saved)
                split_after = None
        return looks

    assert run() == run(split_after=3)


def test_simulate_command_records(tmp_path):
    pl = tmp_path / "pl.yaml"
    pl.write_text("placements:\n- {target: cup, x: 6.9, y: 0.85, support: KitchenTable_01_001}\n")
    r = CliRunner().invoke(cli, ["simulate", str(EXAMPLE), "--placements", str(pl), "--strategy", "paper",
                                 "--strategy", "random", "--seeds", "1"], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    recs = [json.loads(line) for line in r.stdout.splitlines()]
    assert [x["strategy"] for x in recs] == ["paper", "random"]
    for rec in recs:
        assert {"target", "x", "y", "strategy", "seed", "found", "distance_m", "time_s", "coverage", "viewpoints",
                "segments", "rooms_searched", "spl"} <= set(rec)
        assert rec["time_s"] >= rec["distance_m"] / 0.2


def test_search_main_command(tmp_path):
    r = CliRunner().invoke(cli, ["search", str(EXAMPLE), "--target", "cup", "-o", str(tmp_path / "out")], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    for f in ("cup.yaml", "cup.npy", "heatmap.png", "goals.yaml", "episode.png", "episode.json"):
        assert (tmp_path / "out" / f).exists(), f
    rec = json.loads(r.stdout)
    assert rec["target"] == "cup" and rec["first_room"] == "dining_room"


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
    r = CliRunner().invoke(cli, ["benchmark", str(EXAMPLE), "--placements", str(pl), "--strategy", "paper", "--strategy",
                                 "random", "--seeds", "1", "--jobs", "1", "--protocol", "room", "-o", str(out),
                                 "--report", str(tmp_path / "results.md")], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(recs) == 4 and all(x["first_room"] == x["target_room"] for x in recs)
    md = (tmp_path / "results.md").read_text()
    assert "Table I" in md and "paper (paper, Table I) | 157.87 | 1.44" in md
    assert (out / "summary.csv").read_text().startswith("start,strategy,n,found")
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
    assert abs(prof["search"]["beta"] - 1.2) < 0.1 and prof["meta"]["fit"]["groups"] == 6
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


def test_look_from_here_switch_looks_before_moving(hall):
    from objsearch.benchmark import parse_strategy

    world, pri, cfg = hall
    base, here = parse_strategy("paper+here", cfg)
    assert base == "paper" and here.look_from_here and not cfg.look_from_here
    loop = SearchLoop(world, pri, "cup", here, rng=0)
    step = loop.plan(1.25, 1.25)
    assert (step.viewpoint.x, step.viewpoint.y) == (1.25, 1.25)  # the robot's own cell centre
