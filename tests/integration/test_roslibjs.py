"""roslibjs (npm `roslib`, the 1.x and the 2.x line) in node, as a second independent client of
sim-robot: /map, /amcl_pose twice, the move_base action, rosapi and an unknown service, and
unsubscribing one of two subscriptions. .ci/run installs both lines (`npm ci` in tests/roslibjs/*)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from objsearch import rosmsg

from .test_robot import sim  # noqa: F401  (the fixture)

JS = Path(__file__).resolve().parent.parent / "roslibjs"


def line(version):
    d = JS / version
    if shutil.which("node") is None:
        return pytest.param(d, marks=pytest.mark.skip(reason="needs node (Node.js) for roslibjs"))
    if not (d / "node_modules" / "roslib").exists():
        return pytest.param(d, marks=pytest.mark.skip(reason=f"roslib not installed: run `npm ci` in {d}"))
    return d


@pytest.mark.parametrize("pkg", [line("v1"), line("v2")], ids=["roslib-1.x", "roslib-2.x"])
def test_roslibjs_client_against_sim_robot(sim, pkg):  # noqa: F811
    s = sim()
    r = subprocess.run(["node", str(JS / "client.mjs"), str(pkg), s.url, "5.2", "-3.5"], capture_output=True, text=True,
                       timeout=90)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    want = json.loads((pkg / "package.json").read_text())["dependencies"]["roslib"]
    assert out["version"] == want
    # the latched map, as map_server serves it: the example map's 500 x 500 cells of 0.05 m
    assert out["map"] == {"width": 500, "height": 500, "resolution": 0.05, "cells": 250000}
    assert out["topic_type"] == "geometry_msgs/PoseWithCovarianceStamped"
    assert out["missing_service"] == "Service /no/such/service does not exist"  # rosbridge's words
    # actionlib's states as roslibjs's Goal saw them, and the robot where the goal put it
    assert out["statuses"][-1] == rosmsg.SUCCEEDED and rosmsg.ACTIVE in out["statuses"]
    assert out["final_status"] == rosmsg.SUCCEEDED
    assert out["last"]["x"] == pytest.approx(5.2) and out["last"]["y"] == pytest.approx(-3.5)
    # one of two subscriptions dropped: it got nothing more, the other went on
    assert out["poses_a"] == out["poses_a_at_unsubscribe"]
    assert out["poses_b"] > out["poses_b_at_unsubscribe"]


@pytest.mark.parametrize("mode", ["blocking", "threaded"])
def test_roslibjs_2_drives_nav2_on_sim_robot_ros2(sim, mode):  # noqa: F811
    """roslibjs 2.x's ROSLIB.Action against sim-robot --ros 2: a goal to its end, then a goal canceled at
    its first feedback on the same connection. With rosbridge 2.1.0's default (blocking) goal mode the
    cancel waits behind the running goal, which therefore ends SUCCEEDED; threaded, it is CANCELED."""
    pkg = line("v2")
    if not isinstance(pkg, Path):
        pytest.skip(pkg.marks[0].kwargs["reason"])
    s = sim("--ros", "2", "--goal-mode", mode)
    r = subprocess.run(["node", str(JS / "client2.mjs"), str(pkg), s.url, "5.2", "-3.5", "7.525", "1.525"],
                       capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["version"] == json.loads((pkg / "package.json").read_text())["dependencies"]["roslib"]
    # ROS 2's spelling: type names with /msg/, builtin_interfaces stamps
    assert out["map"] == {"width": 500, "height": 500, "resolution": 0.05, "stamp": ["nanosec", "sec"]}
    assert out["topic_type"] == "geometry_msgs/msg/PoseWithCovarianceStamped"
    assert out["result"]["ok"] is True and out["result"]["values"] == {"error_code": 0, "error_msg": ""}
    assert out["feedback"] >= 1 and out["distance"] >= 0
    assert out["at_goal"]["x"] == pytest.approx(5.2) and out["at_goal"]["y"] == pytest.approx(-3.5)
    if mode == "threaded":
        assert out["second"] == {"ok": False, "err": 'GoalError: Action was canceled: {"error_code":0,"error_msg":"canceled"}'}
    else:
        assert out["second"]["ok"] is True
    assert [e["id"].startswith("send_action_goal:/navigate_to_pose:") for e in s.events() if e["event"] == "cancel"] == [True]
