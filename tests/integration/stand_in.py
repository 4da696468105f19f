"""What the real-stack tests (test_ros1.py, test_ros2.py) share: the stand-in robot's start and
target in the example house, reading serve-robot's events, and the check that a found search's
goals reached the robot as planned."""

from __future__ import annotations

import sys

from ..conftest import EXAMPLE

CLI = [sys.executable, "-m", "objsearch_cli.main"]
HOME = ("6.0", "-4.9", "1.5708")  # the example world's home pose
CUP = ("6.9", "0.85")  # placement 0 of examples/small_house/targets.yaml


def robot_args(*extra):
    """The stand-in robot's arguments: the example map, at home, the cup at placement 0."""
    return ["--map", str(EXAMPLE.parent / "map.yaml"), "--x", HOME[0], "--y", HOME[1], "--yaw", HOME[2],
            "--target-x", CUP[0], "--target-y", CUP[1], *extra]


def kinds(events):
    return [e["event"] for e in events]


def no_traceback(err):
    assert "Traceback" not in err, err


def assert_found_through_planned_goals(robot_events, ev):
    """serve-robot found the cup (within 3 m of it), and every goal it sent reached the robot's
    navigation server, in the map frame, at the planned pose."""
    k = kinds(ev)
    assert k[-2:] == ["detected", "found"] and "goal_sent" in k
    goals = [e for e in robot_events if e["event"] == "goal"]
    sent = [e for e in ev if e["event"] == "goal_sent"]
    assert len(goals) == len(sent)
    for g, s in zip(goals, sent):
        assert g["frame"] == "map" and abs(g["x"] - s["x"]) < 1e-9 and abs(g["y"] - s["y"]) < 1e-9
    found = ev[-1]
    assert ((found["x"] - float(CUP[0])) ** 2 + (found["y"] - float(CUP[1])) ** 2) ** 0.5 <= 3.0
