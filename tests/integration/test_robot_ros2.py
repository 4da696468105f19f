"""serve-robot --ros 2 against sim-robot --ros 2 (nav2 behind rosbridge 2.x), end to end over real
websockets on 127.0.0.1, in both of rosbridge 2.1.0's goal modes; and the ROS 2 message helpers."""

from __future__ import annotations

import base64
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from objsearch import rosmsg

from ..conftest import EXAMPLE, robot_priors
from .test_robot import CLI, _certs, kinds, needs_openssl, serve, sim  # noqa: F401  (sim: the fixture)

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

ROS2 = ["--ros", "2"]
MODES = ["blocking", "threaded"]
FAST = ["--time-scale", "100"]  # after the fixture's 40: the last one counts


def serve2(url, *args, timeout=90):
    return serve(url, *ROS2, "--detector", "topic:/objsearch/detections", "--look-s", "0.4", *args, timeout=timeout)


def sim_goals(s, kind="goal"):
    return [e for e in s.events() if e["event"] == kind]


@pytest.mark.parametrize("dtype,mode", [("std_msgs/msg/String", "blocking"),
                                        ("vision_msgs/msg/Detection2DArray", "threaded")])
def test_found_with_the_detection_type_rosapi_reports(sim, tmp_path, dtype, mode):
    # Detection2DArray: the detector starts late, so rosapi first knows no type for its topic and
    # is asked again while looking (no subscription in the meantime)
    late = ["--fault", "late-detector:3"] if dtype.startswith("vision") else []
    s = sim(*ROS2, *FAST, "--goal-mode", mode, "--detection-type", dtype, *late)
    code, ev, err = serve2(s.url, "--state", str(tmp_path / "state.json"))  # no --detection-type
    assert code == 0, err
    k = kinds(ev)
    assert ev[k.index("detection_type")]["type"] == dtype
    if late:
        first = next(e for e in ev if e["event"] == "warning")
        assert "nothing publishes /objsearch/detections yet" in first["msg"]
        assert k.index("warning") < k.index("detection_type")
    assert k[-2:] == ["detected", "found"] and "feedback" in k
    assert k.index("goal_sent") < k.index("reached") < k.index("looked")
    ids = [g["id"] for g in sim_goals(s)]
    assert ids and all(i.startswith("objsearch-") for i in ids) and len(set(ids)) == len(ids)
    assert all(g["action"] == "/navigate_to_pose" for g in sim_goals(s))
    # the heat map and the markers went out in ROS 2's spelling (builtin_interfaces stamps, no seq)
    assert json.loads((tmp_path / "state.json").read_text())["loop"]["found"] is True


def test_aborted_goal_carries_nav2s_error_code(sim, tmp_path):
    # and (to save a run) a latched /amcl_pose that the first subscription misses, with a base
    # frame /tf does not have, so that the pose can only come from amcl's topic subscribed again
    s = sim(*ROS2, *FAST, "--fault", "abort:1", "--fault", "volatile-pose")
    code, ev, err = serve2(s.url, "--state", str(tmp_path / "s.json"), "--base-frame", "base_link")
    assert code == 0, err
    assert any(e["event"] == "warning" and "subscribed again" in e["msg"] for e in ev)
    bad = [e for e in ev if e["event"] == "unreachable"]
    assert len(bad) == 1 and bad[0]["result"] == "aborted" and bad[0]["status"] == "ABORTED"
    assert bad[0]["error_code"] == 206 and bad[0]["error_msg"] == "Goal is occupied (fault)"
    assert [bad[0]["x"], bad[0]["y"]] in json.loads((tmp_path / "s.json").read_text())["loop"]["blocked"]


@pytest.mark.parametrize("mode", MODES)
def test_rejected_goal_gets_no_answer_and_its_connection_is_replaced(sim, mode):
    s = sim(*ROS2, *FAST, "--goal-mode", mode, "--fault", "reject:1")
    t0 = time.monotonic()
    code, ev, err = serve2(s.url, "--answer-timeout-s", "1")
    assert code == 0, err
    k = kinds(ev)
    assert k.count("goal_unanswered") == 1 and k[-1] == "found"
    bad = [e for e in ev if e["event"] == "unreachable"]
    assert bad[0]["result"] == "rejected" and bad[0]["status"] == "REJECTED"
    assert [e["why"] for e in s.events() if e["event"] == "goal_unanswered"] == ["rejected"]
    # main + first goal link + its replacement
    assert sum(1 for e in s.events() if e["event"] == "connected") == 3
    assert time.monotonic() - t0 < 80


def test_goals_nobody_answers_are_a_robot_failure(sim):
    s = sim(*ROS2, *FAST)
    code, ev, err = serve2(s.url, "--nav-action", "/no_nav2_here", "--answer-timeout-s", "0.3")
    assert code == 4 and "3 goals in a row got no answer from /no_nav2_here" in err and err.count("\n") == 1
    assert kinds(ev).count("goal_unanswered") == 3 and kinds(ev)[-1] == "robot_failure"


OTHER_CLIENT = r"""
import json, sys, roslibpy
ros = roslibpy.Ros(host="127.0.0.1", port=int(sys.argv[1]))
ros.run()
client = roslibpy.ActionClient(ros, "/wait", "nav2_msgs/action/Wait")
out = {}
def done(r): out.update(status=r["status"].value, values=r["values"])
gid = client.send_goal(roslibpy.Goal({"time": {"sec": int(sys.argv[2]), "nanosec": 0}}), done, lambda fb: None, done)
print(json.dumps({"goal_id": gid}), flush=True)
client.wait_goal(gid, timeout=60)
print(json.dumps(out), flush=True)
ros.terminate()
"""


@pytest.mark.parametrize("mode", MODES)
def test_sigint_cancels_our_goal_only_then_resume(sim, tmp_path, mode):
    s = sim(*ROS2, "--goal-mode", mode, "--time-scale", "10")  # slow enough that our goal still runs at the cancel
    port = s.url.rsplit(":", 1)[1]
    # another client's goal (roslibpy 2.x's own ids): 1000 s of simulated time, running all along
    other = subprocess.Popen([sys.executable, "-c", OTHER_CLIENT, port, "1000"], stdout=subprocess.PIPE, text=True)
    other_id = json.loads(other.stdout.readline())["goal_id"]
    state = tmp_path / "s.json"
    p = subprocess.Popen(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", s.url, "--profile", "paper",
                                "--priors", str(robot_priors()), "--state", str(state), *ROS2,
                                "--detector", "topic:/objsearch/detections"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in p.stdout:
        lines.append(json.loads(line))
        if lines[-1]["event"] == "feedback":  # our goal runs
            p.send_signal(signal.SIGINT)
            break
    rest, err = p.communicate(timeout=20)
    lines += [json.loads(x) for x in rest.splitlines() if x.startswith("{")]
    assert p.returncode == 130, err
    assert kinds(lines)[-1] == "interrupted"
    ours = [e["goal_id"] for e in lines if e["event"] == "goal_sent"][-1]
    time.sleep(0.5)
    cancels = [e["id"] for e in s.events() if e["event"] == "cancel"]
    assert cancels == [ours] and other_id != ours
    results = {e["id"]: e["status"] for e in s.events() if e["event"] == "result"}
    assert results[ours] == rosmsg.GoalStatus2.CANCELED  # our goal, on the main connection, not held back
    assert other_id not in results and other.poll() is None  # the other client's goal runs on
    other.terminate()
    other.communicate(timeout=10)
    saved = json.loads(state.read_text())
    assert saved["loop"]["found"] is False
    fast = sim(*ROS2, *FAST)  # the resume on a faster robot: the state is the search's, not the robot's
    code, ev, err = serve2(fast.url, "--state", str(state))
    assert code == 0 and [k for k in kinds(ev) if k != "detection_type"][0] == "resumed", err


def test_connection_dropped_mid_goal_reconnects_and_sends_again(sim, tmp_path):
    s = sim(*ROS2, *FAST, "--fault", "drop-connection:1")
    code, ev, err = serve2(s.url)
    assert code == 0, err
    k = kinds(ev)
    assert "connection_lost" in k and "reconnected" in k and k[-1] == "found"
    sent = [e["goal_id"] for e in ev if e["event"] == "goal_sent"]
    assert sent[1] == sent[0] + ".1"  # the lost goal sent again under a new id
    assert sum(1 for e in s.events() if e["event"] == "connected") >= 4  # both connections came back


@pytest.fixture
def onnx_model(tmp_path_factory):
    torch = pytest.importorskip("torch")
    import warnings

    from ..test_detector import FixedYolo, v8_tensor

    onnx = tmp_path_factory.mktemp("model") / "v8.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(FixedYolo(v8_tensor()).eval(), torch.zeros(1, 3, 640, 640), str(onnx), dynamo=False)
    return onnx


def test_in_process_detector_on_raw_ros2_camera_frames(sim, onnx_model):
    # sensor_msgs/msg/Image, its type asked of rosapi (CompressedImage: the ROS 1 test's path)
    s = sim(*ROS2, *FAST, "--camera-raw", "--p-detect", "0")  # only the model can find the cup
    code, ev, err = serve(s.url, *ROS2, "--detector", f"model:{onnx_model}")
    assert code == 0, err
    assert kinds(ev)[-2:] == ["detected", "found"] and ev[-2]["score"] == pytest.approx(0.9, abs=1e-5)
    assert "malformed" not in kinds(ev)


@needs_openssl
def test_wss_with_a_private_ca(sim, tmp_path):
    ca, cert, key = _certs(tmp_path, "127.0.0.1")
    s = sim(*ROS2, *FAST, "--certfile", str(cert), "--keyfile", str(key))
    assert s.url.startswith("wss://")
    code, ev, err = serve2(s.url, "--cafile", str(ca))  # both connections (topics, goals) verified
    assert code == 0, err
    assert kinds(ev)[-1] == "found"  # (a refused certificate: the ROS 1 test, the same code)


@pytest.mark.parametrize("args,hint", [(["--auth-secret", "x"], "--auth-secret"),
                                       (["--detection-type", "darknet_ros_msgs/BoundingBoxes"], "darknet_ros")])
def test_ros2_usage_errors(tmp_path, args, hint):
    (tmp_path / "x").write_text("s3cret\n")
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", *ROS2, *args], capture_output=True,
                       text=True, timeout=60, cwd=tmp_path)
    assert r.returncode == 2 and hint in r.stderr and "Traceback" not in r.stderr


def test_ros1_type_given_to_ros2_and_back():
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--detection-type",
                              "vision_msgs/msg/Detection2DArray"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "is a ROS 2 type" in r.stderr


def test_ros2_message_helpers_by_hand():
    assert rosmsg.stamp(12.25, ros=2) == {"sec": 12, "nanosec": 250000000}
    assert rosmsg.header("map", t=3.5, ros=2) == {"stamp": {"sec": 3, "nanosec": 500000000}, "frame_id": "map"}
    assert rosmsg.header("map", 4, t=3.5) == {"seq": 4, "stamp": {"secs": 3, "nsecs": 500000000}, "frame_id": "map"}
    assert rosmsg.ros2_type("std_msgs/String") == "std_msgs/msg/String"
    assert rosmsg.ros2_type("nav2_msgs/action/NavigateToPose") == "nav2_msgs/action/NavigateToPose"
    assert rosmsg.ros1_type("vision_msgs/msg/Detection2DArray") == "vision_msgs/Detection2DArray"
    g = rosmsg.navigate_to_pose_goal(1.0, 2.0, np.pi / 2, t=7.0)
    assert g["behavior_tree"] == "" and g["pose"]["header"] == {"stamp": {"sec": 7, "nanosec": 0}, "frame_id": "map"}
    q = g["pose"]["pose"]["orientation"]
    assert q["z"] == pytest.approx(np.sqrt(0.5), abs=1e-12) and q["w"] == pytest.approx(np.sqrt(0.5), abs=1e-12)
    # vision_msgs 4: names in hypothesis.class_id, or ids as digit strings / integers
    msg = {"detections": [{"results": [{"hypothesis": {"class_id": "cup", "score": 0.75}}]},
                          {"results": [{"hypothesis": {"class_id": "41", "score": 0.5}}]},
                          {"results": [{"hypothesis": {"class_id": 0, "score": 0.25}}]}]}
    dets = rosmsg.parse_detections(msg, "vision_msgs/msg/Detection2DArray")
    assert [(d.cls, d.score) for d in dets] == [("cup", 0.75), ("cup", 0.5), ("person", 0.25)]
    names = ["mug", "cup"]
    back = rosmsg.parse_detections(rosmsg.detections_msg([rosmsg.Detection("cup", 0.6)], "vision_msgs/msg/Detection2DArray",
                                                         names), "vision_msgs/msg/Detection2DArray", names)
    assert [(d.cls, d.score) for d in back] == [("cup", 0.6)]
    s = rosmsg.detections_msg([rosmsg.Detection("cup", 0.6)], "std_msgs/msg/String")
    assert rosmsg.parse_detections(s, "std_msgs/msg/String")[0].cls == "cup"
    tf = rosmsg.tf_message([("map", "odom", 1.0, 0.0, 0.0)], t=1.0)["transforms"][0]
    assert tf["header"] == {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "map"} and tf["child_frame_id"] == "odom"


def test_raw_image_by_hand():
    # 2 x 2 rgb8 with a padded row (step 8 > 2 * 3): red, green / blue, white
    rows = [bytes([255, 0, 0, 0, 255, 0, 9, 9]), bytes([0, 0, 255, 255, 255, 255, 9, 9])]
    msg = {"height": 2, "width": 2, "step": 8, "encoding": "rgb8", "data": base64.b64encode(b"".join(rows)).decode()}
    img = rosmsg.raw_image_bgr(msg, 1000)
    assert img.shape == (2, 2, 3)
    assert img[0, 0].tolist() == [0, 0, 255] and img[0, 1].tolist() == [0, 255, 0] and img[1, 0].tolist() == [255, 0, 0]
    mono = rosmsg.raw_image_bgr({"height": 1, "width": 2, "step": 2, "encoding": "mono8", "data": [7, 8]}, 1000)
    assert mono.tolist() == [[[7, 7, 7], [8, 8, 8]]]
    for bad, why in [({**msg, "encoding": "yuv422"}, "encoding"), ({**msg, "height": 3}, "data"),
                     ({**msg, "step": 5}, "step"), (msg, "up to 10 bytes")]:
        with pytest.raises(ValueError, match=why):
            rosmsg.raw_image_bgr(bad, 10 if why.startswith("up to") else 1000)


def test_how_each_nav2_ending_reads():
    """rosbridge 2.x's action_result (status, values, result) as serve-robot reads it, without a bridge."""
    from objsearch.episode import NavResult
    from objsearch.robot import RobotError, Ros2Robot

    r = Ros2Robot.__new__(Ros2Robot)
    r.topics = rosmsg.TopicNames()
    G = rosmsg.GoalStatus2
    assert r._ending("g", G.SUCCEEDED, {"error_code": 0, "error_msg": ""}, True) is NavResult.SUCCEEDED
    assert r.goal_details() == {"status": "SUCCEEDED", "error_code": 0, "error_msg": ""}
    assert r._ending("g", G.ABORTED, {"error_code": 208, "error_msg": "No valid path found"}, True) is NavResult.ABORTED
    assert r.goal_details() == {"status": "ABORTED", "error_code": 208, "error_msg": "No valid path found"}
    assert r._ending("g", G.CANCELED, {}, True) is NavResult.PREEMPTED and r.goal_details() == {"status": "CANCELED"}
    assert r._ending("g", G.UNKNOWN, {}, True) is NavResult.LOST
    assert r._ending("g", 17, "?", True) is NavResult.LOST and r.goal_details() == {"status": "17"}
    with pytest.raises(RobotError, match="could not send a goal to /navigate_to_pose .*Unable to load"):
        r._ending("g", G.UNKNOWN, "Unable to load the goal", False)
