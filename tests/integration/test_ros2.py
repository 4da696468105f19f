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
pytest.importorskip("websockets")  # stack.py's raw protocol checks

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
    assert multicast and multicast <= set(groups.get("lo", [])), (multicast, groups)  # discovery: on lo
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


def test_raw_roslibpy_goal_aborted_carries_nav2s_error(stack):
    """ABORTED comes as an action_result with its status (roslibpy's result callback, not the
    error callback) and nav2's error_code / error_msg in its values."""
    stack.up(["--abort", "1", "--abort-code", "9001", "--abort-msg", "no path (test)"])
    out = raw_goal(stack.url, 3.0, 1.0)
    assert out["outcome"] == "result" and out["status"] == ABORTED, out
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


def test_raw_goal_the_robot_never_answers(stack):
    """The stand-in's --hang: accepted, then no feedback and no result (what serve-robot's
    answer timeout is for)."""
    stack.up(["--hang", "1"], new_thread_goals=True)
    out = raw_goal(stack.url, 3.0, 0.0, "--timeout", "3")
    assert out["outcome"] == "timeout" and out["feedback"] == 0, out
    assert [r["event"] for r in stack.robot_events()] == ["goal", "executing"]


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


# -- serve-robot --ros 2 against the real stack ---------------------------------------------------

from ..conftest import EXAMPLE, robot_priors  # noqa: E402
from .stand_in import CLI, assert_found_through_planned_goals, kinds, no_traceback, robot_args  # noqa: E402

STRING, VISION = "/objsearch/detections", "/detector/detections"


def serve_cmd(url, *args, detector=STRING):
    # robot_priors(): the test's own room order, so a change of the shipped priors leaves these timed searches alone
    return CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--ros", "2", "--bridge", url, "--detector",
                  f"topic:{detector}", "--look-s", "0.6", "--profile", "paper", "--priors", str(robot_priors()), *args]


def parse(out):
    return [json.loads(x) for x in out.splitlines() if x.startswith("{")]


def serve(url, *args, detector=STRING, timeout=150):
    r = subprocess.run(serve_cmd(url, *args, detector=detector), capture_output=True, text=True, timeout=timeout)
    return r.returncode, parse(r.stdout), r.stderr


def start_and_wait(url, *args, until="goal_sent"):
    p = subprocess.Popen(serve_cmd(url, *args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in p.stdout:
        if line.startswith("{"):
            lines.append(json.loads(line))
            if lines[-1]["event"] == until:
                break
    return p, lines


@pytest.mark.parametrize("topic,dtype,new_thread", [(STRING, "std_msgs/msg/String", False),
                                                    (VISION, "vision_msgs/msg/Detection2DArray", True)])
def test_found_with_each_detection_type_rosapi_names(stack, tmp_path, topic, dtype, new_thread):
    """No --detection-type: serve-robot asks rosapi for the topic's type."""
    stack.up(robot_args(), new_thread_goals=new_thread)
    code, ev, err = serve(stack.url, "--state", str(tmp_path / "s.json"), detector=topic)
    no_traceback(err)
    assert code == 0, err
    k = kinds(ev)
    assert ev[k.index("detection_type")]["type"] == dtype
    assert_found_through_planned_goals(stack.robot_events(), ev)  # the NavigateToPose server had each goal
    assert json.loads((tmp_path / "s.json").read_text())["loop"]["found"] is True


def test_aborted_goal_carries_nav2s_error_and_search_goes_on(stack, tmp_path):
    stack.up(robot_args("--abort", "1", "--abort-code", "104", "--abort-msg", "no valid path (test)"))
    code, ev, err = serve(stack.url, "--state", str(tmp_path / "s.json"))
    no_traceback(err)
    assert code == 0, err
    bad = [e for e in ev if e["event"] == "unreachable"]
    assert len(bad) == 1 and bad[0]["result"] == "aborted" and bad[0]["status"] == "ABORTED"
    assert bad[0]["error_code"] == 104 and bad[0]["error_msg"] == "no valid path (test)"
    assert kinds(ev)[-1] == "found"


@BOTH_MODES
def test_rejected_goal_is_unreachable_and_search_goes_on(stack, new_thread):
    """The real bridge answers a rejected goal with nothing: serve-robot times it out, replaces that
    goal's connection (in blocking mode it processes nothing more) and goes on."""
    stack.up(robot_args("--reject", "1"), new_thread_goals=new_thread)
    code, ev, err = serve(stack.url, "--answer-timeout-s", "4")  # headroom for a loaded CI machine
    no_traceback(err)
    assert code == 0, err
    k = kinds(ev)
    assert k.count("goal_unanswered") == 1 and k[-1] == "found"
    bad = [e for e in ev if e["event"] == "unreachable"]
    assert len(bad) == 1 and bad[0]["result"] == "rejected"
    results = [r["status"] for r in stack.robot_events() if r["event"] == "result"]
    assert results[0] == "rejected" and "succeeded" in results[1:]


@BOTH_MODES
def test_sigint_mid_goal_cancels_saves_and_resumes(stack, tmp_path, new_thread):
    stack.up(robot_args("--speed", "0.3"), new_thread_goals=new_thread)
    state = tmp_path / "s.json"
    p, lines = start_and_wait(stack.url, "--state", str(state))
    rec = robot_logged(stack, lambda r: r["event"] == "executing")
    assert [r["event"] for r in rec] == ["goal", "executing"]  # mid goal: the robot drives it
    p.send_signal(2)  # SIGINT
    out, err = p.communicate(timeout=30)
    lines += parse(out)
    no_traceback(err)
    assert p.returncode == 130, err
    assert kinds(lines)[-1] == "interrupted"
    # serve-robot's cancel reached the robot and stopped its goal (in blocking mode too: cancels go
    # on a connection the goal does not hold)
    rec = robot_logged(stack, lambda r: r["event"] == "result", timeout=15.0)
    assert [r["event"] for r in rec] == ["goal", "executing", "cancel", "result"] and rec[-1]["status"] == "canceled"
    saved = json.loads(state.read_text())
    assert saved["target"] == "cup" and saved["loop"]["found"] is False
    code, ev, err = serve(stack.url, "--state", str(state))
    k = kinds(ev)
    assert code == 0 and k[-1] == "found", err
    # resumed before any goal (the ROS 2 client first reports the detection type rosapi named)
    assert "resumed" in k and ("goal_sent" not in k or k.index("resumed") < k.index("goal_sent")), k


def test_bridge_killed_and_restarted_mid_goal(stack, tmp_path):
    """In 2.1.0's default mode; the goal modes differ in what one connection does, not in how a
    restarted bridge is reached again."""
    stack.up(robot_args("--speed", "0.5"))
    p, lines = start_and_wait(stack.url, "--state", str(tmp_path / "s.json"))
    robot_logged(stack, lambda r: r["event"] == "executing")
    port = stack.bridge_port
    stack.kill("rosbridge")
    time.sleep(1.0)
    stack.start_bridge()
    assert stack.bridge_port == port
    try:
        out, err = p.communicate(timeout=150)
    finally:  # a search that did not end must not outlive the test (its pipes would warn in the next one)
        if p.poll() is None:
            p.kill()
            p.communicate()
    lines += parse(out)
    no_traceback(err)
    assert p.returncode == 0, err
    k = kinds(lines)
    assert "connection_lost" in k and "reconnected" in k and k[-1] == "found"
    assert k.index("connection_lost") < k.index("reconnected")


@BOTH_MODES
def test_another_clients_goal_survives_our_cancel(stack, tmp_path, new_thread):
    """Another client's goal (plain roslibpy, its own connection) runs while serve-robot's goal is
    canceled by SIGINT: only serve-robot's goal is canceled, the other one succeeds."""
    stack.up(robot_args("--speed", "0.5"), new_thread_goals=new_thread)
    other = subprocess.Popen([sys.executable, str(GOAL), stack.url, "6.0", "-2.9", "--hold", "--timeout", "90"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "sent" in json.loads(other.stdout.readline()), other.stderr.read()
        first = robot_logged(stack, lambda r: r["event"] == "executing")
        other_id = next(r["id"] for r in first if r["event"] == "executing")
        p, lines = start_and_wait(stack.url, "--state", str(tmp_path / "s.json"))
        rec = robot_logged(stack, lambda r: r["event"] == "executing" and r["id"] != other_id)
        ours = next(r["id"] for r in rec if r["event"] == "executing" and r["id"] != other_id)
        p.send_signal(2)
        _, err = p.communicate(timeout=30)
        assert p.returncode == 130, err
        out, err = other.communicate("\n", timeout=120)
        result = json.loads(out.strip().splitlines()[-1])
    finally:
        if other.poll() is None:
            other.kill()
    assert result["status"] == SUCCEEDED, (result, err)
    rec = stack.robot_events()
    assert {r["id"] for r in rec if r["event"] == "cancel"} == {ours}
    assert {r["id"]: r["status"] for r in rec if r["event"] == "result"} == {ours: "canceled", other_id: "succeeded"}
