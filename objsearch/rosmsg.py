"""ROS 1 message dictionaries as rosbridge carries them (JSON), and the names objsearch uses.

Plain functions building and reading the few message types the robot bridge needs:
geometry_msgs/PoseWithCovarianceStamped, move_base_msgs/MoveBaseAction*, actionlib_msgs/GoalStatus*,
std_msgs/String, vision_msgs/Detection2DArray, darknet_ros_msgs/BoundingBoxes,
nav_msgs/OccupancyGrid and visualization_msgs/MarkerArray.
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

    def action(self, part: str) -> str:
        return f"{self.move_base}/{part}"


def stamp(t: float | None = None) -> dict:
    t = time.time() if t is None else t
    return {"secs": int(t), "nsecs": int((t - int(t)) * 1e9)}


def header(frame="map", seq=0, t=None) -> dict:
    return {"seq": seq, "stamp": stamp(t), "frame_id": frame}


def quaternion(yaw: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def yaw_of(q: dict) -> float:
    return math.atan2(2 * (q.get("w", 1) * q.get("z", 0) + q.get("x", 0) * q.get("y", 0)),
                      1 - 2 * (q.get("y", 0) ** 2 + q.get("z", 0) ** 2))


def pose_msg(x, y, yaw, frame="map") -> dict:
    return {"position": {"x": x, "y": y, "z": 0.0}, "orientation": quaternion(yaw)}


def amcl_pose(x, y, yaw, frame="map", seq=0, t=None) -> dict:
    return {"header": header(frame, seq, t), "pose": {"pose": pose_msg(x, y, yaw), "covariance": [0.0] * 36}}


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
    if msg_type == "std_msgs/String":
        doc = json.loads(msg["data"])
        items = doc.get("detections", doc) if isinstance(doc, dict) else doc
        return [Detection(str(d["class"]), _score(d.get("score", 1.0)), tuple(d.get("box", ()))) for d in items]
    if msg_type == "vision_msgs/Detection2DArray":
        names = coco_names() if class_names is None else class_names
        out = []
        for det in msg["detections"]:
            for hyp in det.get("results", []):
                cid = hyp.get("id")
                if isinstance(cid, str) and not cid.lstrip("-").isdigit():
                    name = cid  # vision_msgs 3+ (ROS 2) carries class names as strings
                else:
                    i = int(cid)
                    name = names[i] if 0 <= i < len(names) else str(i)
                out.append(Detection(name, _score(hyp.get("score", 0.0))))
        return out
    if msg_type == "darknet_ros_msgs/BoundingBoxes":
        return [Detection(str(b["Class"]), _score(b.get("probability", 0.0)),
                          (b.get("xmin"), b.get("ymin"), b.get("xmax"), b.get("ymax"))) for b in msg["bounding_boxes"]]
    raise ValueError(f"unsupported detection type {msg_type}")


def detections_msg(dets: list[Detection], msg_type="std_msgs/String", class_names=None) -> dict:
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


def _map_info(info, t=None) -> dict:
    return {"map_load_time": stamp(t), "resolution": info.resolution, "width": info.width, "height": info.height,
            "origin": {"position": {"x": info.origin_x, "y": info.origin_y, "z": 0.0}, "orientation": quaternion(info.origin_yaw)}}


def occupancy_grid(values, info, frame="map", t=None) -> dict:
    """nav_msgs/OccupancyGrid of a probability map scaled to 0..100 (row 0 = bottom, ROS order)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    top = v.max() if v.size and v.max() > 0 else 1.0
    data = np.rint(100 * v / top).astype(np.int16)
    data[v <= 0] = 0
    return {"header": header(frame, 0, t),
            "info": _map_info(info, t),
            "data": data[::-1].ravel().tolist()}


def map_grid(data, info, frame="map", t=None) -> dict:
    """nav_msgs/OccupancyGrid of a map as map_server publishes it (0 free, 100 occupied, -1 unknown;
    ``data`` in image order, row 0 at the top: ROS's row 0 is the bottom)."""
    import numpy as np

    d = np.asarray(data, dtype=np.int8)
    return {"header": header(frame, 0, t),
            "info": _map_info(info, t),
            "data": d[::-1].ravel().tolist()}


def marker_array(viewpoints, best_id=None, segments=(), d_max=3.5, frame="map") -> dict:
    """visualization_msgs/MarkerArray: a sphere per viewpoint, an arrow per best segment."""
    markers = [{"header": header(frame), "ns": "objsearch", "id": 0, "type": 7, "action": 3}]  # DELETEALL first
    for i, v in enumerate(viewpoints, 1):
        best = v.id == best_id
        markers.append({"header": header(frame), "ns": "viewpoints", "id": i, "type": 2, "action": 0,
                        "pose": pose_msg(v.x, v.y, 0.0), "scale": {"x": 0.2, "y": 0.2, "z": 0.2},
                        "color": {"r": 0.0, "g": 0.9 if best else 0.6, "b": 1.0, "a": 1.0 if best else 0.6}})
    for j, s in enumerate(segments):
        v = next((v for v in viewpoints if v.id == best_id), None)
        if v is None:
            break
        markers.append({"header": header(frame), "ns": "segments", "id": 1000 + j, "type": 0, "action": 0,
                        "pose": pose_msg(v.x, v.y, s.yaw), "scale": {"x": d_max, "y": 0.05, "z": 0.05},
                        "color": {"r": 1.0, "g": 0.5, "b": 0.0, "a": 0.8}})
    return {"markers": markers}


def auth_mac(secret: str, client: str, dest: str, rand: str, t: int, level: str, end: int) -> str:
    """rosauth's MAC: sha512 of secret + client + dest + rand + t + level + end (seconds as integers)."""
    import hashlib

    return hashlib.sha512(f"{secret}{client}{dest}{rand}{int(t)}{level}{int(end)}".encode()).hexdigest()
