"""ROS message dictionaries as rosbridge carries them (JSON), and the names objsearch uses.

Plain functions building and reading the few message types the robot bridge needs:
geometry_msgs/PoseWithCovarianceStamped, move_base_msgs/MoveBaseAction*, actionlib_msgs/GoalStatus*,
std_msgs/String, vision_msgs/Detection2DArray, darknet_ros_msgs/BoundingBoxes,
nav_msgs/OccupancyGrid and visualization_msgs/MarkerArray; and for ROS 2 (rosbridge 2.x) the same
messages in their ROS 2 spelling (``pkg/msg/Type`` names, ``builtin_interfaces/Time`` stamps of
``sec``/``nanosec``, headers without ``seq``), nav2's NavigateToPose goal and action_msgs' GoalStatus
codes. The functions that differ take ``ros=1`` (the default, ROS 1 unchanged) or ``ros=2``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass

from .detector import Detection  # the one detection type; rosmsg.Detection: re-exported

# actionlib_msgs/GoalStatus
PENDING, ACTIVE, PREEMPTED, SUCCEEDED, ABORTED, REJECTED, PREEMPTING, RECALLING, RECALLED, LOST = range(10)
TERMINAL = {PREEMPTED, SUCCEEDED, ABORTED, REJECTED, RECALLED, LOST}


NAV_ACTION_TYPE = "nav2_msgs/action/NavigateToPose"
WAIT_ACTION_TYPE = "nav2_msgs/action/Wait"


class GoalStatus2:
    """action_msgs/msg/GoalStatus (ROS 2): the ``status`` of rosbridge 2.x's action_result."""

    UNKNOWN, ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = range(7)
    NAMES = ("UNKNOWN", "ACCEPTED", "EXECUTING", "CANCELING", "SUCCEEDED", "CANCELED", "ABORTED")


def ros2_type(name: str) -> str:
    """A ROS 1 type name in ROS 2's spelling: ``std_msgs/String`` -> ``std_msgs/msg/String`` (one
    already spelt so, or an action's ``pkg/action/Type``, is returned as it is)."""
    pkg, _, rest = name.partition("/")
    return name if "/" in rest or not rest else f"{pkg}/msg/{rest}"


def ros1_type(name: str) -> str:
    """``std_msgs/msg/String`` -> ``std_msgs/String``: the one spelling parse_detections reads."""
    parts = name.split("/")
    return f"{parts[0]}/{parts[2]}" if len(parts) == 3 and parts[1] == "msg" else name


@dataclass(frozen=True)
class TopicNames:
    """Topic names and frames, configurable (docs/robot.md has the table)."""

    pose: str = "/amcl_pose"
    move_base: str = "/move_base"  # action namespace: /goal, /status, /result, /feedback, /cancel
    detections: str = "/objsearch/detections"
    detections_type: str = "std_msgs/String"  # or vision_msgs/Detection2DArray, darknet_ros_msgs/BoundingBoxes
    camera: str = "/camera/rgb/image_raw/compressed"
    probability_map: str = "/objsearch/probability_map"
    markers: str = "/objsearch/viewpoints"
    frame: str = "map"
    nav_action: str = "/navigate_to_pose"  # ROS 2: nav2's NavigateToPose action
    camera_type: str = "sensor_msgs/CompressedImage"  # or sensor_msgs/Image (ROS 2 spelling on ROS 2)

    def action(self, part: str) -> str:
        return f"{self.move_base}/{part}"


def stamp(t: float | None = None, ros: int = 1) -> dict:
    """A time as ROS 1's ``{secs, nsecs}`` or ROS 2's builtin_interfaces/Time ``{sec, nanosec}``."""
    t = time.time() if t is None else t
    if ros == 2:
        return {"sec": int(t), "nanosec": int((t - int(t)) * 1e9)}
    return {"secs": int(t), "nsecs": int((t - int(t)) * 1e9)}


def header(frame="map", seq=0, t=None, ros: int = 1) -> dict:
    if ros == 2:  # std_msgs/msg/Header has no seq
        return {"stamp": stamp(t, 2), "frame_id": frame}
    return {"seq": seq, "stamp": stamp(t), "frame_id": frame}


def quaternion(yaw: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def yaw_of(q: dict) -> float:
    return math.atan2(2 * (q.get("w", 1) * q.get("z", 0) + q.get("x", 0) * q.get("y", 0)),
                      1 - 2 * (q.get("y", 0) ** 2 + q.get("z", 0) ** 2))


def pose_msg(x, y, yaw, frame="map") -> dict:
    return {"position": {"x": x, "y": y, "z": 0.0}, "orientation": quaternion(yaw)}


def amcl_pose(x, y, yaw, frame="map", seq=0, t=None, ros: int = 1) -> dict:
    return {"header": header(frame, seq, t, ros), "pose": {"pose": pose_msg(x, y, yaw), "covariance": [0.0] * 36}}


def tf_message(transforms, t=None) -> dict:
    """tf2_msgs/msg/TFMessage (ROS 2 stamps) of ``(parent, child, x, y, yaw)`` transforms."""
    return {"transforms": [{"header": header(parent, t=t, ros=2), "child_frame_id": child,
                            "transform": {"translation": {"x": x, "y": y, "z": 0.0}, "rotation": quaternion(yaw)}}
                           for parent, child, x, y, yaw in transforms]}


def navigate_to_pose_goal(x, y, yaw, frame="map", t=None) -> dict:
    """nav2_msgs/action/NavigateToPose's goal: a PoseStamped, and the default behaviour tree ('')."""
    return {"pose": {"header": header(frame, t=t, ros=2), "pose": pose_msg(x, y, yaw)}, "behavior_tree": ""}


def read_pose(msg: dict) -> tuple[float, float, float]:
    """(x, y, yaw) from a PoseWithCovarianceStamped (or PoseStamped / Pose) dictionary."""
    p = msg.get("pose", msg)
    p = p.get("pose", p)
    pos, q = p["position"], p["orientation"]
    return float(pos["x"]), float(pos["y"]), yaw_of(q)


def move_base_goal(goal_id: str, x, y, yaw, frame="map", t=None) -> dict:
    return {"header": header(frame, 0, t), "goal_id": {"stamp": stamp(t), "id": goal_id},
            "goal": {"target_pose": {"header": header(frame, 0, t), "pose": pose_msg(x, y, yaw)}}}


def cancel_goal(goal_id: str) -> dict:
    """actionlib_msgs/GoalID cancelling one goal: zero stamp, since actionlib also cancels every
    goal stamped at or before a non-zero stamp (other clients' goals too)."""
    return {"stamp": {"secs": 0, "nsecs": 0}, "id": goal_id}


def goal_status(goal_id: str, status: int, text="") -> dict:
    return {"goal_id": {"stamp": stamp(), "id": goal_id}, "status": status, "text": text}


def _score(v) -> float:
    s = float(v)
    if not math.isfinite(s):
        raise ValueError(f"detection score {v!r} is not a finite number")
    return s


def coco_names() -> tuple[str, ...]:
    """The 80 COCO class names by contiguous id (0 = person, 41 = cup): what YOLO-family ROS nodes
    put in vision_msgs' integer ids."""
    from .detector import COCO_CLASSES

    return COCO_CLASSES


def parse_detections(msg: dict, msg_type: str, class_names: list[str] | None = None) -> list[Detection]:
    """Detections from std_msgs/String (JSON), vision_msgs/Detection2DArray or darknet BoundingBoxes.

    vision_msgs carries integer class ids: ``class_names`` maps them (COCO's by default; an id
    outside the list stays its number). Raises ValueError on a malformed message or a score that
    is not a finite number.
    """
    msg_type = ros1_type(msg_type)
    if msg_type == "std_msgs/String":
        doc = json.loads(msg["data"])
        items = doc.get("detections", doc) if isinstance(doc, dict) else doc
        return [Detection(str(d["class"]), _score(d.get("score", 1.0)), tuple(d.get("box", ()))) for d in items]
    if msg_type == "vision_msgs/Detection2DArray":
        names = coco_names() if class_names is None else class_names
        out = []
        for det in msg["detections"]:
            for hyp in det.get("results", []):
                # vision_msgs 3+ (ROS 2): ObjectHypothesisWithPose{hypothesis{class_id, score}, pose}
                h = hyp.get("hypothesis", hyp) if isinstance(hyp.get("hypothesis"), dict) else hyp
                cid = h["class_id"] if "class_id" in h else h.get("id")
                if isinstance(cid, str) and not cid.lstrip("-").isdigit():
                    name = cid  # vision_msgs 3+ (ROS 2) carries class names as strings
                else:
                    i = int(cid)
                    name = names[i] if 0 <= i < len(names) else str(i)
                out.append(Detection(name, _score(h.get("score", 0.0))))
        return out
    if msg_type == "darknet_ros_msgs/BoundingBoxes":
        return [Detection(str(b["Class"]), _score(b.get("probability", 0.0)),
                          (b.get("xmin"), b.get("ymin"), b.get("xmax"), b.get("ymax"))) for b in msg["bounding_boxes"]]
    raise ValueError(f"unsupported detection type {msg_type}")


def detections_msg(dets: list[Detection], msg_type="std_msgs/String", class_names=None) -> dict:
    """A detector's message; the ROS 2 spelling ``vision_msgs/msg/Detection2DArray`` is vision_msgs
    4's (class names as strings in ``results[].hypothesis.class_id``, or ids as strings of digits
    when ``class_names`` is given)."""
    if msg_type == "vision_msgs/msg/Detection2DArray":
        def cid(name):
            return str(class_names.index(name)) if class_names and name in class_names else name

        return {"header": header(ros=2), "detections": [
            {"header": header(ros=2), "id": "",
             "results": [{"hypothesis": {"class_id": cid(d.cls), "score": d.score},
                          "pose": {"pose": pose_msg(0.0, 0.0, 0.0), "covariance": [0.0] * 36}}],
             "bbox": {"center": {"position": {"x": 320.0, "y": 240.0}, "theta": 0.0}, "size_x": 50.0, "size_y": 50.0}}
            for d in dets]}
    msg_type = ros1_type(msg_type)
    if msg_type == "std_msgs/String":
        return {"data": json.dumps({"detections": [{"class": d.cls, "score": d.score, "box": list(d.box)} for d in dets]})}
    if msg_type == "vision_msgs/Detection2DArray":
        ids = {n: i for i, n in enumerate(coco_names() if class_names is None else class_names)}
        return {"header": header(), "detections": [{"header": header(), "results": [{"id": ids.get(d.cls, -1), "score": d.score}],
                                                    "bbox": {"center": {"x": 320.0, "y": 240.0, "theta": 0.0}, "size_x": 50.0, "size_y": 50.0}}
                                                   for d in dets]}
    if msg_type == "darknet_ros_msgs/BoundingBoxes":
        return {"header": header(), "image_header": header(), "bounding_boxes": [
            {"probability": d.score, "xmin": 300, "ymin": 220, "xmax": 340, "ymax": 260, "id": 0, "Class": d.cls} for d in dets]}
    raise ValueError(f"unsupported detection type {msg_type}")


#: sensor_msgs/msg/Image encodings the in-process detector reads: channels, and whether they are RGB
_ENCODINGS = {"bgr8": (3, False), "rgb8": (3, True), "mono8": (1, False), "bgra8": (4, False), "rgba8": (4, True)}


def raw_image_bgr(msg: dict, max_bytes: int):
    """A sensor_msgs/msg/Image (rosbridge sends its uint8[] data as base64) as a BGR array of shape
    (height, width, 3). Raises ValueError naming the field when the encoding is not one of
    ``_ENCODINGS``, the sizes disagree with the data, or the image is above ``max_bytes``."""
    import base64

    import numpy as np

    enc = str(msg.get("encoding", ""))
    if enc not in _ENCODINGS:
        raise ValueError(f"camera frame: encoding {enc[:40]!r} not one of {', '.join(_ENCODINGS)}")
    ch, rgb = _ENCODINGS[enc]
    h, w, step = int(msg["height"]), int(msg["width"]), int(msg["step"])
    if h <= 0 or w <= 0 or step < w * ch or h * step > max_bytes:
        raise ValueError(f"camera frame: height {h}, width {w}, step {step}: not an image up to {max_bytes} bytes")
    data = msg["data"]
    if isinstance(data, str):
        if len(data) > max_bytes * 4 // 3 + 4:
            raise ValueError("camera frame: data above the size limit")
        raw = base64.b64decode(data)
    else:
        raw = bytes(data)
    if len(raw) < h * step:
        raise ValueError(f"camera frame: data: {len(raw)} bytes, height x step needs {h * step}")
    img = np.frombuffer(raw[:h * step], np.uint8).reshape(h, step)[:, :w * ch].reshape(h, w, ch)
    if ch == 1:
        return np.repeat(img, 3, axis=2)
    img = img[:, :, :3]
    return np.ascontiguousarray(img[:, :, ::-1] if rgb else img)


def _map_info(info, t=None, ros=1) -> dict:
    return {"map_load_time": stamp(t, ros), "resolution": info.resolution, "width": info.width, "height": info.height,
            "origin": {"position": {"x": info.origin_x, "y": info.origin_y, "z": 0.0}, "orientation": quaternion(info.origin_yaw)}}


def occupancy_grid(values, info, frame="map", t=None, ros: int = 1) -> dict:
    """nav_msgs/OccupancyGrid of a probability map scaled to 0..100 (row 0 = bottom, ROS order)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    top = v.max() if v.size and v.max() > 0 else 1.0
    data = np.rint(100 * v / top).astype(np.int16)
    data[v <= 0] = 0
    return {"header": header(frame, 0, t, ros),
            "info": _map_info(info, t, ros),
            "data": data[::-1].ravel().tolist()}


def map_grid(data, info, frame="map", t=None, ros: int = 1) -> dict:
    """nav_msgs/OccupancyGrid of a map as map_server publishes it (0 free, 100 occupied, -1 unknown;
    ``data`` in image order, row 0 at the top: ROS's row 0 is the bottom)."""
    import numpy as np

    d = np.asarray(data, dtype=np.int8)
    return {"header": header(frame, 0, t, ros),
            "info": _map_info(info, t, ros),
            "data": d[::-1].ravel().tolist()}


def marker_array(viewpoints, best_id=None, segments=(), d_max=3.5, frame="map", ros: int = 1) -> dict:
    """visualization_msgs/MarkerArray: a sphere per viewpoint, an arrow per best segment."""
    markers = [{"header": header(frame, ros=ros), "ns": "objsearch", "id": 0, "type": 7, "action": 3}]  # DELETEALL first
    for i, v in enumerate(viewpoints, 1):
        best = v.id == best_id
        markers.append({"header": header(frame, ros=ros), "ns": "viewpoints", "id": i, "type": 2, "action": 0,
                        "pose": pose_msg(v.x, v.y, 0.0), "scale": {"x": 0.2, "y": 0.2, "z": 0.2},
                        "color": {"r": 0.0, "g": 0.9 if best else 0.6, "b": 1.0, "a": 1.0 if best else 0.6}})
    for j, s in enumerate(segments):
        v = next((v for v in viewpoints if v.id == best_id), None)
        if v is None:
            break
        markers.append({"header": header(frame, ros=ros), "ns": "segments", "id": 1000 + j, "type": 0, "action": 0,
                        "pose": pose_msg(v.x, v.y, s.yaw), "scale": {"x": d_max, "y": 0.05, "z": 0.05},
                        "color": {"r": 1.0, "g": 0.5, "b": 0.0, "a": 0.8}})
    return {"markers": markers}


def auth_mac(secret: str, client: str, dest: str, rand: str, t: int, level: str, end: int) -> str:
    """rosauth's MAC: sha512 of secret + client + dest + rand + t + level + end (seconds as integers)."""
    import hashlib

    return hashlib.sha512(f"{secret}{client}{dest}{rand}{int(t)}{level}{int(end)}".encode()).hexdigest()
