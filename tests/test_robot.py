"""serve-robot against sim-robot end to end, over real websockets on 127.0.0.1, with faults."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from objsearch import rosmsg

from .conftest import EXAMPLE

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
    r = subprocess.run(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", url, "--look-s", "0.6", *args],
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
    code, ev, err = serve(s.url, "--selection", "rate", "--state", str(tmp_path / "state.json"))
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
    p = subprocess.Popen(CLI + ["serve-robot", str(EXAMPLE), "--target", "cup", "--bridge", s.url, "--state", str(state)],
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
    code, ev, err = serve(s.url, "--look-s", "0.05", "--coverage", "0.5", timeout=240)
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

    from .test_detector import FixedYolo, v8_tensor

    onnx = tmp_path / "v8.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(FixedYolo(v8_tensor()).eval(), torch.zeros(1, 3, 640, 640), str(onnx), dynamo=False)
    s = sim("--camera", "--p-detect", "0")  # the topic detector never fires: only the model can find the cup
    code, ev, err = serve(s.url, "--detector", f"model:{onnx}")
    assert code == 0, err
    assert kinds(ev)[-2:] == ["detected", "found"] and ev[-2]["score"] == pytest.approx(0.9, abs=1e-5)


@pytest.mark.skipif(not __import__("shutil").which("openssl"), reason="needs openssl to make a test certificate")
def test_wss_with_tls(sim, tmp_path):
    key, cert = tmp_path / "key.pem", tmp_path / "cert.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
                    "-days", "1", "-subj", "/CN=127.0.0.1"], check=True, capture_output=True)
    s = sim("--certfile", str(cert), "--keyfile", str(key))
    assert s.url.startswith("wss://")
    code, ev, err = serve(s.url)
    assert code == 0, err
    assert kinds(ev)[-1] == "found"
