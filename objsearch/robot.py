"""The robot bridge: drive a ROS 1 robot (TurtleBot 2 with amcl and move_base) over rosbridge with
roslibpy, and run the search loop on it (``objsearch serve-robot``).

One connection per process (roslibpy's Twisted reactor cannot restart), blocking calls with
timeouts that raise, outcomes as enums, teardown in ``finally``.
"""

from __future__ import annotations

import base64
import json
import math
import os
import signal
import threading
import time
import uuid
from dataclasses import dataclass
from enum import Enum, IntEnum
from urllib.parse import urlparse

from . import rosmsg
from .errors import InputError, ObjsearchError


class RobotError(ObjsearchError, RuntimeError):
    """The robot or its bridge failed: no connection, refused authentication, no pose."""


class NavResult(Enum):
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"
    REJECTED = "rejected"
    PREEMPTED = "preempted"
    LOST = "lost"


class Exit(IntEnum):
    """serve-robot's exit codes (docs/robot.md)."""

    FOUND = 0
    ERROR = 1
    USAGE = 2
    NOT_FOUND = 3
    ROBOT_FAILURE = 4
    INTERRUPTED = 130


_STATUS = {rosmsg.SUCCEEDED: NavResult.SUCCEEDED, rosmsg.ABORTED: NavResult.ABORTED, rosmsg.REJECTED: NavResult.REJECTED,
           rosmsg.PREEMPTED: NavResult.PREEMPTED, rosmsg.RECALLED: NavResult.PREEMPTED, rosmsg.LOST: NavResult.LOST}


class Interrupted(Exception):
    def __init__(self, signum):
        self.signum = signum


@dataclass
class Auth:
    """rosauth credentials: the MAC is computed from a shared secret (read from a file)."""

    secret: str
    client: str = "127.0.0.1"
    dest: str = "127.0.0.1"
    level: str = "user"
    valid_s: int = 3600

    @classmethod
    def from_file(cls, path, **kw):
        try:
            secret = open(path, encoding="utf-8").read().strip()
        except OSError as exc:
            raise InputError(f"{path}: cannot read the rosauth secret ({exc.strerror})") from None
        if not secret:
            raise InputError(f"{path}: the rosauth secret file is empty")
        return cls(secret, **kw)

    def message_args(self) -> dict:
        t = int(time.time())
        rand = uuid.uuid4().hex
        end = t + self.valid_s
        mac = rosmsg.auth_mac(self.secret, self.client, self.dest, rand, t, self.level, end)
        return {"mac": mac, "client": self.client, "dest": self.dest, "rand": rand, "t": t, "level": self.level, "end": end}


class RosbridgeRobot:
    """amcl pose, move_base goals and detections over one rosbridge connection (roslibpy)."""

    def __init__(self, url: str, topics: rosmsg.TopicNames | None = None, auth: Auth | None = None,
                 connect_timeout_s=10.0, reconnect_timeout_s=30.0, pose_timeout_s=15.0, on_event=None,
                 class_names=None):
        import roslibpy
        from roslibpy.comm import comm_autobahn

        u = urlparse(url)
        if u.scheme not in ("ws", "wss") or not u.hostname:
            raise InputError(f"--bridge: expected ws://HOST:PORT or wss://HOST:PORT, got {url!r}")
        self.topics = topics or rosmsg.TopicNames()
        self.on_event = on_event or (lambda kind, **kw: None)
        self.reconnect_timeout_s = reconnect_timeout_s
        self.pose_timeout_s = pose_timeout_s
        self.class_names = class_names
        self._lock = threading.Condition()
        self._pose = None
        self._pose_t = 0.0
        self._results: dict = {}
        self._detections: list = []
        self._image = None
        self._connected = False
        self._closing = False
        self._closed_by_server = 0
        self.malformed = 0
        self.active_goal: str | None = None
        self._goal_seq = 0
        # reconnect quickly: roslibpy's factory backs off from initialDelay up to maxDelay
        comm_autobahn.AutobahnRosBridgeClientFactory.set_initial_delay(0.5)
        comm_autobahn.AutobahnRosBridgeClientFactory.set_max_delay(4.0)
        self.ros = roslibpy.Ros(u.hostname, u.port or 9090, is_secure=u.scheme == "wss")
        self.ros.on("close", self._on_close)
        self.ros.on("ready", self._on_ready)
        if auth is not None:
            self.ros.on("ready", lambda *a: self.ros.send_on_ready(roslibpy.Message({"op": "auth", **auth.message_args()})))
        try:
            self.ros.run(timeout=connect_timeout_s)
        except Exception as exc:  # roslibpy raises RosTimeoutError (or Twisted errors) when nothing answers
            raise RobotError(f"cannot connect to rosbridge at {url} within {connect_timeout_s:g} s ({type(exc).__name__})") from None
        T = roslibpy.Topic
        tp = self.topics
        self._pose_sub = T(self.ros, tp.pose, "geometry_msgs/PoseWithCovarianceStamped")
        self._pose_sub.subscribe(self._on_pose)
        self._result_sub = T(self.ros, tp.action("result"), "move_base_msgs/MoveBaseActionResult")
        self._result_sub.subscribe(self._on_result)
        self._det_sub = T(self.ros, tp.detections, tp.detections_type)
        self._det_sub.subscribe(self._on_detections)
        self._goal_pub = T(self.ros, tp.action("goal"), "move_base_msgs/MoveBaseActionGoal")
        self._cancel_pub = T(self.ros, tp.action("cancel"), "actionlib_msgs/GoalID")
        self._map_pub = T(self.ros, tp.probability_map, "nav_msgs/OccupancyGrid", latch=True)
        self._marker_pub = T(self.ros, tp.markers, "visualization_msgs/MarkerArray")
        for t in (self._goal_pub, self._cancel_pub, self._map_pub, self._marker_pub):
            t.advertise()
        self._camera_sub = None
        if auth is not None:
            time.sleep(0.5)  # a refused MAC closes the connection at once
            if self._closed_by_server or not self.ros.is_connected:
                self.close()
                raise RobotError(f"rosbridge at {url} refused the authentication (wrong secret?)")

    # -- callbacks (roslibpy's thread) --------------------------------------------------------

    def _on_ready(self, *a):
        with self._lock:
            was = self._connected
            self._connected = True
            self._lock.notify_all()
        if not was and self._goal_seq:
            self.on_event("reconnected")

    def _on_close(self, *a):
        with self._lock:
            self._connected = False
            self._closed_by_server += 1
            self._lock.notify_all()
        if not self._closing:
            self.on_event("connection_lost")

    def _on_pose(self, msg):
        try:
            pose = rosmsg.read_pose(msg)
            if not all(math.isfinite(v) for v in pose):
                raise ValueError
        except (KeyError, TypeError, ValueError, AttributeError):
            self.malformed += 1
            self.on_event("malformed", topic=self.topics.pose)
            return
        with self._lock:
            self._pose, self._pose_t = pose, time.monotonic()
            self._lock.notify_all()

    def _on_result(self, msg):
        try:
            gid = msg["status"]["goal_id"]["id"]
            status = int(msg["status"]["status"])
        except (KeyError, TypeError, ValueError):
            self.malformed += 1
            self.on_event("malformed", topic=self.topics.action("result"))
            return
        with self._lock:
            self._results[gid] = status
            self._lock.notify_all()

    def _on_detections(self, msg):
        try:
            dets = rosmsg.parse_detections(msg, self.topics.detections_type, self.class_names)
        except (KeyError, TypeError, ValueError, AttributeError):
            self.malformed += 1
            self.on_event("malformed", topic=self.topics.detections)
            return
        with self._lock:
            self._detections.append((time.monotonic(), dets))
            del self._detections[:-200]

    def _on_image(self, msg):
        with self._lock:
            self._image = msg

    # -- blocking calls ----------------------------------------------------------------------

    def pose(self, timeout_s: float | None = None) -> tuple[float, float, float]:
        """The latest pose; waits up to ``timeout_s`` for a first one, then raises RobotError."""
        timeout_s = self.pose_timeout_s if timeout_s is None else timeout_s
        with self._lock:
            if not self._lock.wait_for(lambda: self._pose is not None, timeout=timeout_s):
                raise RobotError(f"no pose on {self.topics.pose} within {timeout_s:g} s")
            return self._pose

    def _wait_connected(self):
        with self._lock:
            if not self._lock.wait_for(lambda: self._connected, timeout=self.reconnect_timeout_s):
                raise RobotError(f"rosbridge connection lost and not back within {self.reconnect_timeout_s:g} s")

    def go_to(self, x: float, y: float, yaw: float) -> NavResult:
        """Send a move_base goal and wait for its result.

        A lost connection is waited out (roslibpy reconnects with back-off) and the goal re-sent;
        no pose for ``pose_timeout_s`` while the goal is active cancels it and raises RobotError.
        """
        import roslibpy

        while True:
            self._wait_connected()
            self._goal_seq += 1
            gid = f"objsearch-{os.getpid()}-{self._goal_seq}"
            with self._lock:
                self.active_goal = gid
                start_pose_t = self._pose_t
            self._goal_pub.publish(roslibpy.Message(rosmsg.move_base_goal(gid, x, y, yaw, self.topics.frame)))
            self.on_event("goal_sent", goal_id=gid, x=x, y=y, yaw=yaw)
            t_sent = time.monotonic()
            with self._lock:
                while True:
                    if gid in self._results:
                        status = self._results.pop(gid)
                        self.active_goal = None
                        return _STATUS.get(status, NavResult.LOST)
                    if not self._connected:
                        break  # re-send after reconnecting
                    last = max(self._pose_t, start_pose_t, t_sent)
                    if time.monotonic() - last > self.pose_timeout_s:
                        self.active_goal = None
                        self._lock.release()
                        try:
                            self.cancel(gid)
                        finally:
                            self._lock.acquire()
                        raise RobotError(f"no pose on {self.topics.pose} for {self.pose_timeout_s:g} s during a goal: canceled it")
                    self._lock.wait(timeout=0.1)
            self.on_event("goal_interrupted", goal_id=gid)

    def cancel(self, goal_id: str | None = None) -> None:
        import roslibpy

        gid = goal_id or self.active_goal
        if gid is None or not self.ros.is_connected:
            return
        self._cancel_pub.publish(roslibpy.Message({"stamp": rosmsg.stamp(), "id": gid}))
        self.on_event("goal_canceled", goal_id=gid)
        time.sleep(0.2)  # let the message leave before a teardown

    def detections(self, window_s: float) -> list:
        """Every detection received during the next ``window_s`` seconds."""
        t0 = time.monotonic()
        time.sleep(window_s)
        with self._lock:
            return [d for t, ds in self._detections if t >= t0 for d in ds]

    def subscribe_camera(self):
        import roslibpy

        self._camera_sub = roslibpy.Topic(self.ros, self.topics.camera, "sensor_msgs/CompressedImage")
        self._camera_sub.subscribe(self._on_image)

    def latest_image(self):
        """The latest camera frame as a BGR array (sensor_msgs/CompressedImage, JPEG or PNG), or None."""
        import cv2
        import numpy as np

        with self._lock:
            msg = self._image
        if msg is None:
            return None
        try:
            data = base64.b64decode(msg["data"])
        except (KeyError, TypeError, ValueError):
            self.malformed += 1
            return None
        return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)

    def publish_map(self, msg):
        import roslibpy

        self._map_pub.publish(roslibpy.Message(msg))

    def publish_markers(self, msg):
        import roslibpy

        self._marker_pub.publish(roslibpy.Message(msg))

    def close(self):
        self._closing = True
        try:
            self.ros.close()
        except Exception:
            pass
        try:
            self.ros.terminate()
        except Exception:
            pass


# ---------------------------------------------------------------------------------------------


def save_state(path, loop, extra) -> None:
    from .fileio import atomic_text

    with atomic_text(path) as fh:
        json.dump({"format": "objsearch-search-state", "loop": loop.state(), **extra}, fh)


def load_state(path) -> dict:
    try:
        doc = json.loads(open(path, encoding="utf-8").read())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a readable search state ({exc})") from None
    if doc.get("format") != "objsearch-search-state":
        raise InputError(f"{path}: format: not an objsearch search state")
    return doc


def serve(world, priors, target, config, robot, emit, state_path=None, look_s=1.0, threshold=0.5,
          detect_fn=None, seed=0, on_update=None, timing=None) -> Exit:
    """Run a whole search on a robot; returns the outcome. ``emit(kind, **fields)`` gets every event.

    ``robot`` offers ``pose()``, ``go_to()``, ``detections()``, ``cancel()``, ``publish_map()`` and
    ``publish_markers()`` (:class:`RosbridgeRobot`, or a test double). ``detect_fn(robot)``, when
    given, replaces topic detections (the in-process detector on camera images). ``on_update(loop,
    path, viewpoint, segment, detected)`` is called after every look (live plots). ``timing``: the
    robot's :class:`~objsearch.search.RobotModel` (speeds, time per look) for the ``rate`` selection.
    """
    from .probmap import build_probmap
    from .search import SearchLoop

    loop = SearchLoop(world, priors, target, config, rng=seed, robot=timing)
    if state_path and os.path.exists(state_path):
        doc = load_state(state_path)
        if doc.get("target") != target:
            raise InputError(f"{state_path}: the saved search is for {doc.get('target')!r}, not {target!r}")
        loop.restore(doc["loop"])
        emit("resumed", looks=loop.s.looks, room=loop.room)

    def checkpoint():
        if state_path:
            save_state(state_path, loop, {"target": target, "world": str(world.path)})

    def handler(signum, frame):
        raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        try:
            house, _ = build_probmap(world, priors, target, all_rooms=True, sigma_m=config.sigma_m,
                                     background_scale=config.background_scale, calibration=config.calibration)
            robot.publish_map(rosmsg.occupancy_grid(house.values, world.map.info))
        except Exception:  # visualisation must never stop a search
            pass
        standable = world.standable()
        path = []

        def update(v, seg, detected):
            if on_update is not None:
                try:
                    on_update(loop, path, v, seg, detected)
                except Exception:  # a plot must never stop a search
                    pass

        t0 = time.monotonic()  # max_time_s counts the wall-clock time of this run (not of earlier runs resumed)
        while True:
            x, y, yaw = robot.pose()
            path.append((x, y))
            done_before = set(loop.rooms_done())
            step = loop.plan(x, y, yaw, elapsed_s=time.monotonic() - t0)
            for room in loop.rooms_done():
                if room not in done_before:
                    emit("room_covered", room=room, coverage=round(loop.coverage(room), 4))
            if step is None:
                break
            v = step.viewpoint
            emit("planned", room=step.room, viewpoint=v.id, x=v.x, y=v.y, p=v.p,
                 segments=[{"q": s.q, "yaw": round(s.yaw, 6), "p": s.p} for s in step.segments])
            try:
                robot.publish_markers(rosmsg.marker_array([v], v.id, step.segments, config.sensor.d_max_m))
            except Exception:
                pass
            if not standable[v.row, v.col]:  # never send a goal outside the map's free space
                emit("skipped", viewpoint=v.id, reason="not in free space")
                loop.block(v.x, v.y)
                continue
            for seg in step.segments:
                result = robot.go_to(v.x, v.y, seg.yaw)
                if result is not NavResult.SUCCEEDED:
                    emit("unreachable", viewpoint=v.id, x=v.x, y=v.y, result=result.value)
                    loop.block(v.x, v.y)
                    checkpoint()
                    break
                emit("reached", viewpoint=v.id, segment=seg.q, yaw=round(seg.yaw, 6))
                path.append((v.x, v.y))
                if detect_fn is not None:
                    dets = detect_fn(robot)
                else:
                    dets = robot.detections(look_s)
                hits = [d for d in dets if d.cls == target and d.score >= threshold]
                emit("looked", viewpoint=v.id, segment=seg.q, detections=len(dets), detected=bool(hits))
                if hits:
                    loop.looked(step, seg, True)
                    checkpoint()
                    update(v, seg, True)
                    best = max(hits, key=lambda d: d.score)
                    emit("detected", cls=best.cls, score=round(best.score, 4))
                    emit("found", x=v.x, y=v.y, yaw=round(seg.yaw, 6), looks=loop.s.looks)
                    return Exit.FOUND
                loop.looked(step, seg, False)
                emit("updated", room=step.room, coverage=round(loop.coverage(step.room), 4))
                checkpoint()
                update(v, seg, False)
        emit("gave_up", rooms=loop.s.rooms_searched, looks=loop.s.looks)
        return Exit.NOT_FOUND
    except Interrupted as exc:
        robot.cancel()
        checkpoint()
        emit("interrupted", signal=signal.Signals(exc.signum).name, state=state_path)
        return Exit.INTERRUPTED
    except RobotError:
        try:
            robot.cancel()
        finally:
            checkpoint()
        raise
    finally:
        for s, h in old.items():
            signal.signal(s, h)
