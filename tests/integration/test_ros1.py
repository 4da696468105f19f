"""serve-robot against a real ROS 1 stack: Debian's rosmaster, rospy and actionlib, rosbridge_suite
0.11.17 and rosauth from the vendored sources (tests/ros1/setup_ros1.sh builds them; .ci/run does),
and the project's stand-in TurtleBot node (tests/ros1/fake_turtlebot.py), all on 127.0.0.1.

Skipped, with the reason, where the stack is not installed.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from ..conftest import EXAMPLE, robot_priors
from ..ros1 import stack as ros1
from .stand_in import CLI, assert_found_through_planned_goals, kinds, no_traceback, robot_args

pytestmark = pytest.mark.skipif(ros1.missing() is not None, reason=str(ros1.missing()))
pytest.importorskip("roslibpy")



@pytest.fixture
def stack(tmp_path):
    s = ros1.Stack(tmp_path)
    yield s
    s.close()


def serve_cmd(url, *args):
    # robot_priors(): the test's own room order, so a change of the shipped priors leaves these timed searches alone
    return CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", url, "--look-s", "0.6", "--profile", "paper",
                  "--priors", str(robot_priors()), *args]


def serve(url, *args, timeout=150):
    r = subprocess.run(serve_cmd(url, *args), capture_output=True, text=True, timeout=timeout)
    return r.returncode, [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")], r.stderr


@pytest.mark.parametrize("dtype,topic", [("std_msgs/String", "/objsearch/detections"),
                                         ("vision_msgs/Detection2DArray", "/detector/detections"),
                                         ("darknet_ros_msgs/BoundingBoxes", "/darknet_ros/bounding_boxes")])
def test_found_end_to_end(stack, tmp_path, dtype, topic):
    stack.up(robot_args())
    code, ev, err = serve(stack.url, "--detection-type", dtype, "--detector", f"topic:{topic}",
                          "--state", str(tmp_path / "s.json"))
    no_traceback(err)
    assert code == 0, err
    assert_found_through_planned_goals(stack.robot_events(), ev)  # actionlib's server had each goal


def test_aborted_goal_is_unreachable_and_search_goes_on(stack, tmp_path):
    stack.up(robot_args("--abort", "1"))
    code, ev, err = serve(stack.url, "--state", str(tmp_path / "s.json"))
    no_traceback(err)
    assert code == 0, err
    bad = [e for e in ev if e["event"] == "unreachable"]
    assert len(bad) == 1 and bad[0]["result"] == "aborted"
    assert kinds(ev)[-1] == "found"


def test_robot_standing_still_before_moving_is_not_a_failure(stack, tmp_path):
    # amcl stays silent while move_base plans; the action status stream says the goal is alive
    stack.up(robot_args("--delay-s", "4"))
    code, ev, err = serve(stack.url, "--pose-timeout-s", "2", "--state", str(tmp_path / "s.json"))
    no_traceback(err)
    assert code == 0, err
    assert "robot_failure" not in kinds(ev)


def _robot_logged(stack, event, timeout=30.0):
    """Wait until the stand-in robot has logged `event` (its log is the robot's side of the wire:
    a goal that serve-robot has sent may reach move_base a few seconds later, once rosbridge's
    publisher is connected); returns the log."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = stack.robot_events()
        if any(r["event"] == event for r in rec):
            return rec
        time.sleep(0.1)
    return stack.robot_events()


def _start_and_wait(url, *args, until="goal_sent"):
    p = subprocess.Popen(serve_cmd(url, *args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in p.stdout:
        lines.append(json.loads(line))
        if lines[-1]["event"] == until:
            break
    return p, lines


def test_bridge_killed_and_restarted_mid_goal(stack, tmp_path):
    stack.up(robot_args("--speed", "0.5"))
    p, lines = _start_and_wait(stack.url, "--state", str(tmp_path / "s.json"))
    stack.kill("rosbridge")
    time.sleep(1.0)
    stack.start_bridge()
    out, err = p.communicate(timeout=150)
    lines += [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    no_traceback(err)
    assert p.returncode == 0, err
    k = kinds(lines)
    assert "connection_lost" in k and "reconnected" in k and k[-1] == "found"
    assert k.index("connection_lost") < k.index("reconnected")
    after = k[k.index("reconnected"):]
    assert "goal_sent" in after or "goal_resumed" in after


def test_sigint_mid_goal_preempts_saves_and_resumes(stack, tmp_path):
    stack.up(robot_args("--speed", "0.3"))
    state = tmp_path / "s.json"
    p, lines = _start_and_wait(stack.url, "--state", str(state))
    gid = lines[-1]["goal_id"]
    assert [r["event"] for r in _robot_logged(stack, "goal")] == ["goal"]  # mid goal: move_base has it
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    lines += [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    no_traceback(err)
    assert p.returncode == 130, err
    assert kinds(lines)[-1] == "interrupted"
    rec = _robot_logged(stack, "result", timeout=10.0)
    assert {"event": "cancel", "id": gid, "stamp": 0.0} in rec  # by id, zero stamp
    assert rec[-1]["event"] == "result" and rec[-1]["status"] == "preempted"  # actionlib preempted it
    saved = json.loads(state.read_text())
    assert saved["target"] == "cup" and saved["loop"]["found"] is False
    code, ev, err = serve(stack.url, "--state", str(state))
    assert code == 0 and kinds(ev)[0] == "resumed" and kinds(ev)[-1] == "found", err


SECOND_CLIENT = r"""
import sys, rospy, actionlib
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
rospy.init_node("second_client", anonymous=True)
c = actionlib.SimpleActionClient("move_base", MoveBaseAction)
assert c.wait_for_server(rospy.Duration(20))
g = MoveBaseGoal()
g.target_pose.header.frame_id = "map"
g.target_pose.pose.position.x, g.target_pose.pose.position.y = 6.0, -2.9
g.target_pose.pose.orientation.w = 1.0
c.send_goal(g)
print("sent", flush=True)
sys.stdin.readline()
c.wait_for_result(rospy.Duration(30))
print(c.get_state(), flush=True)
"""


def bridge_snippet(code, url, timeout=60):
    """Run RosbridgeRobot code in a fresh process (roslibpy's reactor runs once per process)."""
    r = subprocess.run([sys.executable, "-c", "import sys\nfrom objsearch.robot import RosbridgeRobot\n"
                        "robot = RosbridgeRobot(sys.argv[1], connect_timeout_s=10)\ntry:\n"
                        + "".join(f"    {x}\n" for x in code.strip().splitlines()) + "finally:\n    robot.close()\n", url],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_second_clients_goal_survives_our_cancel(stack, tmp_path):
    """serve-robot cancels its own goal only (zero stamp): another actionlib client's goal, sent
    before the cancel, runs to the end. A cancel stamped "now" would preempt it (actionlib)."""
    stack.up(robot_args("--speed", "0.5"))
    other = subprocess.Popen([ros1.ROS_PYTHON, "-c", SECOND_CLIENT], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=stack.env, cwd=tmp_path)
    try:
        assert other.stdout.readline().strip() == "sent", other.stderr.read()
        time.sleep(0.5)
        # a goal of ours that already ended, canceled as serve-robot's teardown does
        bridge_snippet("import time\ntime.sleep(1.0)\nrobot.cancel('objsearch-0-1')\ntime.sleep(1.0)", stack.url)
        out, err = other.communicate("\n", timeout=60)
    finally:
        if other.poll() is None:
            other.kill()
    assert out.split()[-1] == "3", err  # actionlib GoalStatus.SUCCEEDED
    assert any(e["event"] == "cancel" and e["id"] == "objsearch-0-1" for e in stack.robot_events())


TURN = """
import json, math
print(robot.go_to(6.0, -4.9, 1.5708 + 0.4).value)
import time
time.sleep(0.5)
print(json.dumps(robot.pose()))
"""


@pytest.mark.parametrize("tf", [True, False], ids=["tf", "amcl-only"])
def test_pose_after_turning_in_place_comes_from_tf(stack, tf):
    # a turn of 0.4 rad < pi/6: amcl does not republish, so only /tf knows the new heading
    stack.up(robot_args(*([] if tf else ["--no-tf"])))
    out = bridge_snippet(TURN, stack.url).split("\n")
    assert out[0] == "succeeded"
    x, y, yaw = json.loads(out[1])
    assert (x, y) == (pytest.approx(6.0, abs=1e-6), pytest.approx(-4.9, abs=1e-6))
    assert yaw == pytest.approx(1.5708 + 0.4 if tf else 1.5708, abs=1e-6)


def test_rosauth_right_and_wrong_secret(stack, tmp_path):
    stack.up(robot_args(), authenticate=True, secret="0123456789abcdef")
    (tmp_path / "bad").write_text("fedcba9876543210\n")
    code, ev, err = serve(stack.url, "--auth-secret", str(tmp_path / "bad"), timeout=60)
    no_traceback(err)
    assert code == 4 and "refused the authentication" in err and err.count("\n") == 1, err
    code, ev, err = serve(stack.url, timeout=60, *("--pose-timeout-s", "20"))
    no_traceback(err)
    assert code == 4 and "authentication" in err, err  # none given: the message names it
    code, ev, err = serve(stack.url, "--auth-secret", str(stack.secret_file), "--state", str(tmp_path / "s.json"))
    no_traceback(err)
    assert code == 0 and kinds(ev)[-1] == "found", err


LISTENER = r"""
import json, sys, rospy
from nav_msgs.msg import OccupancyGrid
from visualization_msgs.msg import MarkerArray
rospy.init_node("listener", anonymous=True)
got = {}
rospy.Subscriber("/objsearch/probability_map", OccupancyGrid, lambda m: got.setdefault("map", m))
rospy.Subscriber("/objsearch/viewpoints", MarkerArray, lambda m: got.setdefault("markers", m))
print("listening", flush=True)
t0 = rospy.Time.now()
while not rospy.is_shutdown() and len(got) < 2 and (rospy.Time.now() - t0).to_sec() < 60:
    rospy.sleep(0.1)
m, mk = got["map"], got["markers"]
print(json.dumps({"width": m.info.width, "height": m.info.height, "resolution": m.info.resolution,
                  "max": max(m.data), "min": min(m.data), "frame": m.header.frame_id,
                  "types": sorted({k.type for k in mk.markers}), "actions": sorted({k.action for k in mk.markers})}))
"""


def test_probability_map_and_markers_arrive_as_ros_messages(stack, tmp_path):
    stack.up(robot_args())
    listener = subprocess.Popen([ros1.ROS_PYTHON, "-c", LISTENER], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=stack.env, cwd=tmp_path)
    try:
        assert listener.stdout.readline().strip() == "listening", listener.stderr.read()
        code, ev, err = serve(stack.url)
        assert code == 0, err
        out, lerr = listener.communicate(timeout=70)
    finally:
        if listener.poll() is None:
            listener.kill()
    got = json.loads(out.strip().splitlines()[-1])
    # the example map: 500 x 500 cells of 0.05 m; values scaled to 0..100 (100 = the most likely cell)
    assert (got["width"], got["height"], got["resolution"]) == (500, 500, pytest.approx(0.05))
    assert got["max"] == 100 and got["min"] >= 0 and got["frame"] == "map"
    assert {0, 2} <= set(got["types"]) and 3 in got["actions"]  # spheres and arrows after a DELETEALL


def test_detection_topic_of_another_type_is_named(stack, tmp_path):
    stack.up(robot_args())
    code, ev, err = serve(stack.url, "--detector", "topic:/detector/detections", timeout=60)
    no_traceback(err)
    assert code == 4, err
    assert "/detector/detections has type vision_msgs/Detection2DArray, not std_msgs/String" in err
    assert ev[-2]["event"] == "detection_topic" and ev[-1]["event"] == "robot_failure"


def test_detection_type_the_bridge_cannot_load_is_named(stack, tmp_path):
    # rosbridge 0.11 only logs a subscription whose type it cannot load: the search would run blind
    stack.up(robot_args(), hide_vision_msgs=True)
    code, ev, err = serve(stack.url, "--detection-type", "vision_msgs/Detection2DArray",
                          "--detector", "topic:/detector/detections", timeout=60)
    no_traceback(err)
    assert code == 4, err
    assert "the bridge cannot load vision_msgs/Detection2DArray for /detector/detections" in err
    assert ev[-2]["event"] == "detection_topic"
