"""A real ROS 2 jazzy stack: PyPI's ros-jazzy-* wheels (rclpy, rmw_fastrtps_cpp), rosbridge_suite
2.1.0 (rosbridge_websocket + rosapi) from the vendored sources, the interface packages built from
them (tests/ros2/setup_ros2.sh builds it all; .ci/run does), and the project's rclpy stand-in robot
(tests/ros2/standin_robot.py: NavigateToPose, /tf, /amcl_pose, /map, detections), all on 127.0.0.1
and in a DDS domain of the test's own.

First the stack itself, with plain roslibpy 2.x and the raw protocol (so that it is proven apart
from objsearch's client); then serve-robot --ros 2 against it. Skipped, with the reason, where the
stack is not built.
"""

from __future__ import annotations

import ipaddress
import json
import subprocess
import sys
import time

import pytest

from ..ros2 import stack as ros2

pytestmark = pytest.mark.skipif(ros2.missing() is not None, reason=str(ros2.missing()))
pytest.importorskip("roslibpy")

GOAL = ros2.HERE / "roslibpy_goal.py"
BOTH_MODES = pytest.mark.parametrize("new_thread", [False, True], ids=["goals-blocking", "goals-in-threads"])
# GoalStatus codes (action_msgs/msg/GoalStatus)
SUCCEEDED, CANCELED, ABORTED = 4, 5, 6


@pytest.fixture
def stack(tmp_path):
    s = ros2.Stack(tmp_path)
    yield s
    s.close()


def raw_goal(url, x, y, *args, timeout=90):
    r = subprocess.run([sys.executable, str(GOAL), url, str(x), str(y), *map(str, args)], capture_output=True,
                       text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def robot_logged(stack, pred, timeout=30.0):
    """The robot's log once a record matches ``pred`` (or as it is at the timeout)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = stack.robot_events()
        if any(pred(r) for r in rec):
            return rec
        time.sleep(0.1)
    return stack.robot_events()


# -- the stack itself ----------------------------------------------------------------------------


def test_dds_stays_on_the_loopback(stack):
    """Every UDP socket the stack's processes hold is bound to 127.0.0.1 (or is the discovery
    multicast group's receive socket), and that group is joined on lo only: no DDS packet of a
    test leaves the machine, and no robot on the network joins the tests' graph."""
    stack.up(["--x", "1", "--y", "1"])
    raw_goal(stack.url, 1.5, 1.0)  # a goal's traffic too: the action's topics and services
    seen = {}
    for name, pid in stack.pids().items():
        socks = ros2.udp_sockets(pid)
        seen[name] = socks
        for fam, ip, port in socks:
            addr = ipaddress.ip_address(ip)
            assert addr.is_loopback or addr.is_multicast, f"{name} (pid {pid}) has a {fam} socket on {ip}:{port}"
    assert all(seen[n] for n in ("robot", "rosapi", "rosbridge")), seen  # DDS did open its sockets
    multicast = {ip for socks in seen.values() for _, ip, _ in socks if ipaddress.ip_address(ip).is_multicast}
    groups = ros2.igmp_groups()
    for dev, joined in groups.items():
        if dev != "lo":
            assert not multicast & set(joined), f"{dev} joined {multicast & set(joined)}: {groups}"


@BOTH_MODES
def test_raw_roslibpy_goal_succeeds(stack, new_thread):
    stack.up(["--x", "1", "--y", "1"], new_thread_goals=new_thread)
    out = raw_goal(stack.url, 3.0, 1.0)
    assert out["outcome"] == "result" and out["status"] == SUCCEEDED, out
    assert out["feedback"] >= 1  # 2 m at 2 m/s, feedback at 20 Hz
    goals = [r for r in stack.robot_events() if r["event"] == "goal"]
    assert len(goals) == 1 and goals[0]["frame"] == "map"
    assert abs(goals[0]["x"] - 3.0) < 1e-9 and abs(goals[0]["y"] - 1.0) < 1e-9


@BOTH_MODES
def test_raw_roslibpy_goal_aborted_carries_nav2s_error(stack, new_thread):
    stack.up(["--abort", "1", "--abort-code", "9001", "--abort-msg", "no path (test)"], new_thread_goals=new_thread)
    out = raw_goal(stack.url, 3.0, 1.0)
    assert out["status"] == ABORTED, out
    values = out["values"]
    assert values.get("error_code") == 9001 and values.get("error_msg") == "no path (test)", out


def test_raw_cancel_in_threaded_mode_is_canceled(stack):
    """send_action_goals_in_new_thread:=true: a cancel reaches the robot while the goal runs."""
    stack.up(["--speed", "0.5"], new_thread_goals=True)
    t0 = time.monotonic()
    out = raw_goal(stack.url, 5.0, 0.0, "--cancel-after", "1.0")  # 10 s of driving, canceled after 1
    assert out["status"] == CANCELED, out
    assert time.monotonic() - t0 < 8.0
    rec = stack.robot_events()
    assert [r["event"] for r in rec][-3:] == ["executing", "cancel", "result"] and rec[-1]["status"] == "canceled"


def test_raw_cancel_in_blocking_mode_waits_for_the_goal(stack):
    """2.1.0's default (send_action_goals_in_new_thread:=false): the goal blocks its connection, so
    a cancel sent on it reaches the robot only after the goal ended (here: succeeded)."""
    stack.up(["--speed", "1.0"], new_thread_goals=False)
    out = raw_goal(stack.url, 3.0, 0.0, "--cancel-after", "0.8")  # 3 s of driving
    assert out["status"] == SUCCEEDED, out
    assert [r["event"] for r in stack.robot_events()][-2:] == ["executing", "result"]


def test_raw_rejected_goal_gets_no_answer(stack):
    """A goal the server rejects: rosbridge 2.1.0 answers nothing (no action_result), which a client
    must time out on."""
    stack.up(["--reject", "1"], new_thread_goals=True)
    out = raw_goal(stack.url, 3.0, 0.0, "--timeout", "4")
    assert out["outcome"] == "timeout", out
    assert [r["status"] for r in stack.robot_events() if r["event"] == "result"] == ["rejected"]


def test_rosapi_names_the_detection_types(stack):
    """What serve-robot asks rosapi when no --detection-type is given."""
    stack.up()
    for topic, typ in (("/detector/detections", "vision_msgs/msg/Detection2DArray"),
                       ("/objsearch/detections", "std_msgs/msg/String"), ("/map", "nav_msgs/msg/OccupancyGrid")):
        deadline = time.monotonic() + 20
        while True:
            r = stack.call_service("/rosapi/topic_type", "rosapi_msgs/srv/TopicType", {"topic": topic})
            if r["result"] and r["values"]["type"] == typ or time.monotonic() > deadline:
                break
            time.sleep(0.3)  # rosapi's node may not have discovered the robot's publishers yet
        assert r["result"] and r["values"]["type"] == typ, r
