"""serve-robot against sim-robot end to end, over real websockets on 127.0.0.1, with faults."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from objsearch import rosmsg

from ..conftest import EXAMPLE, robot_priors

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

PLACEMENTS = EXAMPLE.parent / "targets.yaml"
CLI = [sys.executable, "-m", "objsearch_cli.main"]


class Sim:
    def __init__(self, tmp_path, *args, index=0):
        self.log = tmp_path / "sim.log"
        self.proc = subprocess.Popen(CLI + ["sim-robot", str(EXAMPLE), "--placements", str(PLACEMENTS), "--index", str(index),
                                            "--port", "0", "--time-scale", "40", "--log", str(self.log), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        assert line, self.proc.stderr.read()
        self.url = json.loads(line)["url"]

    def events(self):
        return [json.loads(x) for x in self.log.read_text().splitlines()] if self.log.exists() else []

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture
def sim(tmp_path):
    sims = []

    def start(*args, index=0):
        s = Sim(tmp_path, *args, index=index)
        sims.append(s)
        return s

    yield start
    for s in sims:
        s.stop()


def serve(url, *args, timeout=90):
    # robot_priors(): a room order of the test's own, so that a change of the shipped priors does not
    # lengthen these timed searches (they test the bridge, not the priors)
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", url, "--look-s", "0.6",
                             "--profile", "paper", "--priors", str(robot_priors()), *args],
                       capture_output=True, text=True, timeout=timeout)
    events = [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")]
    return r.returncode, events, r.stderr


def kinds(events):
    return [e["event"] for e in events]


def test_found_end_to_end(sim, tmp_path):
    s = sim()
    code, ev, err = serve(s.url, "--state", str(tmp_path / "state.json"), "--plot", str(tmp_path / "live.png"))
    assert code == 0, err
    assert (tmp_path / "live.png").read_bytes()[:4] == b"\x89PNG"
    k = kinds(ev)
    assert k[0] == "planned" and "goal_sent" in k and "reached" in k and "looked" in k
    assert k[-2:] == ["detected", "found"]
    assert k.index("goal_sent") < k.index("reached") < k.index("looked")
    goals = [e for e in s.events() if e["event"] == "goal"]
    assert goals and all(g["id"].startswith("objsearch-") for g in goals)
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["loop"]["found"] is True


def test_rate_selection_on_the_robot(sim, tmp_path):
    s = sim()
    code, ev, err = serve(s.url, "--planner", "rate", "--state", str(tmp_path / "state.json"))
    assert code == 0, err
    planned = [e for e in ev if e["event"] == "planned"]
    assert planned and all(len(e["segments"]) == 1 for e in planned)  # one look per plan
    assert kinds(ev)[-1] == "found"


def test_connection_dropped_mid_goal_reconnects_and_finds(sim, tmp_path):
    s = sim("--fault", "drop-connection:1")
    code, ev, err = serve(s.url, "--state", str(tmp_path / "s.json"))
    assert code == 0, err
    k = kinds(ev)
    assert "connection_lost" in k and "reconnected" in k and k[-1] == "found"
    assert sum(1 for e in s.events() if e["event"] == "connected") >= 2


def test_aborted_goal_marks_viewpoint_unreachable(sim, tmp_path):
    s = sim("--fault", "abort:1")
    code, ev, err = serve(s.url, "--state", str(tmp_path / "s.json"))
    assert code == 0, err
    bad = [e for e in ev if e["event"] == "unreachable"]
    assert len(bad) == 1 and bad[0]["result"] == "aborted"
    later = [e for e in ev if e["event"] == "planned"][1:]
    assert all((e["x"] - bad[0]["x"]) ** 2 + (e["y"] - bad[0]["y"]) ** 2 > 0.3 ** 2 for e in later)
    state = json.loads((tmp_path / "s.json").read_text())
    assert [bad[0]["x"], bad[0]["y"]] in state["loop"]["blocked"]


def test_pose_stops_cancels_and_stops_safely(sim, tmp_path):
    s = sim("--fault", "stop-pose:1")
    code, ev, err = serve(s.url, "--pose-timeout-s", "2", "--state", str(tmp_path / "s.json"))
    assert code == 4
    assert "no pose" in err and err.count("\n") == 1
    assert kinds(ev)[-1] == "robot_failure"
    sim_ev = [e["event"] for e in s.events()]
    assert "cancel" in sim_ev
    assert (tmp_path / "s.json").exists()


def test_sigterm_during_goal_cancels_saves_and_resumes(sim, tmp_path):
    s = sim()
    state = tmp_path / "s.json"
    p = subprocess.Popen(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", s.url, "--profile", "paper",
                                "--priors", str(robot_priors()), "--state", str(state)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in p.stdout:
        lines.append(json.loads(line))
        if lines[-1]["event"] == "goal_sent":
            p.send_signal(signal.SIGTERM)
            break
    rest, err = p.communicate(timeout=20)
    lines += [json.loads(x) for x in rest.splitlines() if x.startswith("{")]
    assert p.returncode == 130, err
    assert kinds(lines)[-1] == "interrupted"
    assert any(e["event"] == "cancel" for e in s.events())
    saved = json.loads(state.read_text())
    assert saved["target"] == "cup" and saved["loop"]["found"] is False
    code, ev, err = serve(s.url, "--state", str(state))
    assert code == 0 and kinds(ev)[0] == "resumed", err


def test_malformed_messages_are_survived(sim, tmp_path):
    s = sim("--fault", "malformed:1")
    code, ev, err = serve(s.url)
    assert code == 0, err
    assert "malformed" in kinds(ev)


def test_wrong_auth_secret_is_refused(sim, tmp_path):
    (tmp_path / "good").write_text("s3cret\n")
    (tmp_path / "bad").write_text("guess\n")
    s = sim("--auth-secret", str(tmp_path / "good"))
    code, ev, err = serve(s.url, "--auth-secret", str(tmp_path / "bad"))
    assert code == 4 and "refused the authentication" in err
    assert any(e["event"] == "auth" and e["ok"] is False for e in s.events())
    code, ev, err = serve(s.url, "--auth-secret", str(tmp_path / "good"))
    assert code == 0, err


def test_detector_that_never_fires_gives_up(sim, tmp_path):
    s = sim("--p-detect", "0", "--time-scale", "200")
    code, ev, err = serve(s.url, "--look-s", "0.05", "--set", "belief.rho=0.5", timeout=240)
    assert code == 3, err
    k = kinds(ev)
    assert k[-1] == "gave_up" and "found" not in k and k.count("room_covered") >= 1


def test_dry_run_prints_goals_without_moving(tmp_path):
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--dry-run", "--from", "6.0,-4.9"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    ev = [json.loads(x) for x in r.stdout.splitlines()]
    assert ev[0]["event"] == "planned" and all(e["event"] == "goal" for e in ev[1:]) and len(ev) >= 2


ROSLIBPY_CLIENT = r"""
import json, sys, time, roslibpy
from roslibpy.ros1 import actionlib
ros = roslibpy.Ros(host="127.0.0.1", port=int(sys.argv[1]))
ros.run()
poses = []
roslibpy.Topic(ros, "/amcl_pose", "geometry_msgs/PoseWithCovarianceStamped").subscribe(lambda m: poses.append(m))
client = actionlib.ActionClient(ros, "/move_base", "move_base_msgs/MoveBaseAction")
goal = actionlib.Goal(client, roslibpy.Message({"target_pose": {"header": {"frame_id": "map"},
    "pose": {"position": {"x": 5.2, "y": -3.5, "z": 0.0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}}}))
goal.send()
result = goal.wait(30)
time.sleep(0.3)
print(json.dumps({"poses": len(poses), "status": goal.status["status"], "last": poses[-1]["pose"]["pose"]["position"]}))
ros.terminate()
"""


def test_roslibpy_as_independent_client(sim, tmp_path):
    s = sim()
    port = s.url.rsplit(":", 1)[1]
    r = subprocess.run([sys.executable, "-c", ROSLIBPY_CLIENT, port], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["poses"] >= 2 and out["status"] == rosmsg.SUCCEEDED
    assert abs(out["last"]["x"] - 5.2) < 1e-6 and abs(out["last"]["y"] + 3.5) < 1e-6


def test_message_helpers_by_hand():
    q = rosmsg.quaternion(1.0)
    assert abs(rosmsg.yaw_of(q) - 1.0) < 1e-12
    assert rosmsg.read_pose(rosmsg.amcl_pose(1.0, 2.0, -0.5)) == pytest.approx((1.0, 2.0, -0.5))
    names = ["person", "cup"]
    for t in ("std_msgs/String", "vision_msgs/Detection2DArray", "darknet_ros_msgs/BoundingBoxes"):
        dets = rosmsg.parse_detections(rosmsg.detections_msg([rosmsg.Detection("cup", 0.7)], t, names), t, names)
        assert [(d.cls, d.score) for d in dets] == [("cup", 0.7)]
    # rosauth: sha512 of the concatenation, checked against hashlib directly
    import hashlib

    assert rosmsg.auth_mac("s", "c", "d", "r", 5, "user", 9) == hashlib.sha512(b"scdr5user9").hexdigest()


def test_in_process_detector_on_camera_images(sim, tmp_path):
    torch = pytest.importorskip("torch")
    import warnings

    from ..test_detector import FixedYolo, v8_tensor

    onnx = tmp_path / "v8.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(FixedYolo(v8_tensor()).eval(), torch.zeros(1, 3, 640, 640), str(onnx), dynamo=False)
    s = sim("--camera", "--p-detect", "0")  # the topic detector never fires: only the model can find the cup
    code, ev, err = serve(s.url, "--detector", f"model:{onnx}")
    assert code == 0, err
    assert kinds(ev)[-2:] == ["detected", "found"] and ev[-2]["score"] == pytest.approx(0.9, abs=1e-5)


def _certs(tmp_path, cn):
    """A private CA and a server certificate it signed for ``cn`` (an IP address or a host name)."""
    def run(*a):
        subprocess.run(["openssl", *a], check=True, capture_output=True)

    ca_key, ca, key, csr, cert = (tmp_path / n for n in ("ca.key", "ca.pem", "key.pem", "srv.csr", "cert.pem"))
    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(ca_key), "-out", str(ca), "-days", "1",
        "-subj", "/CN=objsearch test CA")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(csr), "-subj", f"/CN={cn}")
    san = tmp_path / "san.ext"
    san.write_text(f"subjectAltName={'IP' if cn[0].isdigit() else 'DNS'}:{cn}\n")
    run("x509", "-req", "-in", str(csr), "-CA", str(ca), "-CAkey", str(ca_key), "-CAcreateserial", "-out", str(cert),
        "-days", "1", "-extfile", str(san))
    return ca, cert, key


needs_openssl = pytest.mark.skipif(not __import__("shutil").which("openssl"), reason="needs openssl to make test certificates")


@needs_openssl
def test_wss_verifies_the_certificate(sim, tmp_path):
    ca, cert, key = _certs(tmp_path, "127.0.0.1")
    s = sim("--certfile", str(cert), "--keyfile", str(key))
    assert s.url.startswith("wss://")
    code, ev, err = serve(s.url, "--cafile", str(ca))
    assert code == 0, err
    assert kinds(ev)[-1] == "found"
    # the same server without the private CA: not trusted, refused in one line naming the way out
    code, ev, err = serve(s.url)
    assert code == 4 and "certificate" in err and "--cafile" in err and err.count("\n") == 1, err


@pytest.mark.parametrize("make", ["missing", "folder", "not_pem"])
def test_a_bad_cafile_is_bad_input_before_anything_connects(tmp_path, make):
    ca = tmp_path / "ca.pem"
    if make == "folder":
        ca.mkdir()
    elif make == "not_pem":
        ca.write_text("not a certificate\n")
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", "wss://127.0.0.1:1",
                              "--cafile", str(ca)], capture_output=True, text=True, timeout=60)
    # exit 1 (bad input, docs/robot.md), one line naming the file; exit 2 with a usage block before
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and str(ca) in r.stderr, (r.returncode, r.stderr)
    assert {"missing": "CA certificate not found", "folder": "is a folder",
            "not_pem": "not a PEM certificate"}[make] in r.stderr


@needs_openssl
def test_wss_certificate_for_another_host_is_refused_unless_insecure(sim, tmp_path):
    ca, cert, key = _certs(tmp_path, "robot.example.org")
    s = sim("--certfile", str(cert), "--keyfile", str(key))
    code, ev, err = serve(s.url, "--cafile", str(ca))  # trusted CA, wrong name
    assert code == 4 and "certificate" in err, err
    code, ev, err = serve(s.url, "--insecure")
    assert code == 0 and kinds(ev)[-1] == "found", err


# -- defects the real stack showed -----------------------------------------------------------------


def test_vision_msgs_ids_are_coco_names_unless_told_otherwise(tmp_path):
    msg = {"detections": [{"results": [{"id": 41, "score": 0.8}]}, {"results": [{"id": 0, "score": 0.6}]}]}
    # COCO's contiguous ids: 41 = cup, 0 = person (the 80-name list of the YOLO models)
    assert [d.cls for d in rosmsg.parse_detections(msg, "vision_msgs/Detection2DArray")] == ["cup", "person"]
    assert [d.cls for d in rosmsg.parse_detections(msg, "vision_msgs/Detection2DArray", ["a"] * 41 + ["mug"])] == ["mug", "a"]
    names = tmp_path / "names.txt"
    names.write_text("")
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", "ws://127.0.0.1:1",
                              "--class-names", str(names)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "names.txt: no class names" in r.stderr


def test_vision_msgs_detections_find_the_cup(sim, tmp_path):
    s = sim("--detection-type", "vision_msgs/Detection2DArray")
    code, ev, err = serve(s.url, "--detection-type", "vision_msgs/Detection2DArray")
    assert code == 0, err
    assert kinds(ev)[-2:] == ["detected", "found"] and ev[-2]["cls"] == "cup"


def test_cancel_is_by_id_with_a_zero_stamp():
    # actionlib cancels every goal stamped at or before a non-zero stamp: ours must stay zero
    assert rosmsg.cancel_goal("objsearch-1-2") == {"stamp": {"secs": 0, "nsecs": 0}, "id": "objsearch-1-2"}


def test_camera_frames_are_sized_before_they_are_decoded():
    import base64
    import zlib

    import cv2
    import numpy as np

    from objsearch.robot import RosbridgeRobot

    r = RosbridgeRobot.__new__(RosbridgeRobot)
    seen = []
    r._init_state(on_event=lambda kind, **kw: seen.append((kind, kw)))

    def frame(data):
        r._on_image({"format": "png", "data": base64.b64encode(data).decode()})
        return r.latest_image()

    img = np.zeros((6, 4, 3), np.uint8)
    img[2, 1] = (10, 20, 30)
    got = frame(cv2.imencode(".png", img)[1].tobytes())
    assert got.shape == (6, 4, 3) and tuple(got[2, 1]) == (10, 20, 30) and seen == []
    # a PNG whose header announces 100,000 x 100,000 pixels: refused from the header, nothing decoded
    ihdr = b"IHDR" + (100_000).to_bytes(4, "big") * 2 + bytes([8, 2, 0, 0, 0])
    idat = b"IDAT" + zlib.compress(b"\0" * 64)
    bomb = b"\x89PNG\r\n\x1a\n" + b"".join(len(c[4:]).to_bytes(4, "big") + c + zlib.crc32(c).to_bytes(4, "big")
                                          for c in (ihdr, idat, b"IEND"))
    assert frame(bomb) is None
    assert seen[-1][0] == "malformed" and "above the limit of 50,000,000 pixels" in seen[-1][1]["what"]
    assert frame(b"not an image") is None and "camera frame: cannot read the image" in seen[-1][1]["what"]
    r._on_image({"format": "jpeg", "data": "A" * (360 * 2**20)})  # 270 MiB once decoded from base64
    assert r.latest_image() is None and "above the 256 MiB limit" in seen[-1][1]["what"]
    assert len(seen) == 3  # one event per refused frame


def test_reconnected_is_emitted_before_a_waiting_goal_can_go_on():
    from objsearch.robot import RosbridgeRobot

    r = RosbridgeRobot.__new__(RosbridgeRobot)
    seen = []
    r._init_state(on_event=lambda kind, **kw: seen.append((kind, r._connected)))
    r._on_ready()  # first connection: no event
    r._on_close()
    r._on_ready()
    # "reconnected" went out while the connection still read as down: no goal_sent can precede it
    assert seen == [("connection_lost", False), ("reconnected", False)]


def test_transform_tree_chains_map_odom_base():
    from objsearch.robot import TransformTree

    def tf(parent, child, x, y, yaw):
        return {"header": {"frame_id": parent}, "child_frame_id": child,
                "transform": {"translation": {"x": x, "y": y, "z": 0.0}, "rotation": rosmsg.quaternion(yaw)}}

    import math

    t = TransformTree()
    t.update({"transforms": [tf("map", "odom", 1.0, 2.0, math.pi / 2), tf("odom", "base_footprint", 1.0, 0.0, 0.1)]}, 0.0)
    # by hand: odom's x axis is map's y axis, so 1 m along odom x is (1, 2) + (0, 1); yaw pi/2 + 0.1
    x, y, yaw = t.lookup("map", "base_footprint", 0.5, 1.0)
    assert (x, y, yaw) == pytest.approx((1.0, 3.0, math.pi / 2 + 0.1))
    assert t.lookup("map", "base_footprint", 2.0, 1.0) is None  # stale
    assert t.lookup("map", "camera", 0.5, 1.0) is None  # not in the tree


def test_without_base_frame_tf_gives_base_footprint_else_base_link():
    """REP 105's names: a TurtleBot 2 chains map → odom → base_footprint (→ base_link), a TurtleBot
    4 map → odom → base_link only; --base-frame given, that frame alone."""
    from objsearch.robot import BASE_FRAMES, TransformTree, base_pose

    def tf(parent, child, x):
        return {"header": {"frame_id": parent}, "child_frame_id": child,
                "transform": {"translation": {"x": x, "y": 0.0, "z": 0.0}, "rotation": rosmsg.quaternion(0.0)}}

    tb4 = TransformTree()
    tb4.update({"transforms": [tf("map", "odom", 1.0), tf("odom", "base_link", 2.0)]}, 0.0)
    assert base_pose(tb4, "map", BASE_FRAMES, 0.5, 1.0) == pytest.approx((3.0, 0.0, 0.0))
    assert base_pose(tb4, "map", ("base_footprint",), 0.5, 1.0) is None
    tb2 = TransformTree()
    tb2.update({"transforms": [tf("map", "odom", 1.0), tf("odom", "base_footprint", 2.0),
                               tf("base_footprint", "base_link", 0.5)]}, 0.0)
    assert base_pose(tb2, "map", BASE_FRAMES, 0.5, 1.0) == pytest.approx((3.0, 0.0, 0.0))  # the footprint first
    assert base_pose(tb2, "map", ("base_link",), 0.5, 1.0) == pytest.approx((3.5, 0.0, 0.0))


def test_detection_topic_of_another_type_is_refused_through_rosapi(sim):
    s = sim()
    code, ev, err = serve(s.url, "--detector", "topic:/amcl_pose")
    assert code == 4, err
    assert "/amcl_pose has type geometry_msgs/PoseWithCovarianceStamped, not std_msgs/String" in err
    assert [e["event"] for e in ev][-2:] == ["detection_topic", "robot_failure"]


def test_dry_run_without_a_pose_is_a_robot_failure_event(sim):
    s = sim()
    code, ev, err = serve(s.url, "--dry-run", "--pose-topic", "/nobody", "--pose-timeout-s", "1")
    assert code == 4 and "no pose" in err, err
    assert kinds(ev)[-1] == "robot_failure"


def test_bridge_wanting_authentication_is_named(sim, tmp_path):
    (tmp_path / "secret").write_text("0123456789abcdef\n")
    s = sim("--auth-secret", str(tmp_path / "secret"))
    code, ev, err = serve(s.url, timeout=60)
    assert code == 4 and "--auth-secret" in err and "authentication" in err and err.count("\n") == 1, err
    assert "Traceback" not in err


# -- the fault campaign ----------------------------------------------------------------------------


def test_binary_and_garbage_frames_are_events_not_a_reconnect_loop(sim, tmp_path):
    s = sim("--fault", "binary:1")
    code, ev, err = serve(s.url)
    assert code == 0, err
    assert "Traceback" not in err
    bad = [e for e in ev if e["event"] == "malformed"]
    assert {e.get("what") for e in bad} >= {"binary frame", "frame is not JSON"}
    assert "connection_lost" not in kinds(ev)
    assert sum(1 for e in s.events() if e["event"] == "connected") == 1


def test_reconnects_are_bounded(sim, tmp_path):
    s = sim("--fault", "drop-connection:1")
    code, ev, err = serve(s.url, "--max-reconnects", "0", "--state", str(tmp_path / "s.json"))
    assert code == 4 and "--max-reconnects 0" in err, err
    assert (tmp_path / "s.json").exists()


def test_events_are_strict_json():
    from objsearch.robot import strict_json

    assert strict_json({"score": float("inf"), "p": [1.0, float("nan")]}) == '{"score": null, "p": [1.0, null]}'
    with pytest.raises(ValueError):  # an infinite score is a malformed detection, never a hit
        rosmsg.parse_detections({"data": '{"detections": [{"class": "cup", "score": Infinity}]}'}, "std_msgs/String")


@pytest.mark.parametrize("opt,value", [("--threshold", "nan"), ("--threshold", "5"), ("--pose-timeout-s", "nan"),
                                       ("--look-s", "-1"), ("--look-s", "nan"), ("--look-s", "1e12"),
                                       ("--reconnect-timeout-s", "0"), ("--max-reconnects", "-1")])
def test_options_are_validated_before_connecting(opt, value):
    # an unreachable bridge: had the option been accepted, this would be exit 4 after a timeout
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", "ws://127.0.0.1:1", opt, value],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and opt in r.stderr, r.stderr


def test_finished_state_reports_and_foreign_or_corrupt_states_are_refused(sim, tmp_path):
    s = sim()
    state = tmp_path / "s.json"
    code, ev, err = serve(s.url, "--state", str(state))
    assert code == 0, err
    first = ev[-1]
    code, ev, err = serve("ws://127.0.0.1:1", "--state", str(state))  # no robot needed to say so
    assert code == 0, err
    assert kinds(ev) == ["found"] and ev[0]["resumed"] is True
    assert (ev[0]["x"], ev[0]["y"], ev[0]["looks"]) == (first["x"], first["y"], first["looks"])
    doc = json.loads(state.read_text())
    for change, field in [({"target": "laptop"}, "target"), ({"rooms": ["hall"]}, "world"),
                          ({"map": {**doc["map"], "sha256_16": "0" * 16}}, "map")]:
        other = tmp_path / f"{field}.json"
        other.write_text(json.dumps({**doc, **change}))
        code, ev, err = serve("ws://127.0.0.1:1", "--state", str(other))
        assert code == 1 and f"{other}: {field}:" in err and err.count("\n") == 1, err
    for text in ("{not json", json.dumps({"format": "objsearch-search-state"}),
                 json.dumps({**doc, "loop": {**doc["loop"], "prob": 3, "found": False}})):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        code, ev, err = serve("ws://127.0.0.1:1", "--state", str(bad))
        assert code == 1 and str(bad) in err and "Traceback" not in err and err.count("\n") == 1, err


# -- sim-robot ------------------------------------------------------------------------------------


def test_sim_auth_refuses_expired_and_replayed_macs(tmp_path):
    import time

    from objsearch.robot import Auth
    from objsearch.simrobot import SimRobot

    sim = SimRobot.__new__(SimRobot)
    sim.auth_secret, sim.used_macs = "0123456789abcdef", set()
    good = Auth(sim.auth_secret).message_args()
    assert sim.check_auth(good) is None
    assert sim.check_auth(good) == "replayed"
    old = Auth(sim.auth_secret).message_args()
    old["t"] -= 10  # rosauth: the request time must lie within 5 s of now
    old["mac"] = rosmsg.auth_mac(sim.auth_secret, old["client"], old["dest"], old["rand"], old["t"], old["level"], old["end"])
    assert sim.check_auth(old) == "expired"
    ended = dict(Auth(sim.auth_secret, valid_s=-1).message_args())
    assert sim.check_auth(ended) == "expired"
    assert sim.check_auth({**Auth("another secret 16").message_args()}) == "wrong MAC"
    assert abs(good["t"] - time.time()) < 5


@pytest.mark.parametrize("args,hint", [(["--keyfile", "k.pem"], "--keyfile"), (["--time-scale", "0"], "--time-scale"),
                                       (["--time-scale", "nan"], "--time-scale"), (["--time-scale", "-2"], "--time-scale")])
def test_sim_robot_refuses_bad_options(args, hint):
    r = subprocess.run(CLI + ["sim-robot", str(EXAMPLE), "--placements", str(PLACEMENTS), "--index", "0", "--port", "0", *args],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and hint in r.stderr, r.stderr


def _ws(url):
    from websockets.sync.client import connect

    return connect(url, open_timeout=10)


def _recv_until(ws, pred, n=200):
    for _ in range(n):
        doc = json.loads(ws.recv(timeout=10))
        if pred(doc):
            return doc
    raise AssertionError("no such message")


def test_sim_robot_speaks_like_rosbridge(sim):
    s = sim()
    with _ws(s.url) as ws:
        # latched /map, as map_server: the example map, 500 x 500 cells, row 0 at the bottom
        ws.send(json.dumps({"op": "subscribe", "id": "m1", "topic": "/map", "type": "nav_msgs/OccupancyGrid"}))
        m = _recv_until(ws, lambda d: d.get("topic") == "/map")["msg"]
        assert (m["info"]["width"], m["info"]["height"]) == (500, 500) and len(m["data"]) == 250000
        assert set(m["data"]) <= {-1, 0, 100}
        # a subscription with another type than the topic's: rosbridge's wording
        ws.send(json.dumps({"op": "subscribe", "id": "x", "topic": "/amcl_pose", "type": "std_msgs/String"}))
        st = _recv_until(ws, lambda d: d["op"] == "status")
        assert st["msg"] == ("subscribe: Tried to register topic /amcl_pose with type std_msgs/String but it is already "
                             "established with type geometry_msgs/PoseWithCovarianceStamped") and st["id"] == "x"
        # a published message with a field its type lacks
        ws.send(json.dumps({"op": "publish", "id": "p", "topic": "/move_base/cancel", "msg": {"id": "a", "colour": 1}}))
        st = _recv_until(ws, lambda d: d["op"] == "status")
        assert st["msg"] == "publish: Message type actionlib_msgs/GoalID does not have a field colour"
        # services: the rosapi basics, and rosbridge's error for any other
        ws.send(json.dumps({"op": "call_service", "id": "s1", "service": "/rosapi/topic_type", "args": {"topic": "/map"}}))
        r = _recv_until(ws, lambda d: d["op"] == "service_response")
        assert r["result"] is True and r["values"] == {"type": "nav_msgs/OccupancyGrid"}
        ws.send(json.dumps({"op": "call_service", "id": "s2", "service": "/rosapi/topics"}))
        r = _recv_until(ws, lambda d: d["op"] == "service_response")
        assert "/amcl_pose" in r["values"]["topics"] and len(r["values"]["types"]) == len(r["values"]["topics"])
        ws.send(json.dumps({"op": "call_service", "id": "s3", "service": "/rosapi/get_time"}))
        assert set(_recv_until(ws, lambda d: d["op"] == "service_response")["values"]["time"]) == {"secs", "nsecs"}
        ws.send(json.dumps({"op": "call_service", "id": "s4", "service": "/no/such"}))
        r = _recv_until(ws, lambda d: d["op"] == "service_response")
        assert r["result"] is False and r["values"] == "Service /no/such does not exist" and r["id"] == "s4"
        # a binary frame: a status error, and the connection stays
        ws.send(b"\x00\x01")
        assert "binary frame" in _recv_until(ws, lambda d: d["op"] == "status")["msg"]


def test_sim_robot_unsubscribe_by_id_and_goal_states(sim):
    s = sim()
    with _ws(s.url) as ws:
        for sid in ("a", "b"):
            ws.send(json.dumps({"op": "subscribe", "id": sid, "topic": "/move_base/status"}))
        ws.send(json.dumps({"op": "unsubscribe", "id": "a", "topic": "/move_base/status"}))
        _recv_until(ws, lambda d: d.get("topic") == "/move_base/status")  # "b" still gets it
        # a goal with a zero or a NaN quaternion is rejected, never executed (no NaN pose follows)
        for gid, q in (("g0", {"x": 0, "y": 0, "z": 0, "w": 0}), ("gnan", {"x": 0, "y": 0, "z": float("nan"), "w": 1})):
            goal = rosmsg.move_base_goal(gid, 5.2, -3.5, 0.0)
            goal["goal"]["target_pose"]["pose"]["orientation"] = q
            ws.send(json.dumps({"op": "publish", "topic": "/move_base/goal", "msg": goal}))  # NaN as Python writes it
            seen = []
            _recv_until(ws, lambda d: seen.extend(x["status"] for x in d["msg"]["status_list"] if x["goal_id"]["id"] == gid)
                        or rosmsg.REJECTED in seen)
        # a goal far away: PENDING, ACTIVE, then a cancel: PREEMPTING, PREEMPTED
        ws.send(json.dumps({"op": "publish", "topic": "/move_base/goal", "msg": rosmsg.move_base_goal("g1", -8.0, 2.0, 0.0)}))
        seen = []
        _recv_until(ws, lambda d: seen.extend(x["status"] for x in d["msg"]["status_list"] if x["goal_id"]["id"] == "g1")
                    or rosmsg.ACTIVE in seen)
        ws.send(json.dumps({"op": "publish", "topic": "/move_base/cancel", "msg": rosmsg.cancel_goal("g1")}))
        _recv_until(ws, lambda d: seen.extend(x["status"] for x in d["msg"]["status_list"] if x["goal_id"]["id"] == "g1")
                    or rosmsg.PREEMPTED in seen)
    order = [st for i, st in enumerate(seen) if i == 0 or seen[i - 1] != st]
    assert order == [rosmsg.PENDING, rosmsg.ACTIVE, rosmsg.PREEMPTING, rosmsg.PREEMPTED]


def _still_robot(pose_timeout_s=1.5, grace_s=0.3):
    """A RosbridgeRobot with no bridge: connected, no pose ever (amcl is quiet while the robot stands
    still), goals published to ``r.sent``."""
    from objsearch.robot import RosbridgeRobot

    r = RosbridgeRobot.__new__(RosbridgeRobot)
    r._init_state(pose_timeout_s=pose_timeout_s)
    r.STATUS_GRACE_S = grace_s
    r._on_ready()
    r.ros = type("Ros", (), {"is_connected": False})()
    r.sent = []
    r._goal_pub = type("Pub", (), {"publish": lambda self, msg: r.sent.append(msg["goal_id"]["id"])})()
    return r


def _feed(r, statuses, period_s=0.1):
    """move_base's status stream in a thread: ``statuses`` (one per period) for the goal being run."""
    import threading
    import time

    def go():
        while not r.sent:
            time.sleep(0.01)
        for st in statuses:
            time.sleep(period_s)
            r._on_status({"status_list": [{"goal_id": {"id": r.sent[0]}, "status": st}]})

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t


def test_move_base_status_keeps_a_goal_alive_and_ends_it_when_the_result_is_lost():
    """2.5 s of ACTIVE in move_base's status stream, no pose, a pose timeout of 1.5 s and a grace of
    0.3 s: the goal is alive on the status alone, sent once (move_base knows it), and it ends
    SUCCEEDED from the status stream although no result message comes."""
    from objsearch.episode import NavResult

    r = _still_robot()
    t = _feed(r, [rosmsg.ACTIVE] * 25 + [rosmsg.SUCCEEDED])
    assert r.go_to(1.0, 2.0, 0.0) is NavResult.SUCCEEDED
    t.join(5)
    assert len(r.sent) == 1


def test_no_status_and_no_pose_cancels_the_goal():
    from objsearch.robot import RobotError

    r = _still_robot(pose_timeout_s=0.4)
    with pytest.raises(RobotError, match="no pose .* and no status"):
        r.go_to(1.0, 2.0, 0.0)


def test_memory_records_a_robot_search_once_also_when_interrupted_and_resumed(sim, tmp_path):
    """serve-robot --memory: an interrupted search appends nothing, its resumed run appends it
    once when it ends, and giving the finished state again does not count it twice."""
    from objsearch import memory

    s = sim()
    state, mem = tmp_path / "s.json", tmp_path / "house.memory.jsonl"
    p = subprocess.Popen(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", s.url, "--profile", "paper",
                                "--priors", str(robot_priors()), "--state", str(state), "--memory", str(mem)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in p.stdout:
        if json.loads(line)["event"] == "goal_sent":
            p.send_signal(signal.SIGTERM)
            break
    _, err = p.communicate(timeout=20)
    assert p.returncode == 130, err
    assert memory.read(mem) == ([], [])  # interrupted: not over, nothing learned yet
    search_id = json.loads(state.read_text())["memory"]["search"]
    code, ev, err = serve(s.url, "--state", str(state), "--memory", str(mem))
    assert code == 0 and kinds(ev)[0] == "resumed", err
    assert kinds(ev)[-2:] == ["found", "remembered"]
    (rec,), warnings = memory.read(mem)
    assert warnings == [] and rec.search == search_id and rec.found and rec.target == "cup"
    assert rec.house == "small_house/world" and rec.at["room"] == "dining_room"  # placement 0: the dining table
    assert rec.shares and abs(sum(rec.shares.values()) - 1) < 1e-3
    code, ev, err = serve("ws://127.0.0.1:1", "--state", str(state), "--memory", str(mem))  # finished: no robot needed
    assert code == 0 and ev[-1]["event"] == "found"
    assert len(memory.read(mem)[0]) == 1
    # the next search of the cup starts from the memory: the dining room's table gains weight
    s2 = sim()
    code, ev, err = serve(s2.url, "--state", str(tmp_path / "s2.json"), "--memory", str(mem))
    assert code == 0, err
    saved = json.loads((tmp_path / "s2.json").read_text())["memory"]
    assert saved["search"] != search_id and saved["adjust"]["rooms"]["dining_room"] > 1
    assert len(memory.read(mem)[0]) == 2
