"""objsearch/episode.py: one driver for the simulator, the robot and the dry run."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from objsearch.episode import NavResult, Sighting, run
from objsearch.search import SearchLoop

from .conftest import EXAMPLE, robot_priors
from .test_search import hall  # noqa: F401  (the fixture)


class FakeBody:
    """A body on a script: every goal reached (or ``refuse`` those with these (x, y)), a clock that
    advances ``drive_s`` per goal and ``look_s`` per look, a detection at look number ``hit``."""

    def __init__(self, pose, hit=None, refuse=(), drive_s=10.0, look_s=5.0):
        self.x, self.y, self.yaw = pose
        self.hit, self.refuse, self.drive_s, self.look_s = hit, set(refuse), drive_s, look_s
        self.t, self.looks, self.goals = 0.0, 0, []

    def pose(self):
        return self.x, self.y, self.yaw

    def go_to(self, x, y, yaw):
        self.goals.append((x, y, yaw))
        if (x, y) in self.refuse:
            return NavResult.ABORTED
        self.t += self.drive_s
        self.x, self.y, self.yaw = x, y, yaw
        return NavResult.SUCCEEDED

    def look(self):
        self.t += self.look_s
        self.looks += 1
        return Sighting(self.looks == self.hit, 1 if self.looks == self.hit else 0, ("cup", 0.9))

    def cancel(self):
        pass

    def clock(self):
        return self.t


def test_found_at_the_third_look_stops_there_with_its_pose(hall):
    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", cfg, "utility", rng=0)
    body = FakeBody((1.0, 1.5, 0.0), hit=3)
    events = []
    out = run(loop, body, lambda kind, **f: events.append((kind, f)))
    assert out.found and body.looks == 3 and loop.s.looks == 3
    kinds = [k for k, _ in events]
    assert kinds[-2:] == ["detected", "found"] and kinds.count("looked") == 3
    assert out.found_at == {"x": body.x, "y": body.y, "yaw": round(body.yaw, 6)}
    assert out.goals == body.goals


def test_an_unreachable_goal_blocks_its_viewpoint_and_is_never_sent_again(hall):
    world, pri, cfg = hall
    first = SearchLoop(world, pri, "cup", cfg, "utility", rng=0).plan(1.0, 1.5, 0.0).viewpoint
    loop = SearchLoop(world, pri, "cup", cfg, "utility", rng=0)
    body = FakeBody((1.0, 1.5, 0.0), refuse=[(first.x, first.y)])
    events = []
    run(loop, body, lambda kind, **f: events.append((kind, f)))
    sent = [(x, y) for x, y, _ in body.goals]
    assert sent.count((first.x, first.y)) == 1  # refused once, then blocked
    assert ("unreachable", {"viewpoint": first.id, "x": first.x, "y": first.y, "result": "aborted"}) in events
    assert loop.s.blocked == [[first.x, first.y]]


def test_the_budget_ends_a_search_between_two_segments_of_one_viewpoint(hall):
    """max_time_s = 12 s: the first goal (10 s) is reached and looked at (5 s, 15 s in all); the
    budget is then spent, so no second segment of the viewpoint is driven to or looked at."""
    from dataclasses import replace

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", replace(cfg, max_time_s=12.0), "utility", rng=0)
    step = SearchLoop(world, pri, "cup", cfg, "utility", rng=0).plan(1.0, 1.5, 0.0)
    assert len(step.segments) >= 2  # the case the budget must cut
    body = FakeBody((1.0, 1.5, 0.0))
    out = run(loop, body)
    assert not out.found and body.looks == 1 and len(body.goals) == 1


def test_max_looks_ends_the_search_inside_a_viewpoint(hall):
    from dataclasses import replace

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", replace(cfg, max_looks=1), "utility", rng=0)
    body = FakeBody((1.0, 1.5, 0.0))
    run(loop, body)
    assert body.looks == 1 and loop.s.looks == 1


def test_a_viewpoint_outside_free_space_is_skipped_and_blocked(hall, monkeypatch):
    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", cfg, "utility", rng=0)
    step = SearchLoop(world, pri, "cup", cfg, "utility", rng=0).plan(1.0, 1.5, 0.0)
    standable = world.standable().copy()
    standable[step.viewpoint.row, step.viewpoint.col] = False
    monkeypatch.setattr(world, "standable", lambda *a: standable)
    events = []
    body = FakeBody((1.0, 1.5, 0.0))
    run(loop, body, lambda kind, **f: events.append(kind), max_steps=2)
    assert events[:2] == ["planned", "skipped"]
    assert (step.viewpoint.x, step.viewpoint.y) not in [(x, y) for x, y, _ in body.goals]


def test_the_simulator_and_serve_robot_on_sim_robot_send_the_same_goals(tmp_path):
    """Issue #23: for the same placement, seed and settings, ``simulate``'s driver and serve-robot
    driving sim-robot over rosbridge send the same goals in the same order and end alike."""
    pytest.importorskip("roslibpy")
    pytest.importorskip("websockets")
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.simulation import load_placements, run_episode
    from objsearch.world import load_world

    placements = EXAMPLE.parent / "targets.yaml"
    start = (5.2, -3.5, 0.0)
    prof = load_profile("paper", ["robot.p_detect=1.0"])
    trace = []
    rec = run_episode(load_world(EXAMPLE), load_priors(robot_priors()), load_placements(placements)[0], prof.config,
                      prof.make_planner(), seed=0, start=start, robot=prof.robot, trace=trace)
    sim_goals = [(t["x"], t["y"], t["yaw"]) for t in trace]

    cli = [sys.executable, "-m", "objsearch_cli.main"]
    sim = subprocess.Popen(cli + ["sim-robot", str(EXAMPLE), "--placements", str(placements), "--index", "0", "--port", "0",
                                  "--time-scale", "40", "--p-detect", "1", "--start", "5.2,-3.5,0"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = sim.stdout.readline()
        assert line, sim.stderr.read()
        url = json.loads(line)["url"]
        r = subprocess.run(cli + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", url, "--look-s", "0.6",
                                  "--profile", "paper", "--set", "robot.p_detect=1.0", "--priors", str(robot_priors())],
                           capture_output=True, text=True, timeout=120)
    finally:
        sim.terminate()
        sim.communicate(timeout=10)
    events = [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")]
    robot_goals, at = [], None
    for e in events:
        if e["event"] == "planned":
            at = (e["x"], e["y"])
        elif e["event"] == "reached":
            robot_goals.append((at[0], at[1], e["yaw"]))
    assert len(robot_goals) == len(sim_goals) >= 1
    for (ax, ay, ayaw), (bx, by, byaw) in zip(robot_goals, sim_goals):
        assert math.isclose(ax, bx, abs_tol=1e-6) and math.isclose(ay, by, abs_tol=1e-6)
        assert abs(math.remainder(ayaw - byaw, 2 * math.pi)) < 1e-6
    assert rec["found"] is True and r.returncode == 0 and events[-1]["event"] == "found"


@pytest.mark.parametrize("budget", [8.0, 10.0])
def test_no_look_begins_once_the_drive_has_spent_the_budget(hall, budget):
    """Driving costs 10 s: with max_time_s = 8 s or exactly 10 s the first goal is reached with the
    budget spent, so nothing is looked at, no second goal is sent and no second plan made."""
    from dataclasses import replace

    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", replace(cfg, max_time_s=budget), "utility", rng=0)
    body = FakeBody((1.0, 1.5, 0.0))
    events = []
    out = run(loop, body, lambda kind, **f: events.append(kind), max_steps=5)
    assert not out.found and body.looks == 0 and len(body.goals) == 1
    assert events.count("planned") == 1 and "looked" not in events


def test_found_on_a_later_segment_of_the_first_viewpoint_says_that_segment(hall):
    world, pri, cfg = hall
    step = SearchLoop(world, pri, "cup", cfg, "utility", rng=0).plan(1.0, 1.5, 0.0)
    assert len(step.segments) >= 2 and step.segments[0].yaw != step.segments[1].yaw
    loop = SearchLoop(world, pri, "cup", cfg, "utility", rng=0)
    body = FakeBody((1.0, 1.5, 0.0), hit=2)
    out = run(loop, body)
    v, seg = step.viewpoint, step.segments[1]
    assert out.found_at == {"x": v.x, "y": v.y, "yaw": round(seg.yaw, 6)}
    assert body.goals == [(v.x, v.y, step.segments[0].yaw), (v.x, v.y, seg.yaw)] == out.goals
