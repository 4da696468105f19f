"""sim-robot: the simulator behind a rosbridge v2 websocket, with a TurtleBot 2's topics.

It offers what amcl, move_base and a detector node offer on a real robot: ``/amcl_pose``
(PoseWithCovarianceStamped, latched, published while moving), the move_base action topics
(``/move_base/goal``, ``/status``, ``/feedback``, ``/result``, ``/cancel``) with realistic timing
on the simulated clock (``time_scale`` times faster than real time), and detections of the hidden
target whenever it is in view, and map_server's latched ``/map``. Only the rosbridge operations a
client needs are implemented: ``subscribe``/``unsubscribe`` (by id), ``advertise``,
``unadvertise``, ``publish`` (types checked as rosbridge checks them, with its wording), ``auth``
(rosauth's MAC and time checks) and ``call_service`` (the rosapi basics; any other service gets
rosbridge's error). Faults can be injected for tests.

With ``ros=2`` it is a ROS 2 robot with nav2 behind rosbridge 2.x instead: ROS 2 type names
(``pkg/msg/Type``) and stamps, ``/tf`` (map → odom → base_footprint), nav2's NavigateToPose action
on ``topics.nav_action`` and its Wait behaviour on ``/wait`` over the protocol's action operations
(``send_action_goal``, ``cancel_action_goal``; ``action_feedback``, ``action_result`` with
action_msgs/GoalStatus codes), and no rosauth. ``goal_mode`` picks how rosbridge 2.1.0 runs goals:
``blocking`` (its default, ``send_action_goals_in_new_thread:=false``: a goal holds its connection,
so whatever the client sends after it on that connection, a cancel too, waits until the goal ends)
or ``threaded``. In both, as in 2.1.0, a rejected goal is never answered (and in ``blocking`` mode
its connection then processes nothing more), and ``cancel_action_goal`` finds a goal by its id
among every connection's goals (2.1.0 keeps them in one table).
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import time
from dataclasses import dataclass, field

import numpy as np

from . import rosmsg
from .mapio import world_to_cell
from .viewpoints import DEFAULT_ROBOT_RADIUS_M
from .search import passable_grid
from .simulation import Placement, RobotModel, descend, target_visible
from .paths import geodesic_distance
from .visibility import SensorModel, wrap_angle


OPS = {"auth", "subscribe", "unsubscribe", "advertise", "unadvertise", "publish", "call_service", "set_level"}
OPS2 = (OPS - {"auth"}) | {"send_action_goal", "cancel_action_goal"}
NAV_ACTION_TYPE, WAIT_ACTION_TYPE = rosmsg.NAV_ACTION_TYPE, rosmsg.WAIT_ACTION_TYPE
# nav2_msgs/action/ComputePathToPose's codes, which NavigateToPose's result carries on a failure
NO_VALID_PATH, GOAL_OCCUPIED = 208, 206
G2 = rosmsg.GoalStatus2
# rosbridge_library/internal/topics.py's wording (topic, new type, established type)
TYPE_CONFLICT = "Tried to register topic %s with type %s but it is already established with type %s"

# The fields of the messages clients publish to sim-robot (rosbridge refuses a field the type lacks).
_HEADER = {"seq": None, "stamp": None, "frame_id": None}
_POSE = {"position": {"x": None, "y": None, "z": None}, "orientation": {"x": None, "y": None, "z": None, "w": None}}
_FIELDS = {
    "move_base_msgs/MoveBaseActionGoal": {"header": _HEADER, "goal_id": {"stamp": None, "id": None},
                                          "goal": {"target_pose": {"header": _HEADER, "pose": _POSE}}},
    "actionlib_msgs/GoalID": {"stamp": None, "id": None},
}
KNOWN_TYPES = {"geometry_msgs/PoseWithCovarianceStamped", "nav_msgs/OccupancyGrid", "actionlib_msgs/GoalStatusArray",
               "move_base_msgs/MoveBaseActionFeedback", "move_base_msgs/MoveBaseActionResult",
               "move_base_msgs/MoveBaseActionGoal", "actionlib_msgs/GoalID", "std_msgs/String",
               "vision_msgs/Detection2DArray", "darknet_ros_msgs/BoundingBoxes", "sensor_msgs/CompressedImage",
               "visualization_msgs/MarkerArray", "tf2_msgs/TFMessage"}


def unknown_field(msg, msg_type, fields=None, path=()):
    """The dotted name of the first field of ``msg`` that ``msg_type`` lacks, or None (unknown
    types are not checked)."""
    fields = _FIELDS.get(msg_type) if fields is None else fields
    if fields is None or not isinstance(msg, dict):
        return None
    for k, v in msg.items():
        if k not in fields:
            return ".".join(path + (k,))
        if isinstance(fields[k], dict):
            bad = unknown_field(v, msg_type, fields[k], path + (k,))
            if bad:
                return bad
    return None


@dataclass
class Faults:
    """Test faults, counted in goals received (1 = the first goal)."""

    drop_connection_at_goal: int | None = None  # close every connection mid-goal, then accept again
    abort_goal: int | None = None  # move_base aborts this goal
    stop_pose_after_goal: int | None = None  # no more poses (and no motion) after this goal starts
    malformed_at_goal: int | None = None  # send a malformed message when this goal starts
    binary_at_goal: int | None = None  # send a binary frame and a text frame that is not JSON
    reject_goal: int | None = None  # ROS 2: nav2 rejects this goal (rosbridge 2.1.0 then says nothing)
    volatile_pose: bool = False  # ROS 2: a connection's first pose subscription gets no latched pose
    late_detector_s: float = 0.0  # ROS 2: the detector publishes (and rosapi knows its topic) after this


@dataclass
class SimState:
    x: float
    y: float
    yaw: float
    goals: int = 0
    active: str | None = None
    status: int = rosmsg.PENDING
    events: list = field(default_factory=list)


class SimRobot:
    def __init__(self, world, placement: Placement, start, sensor: SensorModel | None = None,
                 robot: RobotModel | None = None, robot_radius_m=DEFAULT_ROBOT_RADIUS_M, time_scale=1.0, topics=None,
                 auth_secret: str | None = None, faults: Faults | None = None, seed=0, log=None, camera=False,
                 class_names=None, ros=1, goal_mode="blocking"):
        self.world, self.placement = world, placement
        self.sensor = sensor or SensorModel()
        self.robot = robot or RobotModel()
        self.topics = topics or rosmsg.TopicNames()
        self.time_scale = float(time_scale)
        self.auth_secret = auth_secret
        self.faults = faults or Faults()
        self.rng = np.random.default_rng(seed)
        self.passable = passable_grid(world, robot_radius_m)
        self.state = SimState(*start)
        self.clients: dict = {}  # websocket -> {"subs": {topic: subscription ids}, "authed": bool}
        self.advertised: dict = {}  # topic -> type, as clients advertised them
        self.used_macs: set = set()
        self.latched: dict = {}
        self.received: dict = {}  # topic -> last message published by a client
        self.log = log
        self.camera = camera
        self._goal_task = None
        self._active_stamp = None
        self.known_goals: set = set()
        self._stop_pose = False
        self.class_names = class_names
        self.server = None
        if ros not in (1, 2) or goal_mode not in ("blocking", "threaded"):
            raise ValueError(f"ros must be 1 or 2 and goal_mode blocking or threaded, got {ros!r}, {goal_mode!r}")
        self.ros, self.goal_mode = ros, goal_mode
        self.goals2: dict = {}  # ROS 2: goal id -> {ws, action, done (asyncio.Event)}, of every connection
        self._t_start = time.monotonic()

    def T(self, name: str) -> str:
        """A type name in this robot's dialect."""
        return rosmsg.ros2_type(name) if self.ros == 2 else name

    # -- helpers ---------------------------------------------------------------------------

    def event(self, kind, **kw):
        rec = {"event": kind, **kw}
        self.state.events.append(rec)
        if self.log is not None:
            self.log.write(json.dumps(rec) + "\n")
            self.log.flush()

    async def sleep(self, sim_s):
        await asyncio.sleep(sim_s / self.time_scale)

    async def send(self, ws, doc):
        try:
            await ws.send(json.dumps(doc))
        except Exception:  # a closed connection: the client will reconnect
            pass

    async def publish(self, topic, msg, latch=False):
        if latch:
            self.latched[topic] = msg
        for ws, c in list(self.clients.items()):
            if c["subs"].get(topic):
                await self.send(ws, {"op": "publish", "topic": topic, "msg": msg})

    async def publish_pose(self):
        if self._stop_pose:
            return
        s = self.state
        await self.publish(self.topics.pose, rosmsg.amcl_pose(s.x, s.y, s.yaw, self.topics.frame, ros=self.ros), latch=True)

    # -- the websocket protocol --------------------------------------------------------------

    def topic_types(self) -> dict:
        """What rosbridge's master would report: the types of the topics this robot publishes,
        and of those clients advertised."""
        tp = self.topics
        if self.ros == 2:
            types = {tp.pose: "geometry_msgs/msg/PoseWithCovarianceStamped", "/map": "nav_msgs/msg/OccupancyGrid",
                     "/tf": "tf2_msgs/msg/TFMessage"}
            if self.detector_up():
                types[tp.detections] = rosmsg.ros2_type(tp.detections_type)
            if self.camera:
                types[tp.camera] = rosmsg.ros2_type(tp.camera_type)
            return {**types, **self.advertised}
        types = {tp.pose: "geometry_msgs/PoseWithCovarianceStamped", "/map": "nav_msgs/OccupancyGrid",
                 tp.action("status"): "actionlib_msgs/GoalStatusArray",
                 tp.action("feedback"): "move_base_msgs/MoveBaseActionFeedback",
                 tp.action("result"): "move_base_msgs/MoveBaseActionResult",
                 tp.action("goal"): "move_base_msgs/MoveBaseActionGoal", tp.action("cancel"): "actionlib_msgs/GoalID",
                 tp.detections: tp.detections_type}
        if self.camera:
            types[tp.camera] = "sensor_msgs/CompressedImage"
        return {**types, **self.advertised}

    async def status(self, ws, msg, mid=None):
        """An error as rosbridge sends it (op status, level error)."""
        doc = {"op": "status", "level": "error", "msg": msg}
        if mid is not None:
            doc["id"] = mid
        await self.send(ws, doc)

    def detector_up(self) -> bool:
        return time.monotonic() - self._t_start >= self.faults.late_detector_s

    async def handler(self, ws):
        self.clients[ws] = {"subs": {}, "authed": self.auth_secret is None, "pose_subs": 0}
        self.event("connected")
        try:
            async for raw in ws:
                if isinstance(raw, bytes):  # rosbridge reads binary frames only in BSON mode
                    await self.status(ws, "binary frame: this bridge reads JSON text frames only")
                    continue
                try:
                    doc = json.loads(raw)
                except ValueError:
                    await self.status(ws, "malformed JSON")
                    continue
                if not isinstance(doc, dict) or "op" not in doc:
                    await self.status(ws, "Received a message without an op.  All messages require 'op' field with "
                                          f"value one of: {sorted(OPS)}.  Original message was: {raw[:200]}")
                    continue
                await self.on_message(ws, doc)
        except Exception:
            pass
        finally:
            self.clients.pop(ws, None)
            self.event("disconnected")

    def check_auth(self, doc) -> str | None:
        """rosauth's checks: the MAC over the fields, the request time within 5 s of now, the end time
        in the future; and (stricter than rosauth) a MAC is accepted once only. None when accepted."""
        try:
            t, end = int(doc.get("t", 0)), int(doc.get("end", 0))
        except (TypeError, ValueError):
            return "malformed auth"
        if self.auth_secret is None:
            return "authentication not configured"
        now = time.time()
        if abs(now - t) >= 5 or end <= now:
            return "expired"
        mac = doc.get("mac")
        if mac != rosmsg.auth_mac(self.auth_secret, doc.get("client", ""), doc.get("dest", ""), doc.get("rand", ""),
                                  t, doc.get("level", ""), end):
            return "wrong MAC"
        if mac in self.used_macs:
            return "replayed"
        self.used_macs.add(mac)
        return None

    async def on_message(self, ws, doc):
        op = doc.get("op")
        c = self.clients[ws]
        mid = doc.get("id")
        if op == "auth":
            why = self.check_auth(doc)
            self.event("auth", ok=why is None, **({"why": why} if why else {}))
            if why is None:
                c["authed"] = True
            else:
                await self.status(ws, f"authentication failed ({why})")
                await ws.close(code=4001, reason="authentication failed")
            return
        if not c["authed"]:
            await self.status(ws, "not authenticated")
            await ws.close(code=4001, reason="not authenticated")
            return
        ops = OPS2 if self.ros == 2 else OPS
        if op not in ops:
            await self.status(ws, f"Unknown operation: {op}.  Allowed operations: {sorted(ops)}", mid)
            return
        if op == "send_action_goal":
            await self.on_action_goal(ws, doc)
            return
        if op == "cancel_action_goal":
            await self.on_action_cancel(doc)
            return
        topic = doc.get("topic")
        if op in ("subscribe", "unsubscribe", "advertise", "unadvertise", "publish") and not isinstance(topic, str):
            await self.status(ws, f"{op}: Expected a topic field but none was found.", mid)
            return
        known = self.topic_types()
        if op == "subscribe":
            want = doc.get("type")
            if want and topic in known and known[topic] != want:
                await self.status(ws, f"{op}: " + TYPE_CONFLICT % (topic, want, known[topic]), mid)
                return
            c["subs"].setdefault(topic, set()).add(mid)
            if topic == self.topics.pose:
                c["pose_subs"] += 1
                if self.faults.volatile_pose and c["pose_subs"] == 1:
                    return  # made before the bridge saw amcl: VOLATILE, no latched pose
            if topic in self.latched:
                await self.send(ws, {"op": "publish", "topic": topic, "msg": self.latched[topic]})
        elif op == "unsubscribe":
            ids = c["subs"].get(topic)
            if ids is not None:
                ids.discard(mid) if mid is not None else ids.clear()
                if not ids:
                    del c["subs"][topic]
        elif op == "advertise":
            want = doc.get("type")
            if want and topic in known and known[topic] != want:
                await self.status(ws, f"{op}: " + TYPE_CONFLICT % (topic, want, known[topic]), mid)
                return
            if want:
                self.advertised.setdefault(topic, want)
        elif op == "unadvertise":
            pass
        elif op == "publish":
            msg = doc.get("msg", {})
            bad = unknown_field(msg, known.get(topic))
            if bad:
                await self.status(ws, f"{op}: Message type {known[topic]} does not have a field {bad}", mid)
                return
            self.received[topic] = msg
            if topic == self.topics.action("goal"):
                await self.on_goal(msg)
            elif topic == self.topics.action("cancel"):
                await self.on_cancel(msg)
        elif op == "call_service":
            await self.call_service(ws, doc)

    async def call_service(self, ws, doc):
        """The rosapi services a client asks first; any other service: rosbridge's error."""
        service, args = doc.get("service"), doc.get("args") or {}
        reply = {"op": "service_response", "service": service}
        if doc.get("id") is not None:
            reply["id"] = doc["id"]
        types = self.topic_types()
        values = None
        if service == "/rosapi/topics":
            names = sorted(types)
            values = {"topics": names, "types": [types[n] for n in names]}
        elif service == "/rosapi/topic_type":
            values = {"type": types.get(args.get("topic", ""), "")}
        elif service == "/rosapi/get_time":
            values = {"time": rosmsg.stamp(ros=self.ros)}
        elif service == "/rosapi/action_servers" and self.ros == 2:
            values = {"action_servers": sorted([self.topics.nav_action, "/wait"])}
        elif service == "/rosapi/message_details" and (args.get("type") in KNOWN_TYPES or self.ros == 2 and rosmsg.ros1_type(
                str(args.get("type", ""))) in KNOWN_TYPES and "/msg/" in str(args.get("type", ""))):
            values = {"typedefs": [{"type": args["type"], "fieldnames": [], "fieldtypes": [], "fieldarraylen": [],
                                    "examples": [], "constnames": [], "constvalues": []}]}
        if values is None:
            if service == "/rosapi/message_details":
                err = f"Unable to load the manifest for package {str(args.get('type', '')).split('/')[0]}"
            else:
                err = f"Service {service} does not exist"
            await self.status(ws, f"call_service ServiceNotFoundException: {err}", doc.get("id"))
            await self.send(ws, {**reply, "values": err, "result": False})
        else:
            await self.send(ws, {**reply, "values": values, "result": True})

    # -- move_base -----------------------------------------------------------------------------

    async def on_goal(self, msg):
        gid = (msg.get("goal_id") or {}).get("id") or f"sim-{self.state.goals + 1}"
        if gid == self.state.active and gid in self.known_goals:
            return  # actionlib ignores a goal id it already tracks
        self.known_goals.add(gid)
        try:
            pose = msg["goal"]["target_pose"]["pose"]
            q = [float(pose["orientation"][k]) for k in ("x", "y", "z", "w")]
            x, y, yaw = rosmsg.read_pose(msg["goal"]["target_pose"])
        except (KeyError, TypeError, ValueError, AttributeError):
            await self.finish(gid, rosmsg.REJECTED, "malformed goal")
            return
        norm = math.sqrt(sum(v * v for v in q))
        if not (math.isfinite(norm) and norm > 1e-6 and math.isfinite(x) and math.isfinite(y)):
            # move_base: "Aborting on goal because it was sent with an invalid quaternion"
            await self.finish(gid, rosmsg.REJECTED, "invalid quaternion or position")
            return
        if self._goal_task is not None and not self._goal_task.done():
            self._goal_task.cancel()
            await self.finish(self.state.active, rosmsg.PREEMPTED, "preempted by a new goal")
        self.state.goals += 1
        n = self.state.goals
        self.event("goal", id=gid, x=x, y=y, yaw=yaw, n=n)
        self.state.active, self.state.status = gid, rosmsg.PENDING  # accepted, not yet executing
        await self.publish_status()
        st = (msg.get("goal_id") or {}).get("stamp") or {}
        self._active_stamp = (st.get("secs", 0), st.get("nsecs", 0))
        self._goal_task = asyncio.ensure_future(self.execute(gid, x, y, yaw, n))

    async def on_cancel(self, msg):
        """actionlib's cancel: by id, and a non-zero stamp also cancels every goal stamped at or before it."""
        gid = msg.get("id", "")
        st = msg.get("stamp") or {}
        stamped = bool(st.get("secs") or st.get("nsecs"))
        self.event("cancel", id=gid, stamped=stamped)
        active = self.state.active
        hit = gid == "" and not stamped or gid == active or (stamped and self._active_stamp is not None
                                                                and self._active_stamp <= (st.get("secs", 0), st.get("nsecs", 0)))
        if self._goal_task is not None and not self._goal_task.done() and hit:
            self._goal_task.cancel()
            self.state.status = rosmsg.PREEMPTING
            await self.publish_status()
            await self.sleep(0.2)  # move_base stops the base before it reports the preemption
            await self.finish(active, rosmsg.PREEMPTED, "canceled")

    async def finish(self, gid, status, text="", error_code=None):
        """A goal's end (``status``: actionlib's code): move_base's result and status, or on ROS 2
        nav2's result through rosbridge 2.x's action_result."""
        self.state.status = status
        if self.ros == 2:
            code = {rosmsg.SUCCEEDED: G2.SUCCEEDED, rosmsg.PREEMPTED: G2.CANCELED}.get(status, G2.ABORTED)
            if error_code is None:
                error_code = 0 if code != G2.ABORTED else GOAL_OCCUPIED
            await self.action_result(gid, code, {"error_code": error_code, "error_msg": "" if code == G2.SUCCEEDED else text})
            return
        self.event("result", id=gid, status=status, text=text)
        st = rosmsg.goal_status(gid, status, text)
        await self.publish(self.topics.action("result"), {"header": rosmsg.header(), "status": st, "result": {}})
        await self.publish(self.topics.action("status"), {"header": rosmsg.header(), "status_list": [st]})

    async def execute(self, gid, x, y, yaw, n):
        s, info, f = self.state, self.world.map.info, self.faults
        await self.sleep(0.2)  # move_base's planner picks the goal up at its next cycle
        s.active, s.status = gid, rosmsg.ACTIVE
        await self.publish_status()
        if f.malformed_at_goal == n:
            for ws in list(self.clients):
                await self.send(ws, "{not json")
                await self.send(ws, {"op": "publish", "topic": self.topics.detections, "msg": {"data": "not json either"}})
                await self.send(ws, {"op": "publish", "topic": self.topics.pose, "msg": {"pose": "garbage"}})
        if f.binary_at_goal == n:
            for ws in list(self.clients):
                try:
                    await ws.send(b"\x00\x01binary")
                    await ws.send("{not json")  # raw text, not JSON-encoded
                except Exception:
                    pass
        if f.stop_pose_after_goal is not None and n > f.stop_pose_after_goal:
            self._stop_pose = True
            return  # the navigation stack is gone: no pose, no status, no result
        gr, gc = world_to_cell(info, x, y)
        r, c = world_to_cell(info, s.x, s.y)
        field_m = geodesic_distance(self.passable, (int(r), int(c)), info.resolution)
        reachable = 0 <= gr < info.height and 0 <= gc < info.width and np.isfinite(field_m[gr, gc])
        if f.abort_goal == n or not reachable:
            await self.sleep(1.0)
            if self.ros == 2:  # nav2 names the planner's failure in the result
                await self.finish(gid, rosmsg.ABORTED, "No valid path found" if not reachable else
                                  "Goal is occupied (fault)", NO_VALID_PATH if not reachable else GOAL_OCCUPIED)
            else:
                await self.finish(gid, rosmsg.ABORTED, "no path" if not reachable else "aborted (fault)")
            return
        path = descend(field_m, (int(gr), int(gc)), info) + [(x, y)]
        left_m = sum(math.hypot(bx - ax, by - ay) for (ax, ay), (bx, by) in zip(path[:-1], path[1:]))
        dt = 0.5  # [s] of simulated time between pose updates
        step = self.robot.speed_mps * dt
        dropped = False
        for (ax, ay), (bx, by) in zip(path[:-1], path[1:]):
            seg = math.hypot(bx - ax, by - ay)
            if seg == 0:
                continue
            heading = math.atan2(by - ay, bx - ax)
            k = 0.0
            while k < seg:
                k = min(seg, k + step)
                s.x, s.y, s.yaw = ax + (bx - ax) * k / seg, ay + (by - ay) * k / seg, heading
                await self.sleep(dt)
                await self.publish_pose()
                if self.ros == 2:
                    await self.nav_feedback(gid, max(0.0, left_m - k))
                    if f.drop_connection_at_goal == n and not dropped:
                        dropped = True
                        await self.drop_connections()
                    continue
                await self.publish(self.topics.action("feedback"), {
                    "header": rosmsg.header(), "status": rosmsg.goal_status(gid, rosmsg.ACTIVE),
                    "feedback": {"base_position": {"header": rosmsg.header(), "pose": rosmsg.pose_msg(s.x, s.y, s.yaw)}}})
                if f.drop_connection_at_goal == n and not dropped:
                    dropped = True
                    await self.drop_connections()
            left_m -= seg
        turn = abs(float(wrap_angle(yaw - s.yaw)))
        await self.sleep(turn / self.robot.turn_radps)
        s.x, s.y, s.yaw = x, y, yaw
        await self.publish_pose()
        await self.finish(gid, rosmsg.SUCCEEDED, "goal reached")

    # -- ROS 2: nav2's actions through rosbridge 2.x ------------------------------------------------

    async def action_result(self, gid, status, values, ok=True):
        """rosbridge 2.x's action_result to the connection that sent the goal; ``ok`` False is its
        answer to a goal it could not send (``values`` then the error's text, status UNKNOWN)."""
        g = self.goals2.pop(gid, None)
        if g is None:
            return
        self.event("result", id=gid, status=status, action=g["action"], **(values if isinstance(values, dict) else {}))
        await self.send(g["ws"], {"op": "action_result", "id": gid, "action": g["action"], "values": values,
                                  "status": status, "result": ok})
        g["done"].set()

    async def nav_feedback(self, gid, left_m):
        g = self.goals2.get(gid)
        if g is None:
            return
        s = self.state
        eta = left_m / max(self.robot.speed_mps, 1e-9)
        await self.send(g["ws"], {"op": "action_feedback", "id": gid, "action": g["action"], "values": {
            "current_pose": {"header": rosmsg.header(self.topics.frame, ros=2), "pose": rosmsg.pose_msg(s.x, s.y, s.yaw)},
            "navigation_time": {"sec": 0, "nanosec": 0},
            "estimated_time_remaining": {"sec": int(eta), "nanosec": int((eta - int(eta)) * 1e9)},
            "number_of_recoveries": 0, "distance_remaining": left_m}})

    async def on_action_goal(self, ws, doc):
        """send_action_goal: NavigateToPose on ``topics.nav_action`` (one goal at a time: a new one
        aborts the running one, as nav2's bt_navigator does), Wait on ``/wait`` (beside it, as nav2's
        behaviour server runs). In ``blocking`` mode this returns when the goal has ended."""
        action, atype, gid = doc.get("action"), doc.get("action_type"), doc.get("id")
        args = doc.get("args") or {}
        if not isinstance(action, str) or not isinstance(atype, str):
            await self.status(ws, "send_action_goal: Expected a action field but none was found.", gid)
            return
        gid = gid if isinstance(gid, str) else f"sim-{len(self.goals2) + 1}"
        g = {"ws": ws, "action": action, "done": asyncio.Event()}
        self.goals2[gid] = g
        servers = {self.topics.nav_action: NAV_ACTION_TYPE, "/wait": WAIT_ACTION_TYPE}
        if action in servers and atype != servers[action] or atype not in servers.values():
            # rosbridge could not make the goal (another type, or one it cannot load): result false
            await self.action_result(gid, G2.UNKNOWN, f"Unable to load the goal of {atype} for {action}", ok=False)
            return
        if action not in servers:  # no server: rosbridge waits for one, forever
            self.event("goal_unanswered", id=gid, action=action, why="no action server")
            await self._unanswered(ws, g)
            return
        if action == "/wait":
            try:
                wait_s = float(args["time"]["sec"]) + float(args["time"].get("nanosec", 0)) * 1e-9
            except (KeyError, TypeError, ValueError):
                await self.action_result(gid, G2.UNKNOWN, "malformed Wait goal", ok=False)
                return
            self.event("goal", id=gid, action=action, wait_s=wait_s)
            g["task"] = asyncio.ensure_future(self.execute_wait(gid, wait_s))
        else:
            try:
                pose = args["pose"]["pose"]
                q = [float(pose["orientation"][k]) for k in ("x", "y", "z", "w")]
                x, y, yaw = rosmsg.read_pose(args["pose"])
            except (KeyError, TypeError, ValueError, AttributeError):
                await self.action_result(gid, G2.UNKNOWN, "malformed NavigateToPose goal", ok=False)
                return
            self.state.goals += 1
            n = self.state.goals
            norm = math.sqrt(sum(v * v for v in q))
            if self.faults.reject_goal == n or not (math.isfinite(norm) and norm > 1e-6 and math.isfinite(x)
                                                    and math.isfinite(y)):
                self.event("goal_unanswered", id=gid, action=action, why="rejected", n=n)
                await self._unanswered(ws, g)
                return
            if self._goal_task is not None and not self._goal_task.done():
                self._goal_task.cancel()
                await self.finish(self.state.active, rosmsg.ABORTED, "preempted by a new goal", 0)
            self.event("goal", id=gid, x=x, y=y, yaw=yaw, n=n, action=action)
            self.state.active, self.state.status = gid, rosmsg.PENDING
            self._goal_task = g["task"] = asyncio.ensure_future(self.execute(gid, x, y, yaw, n))
        if self.goal_mode == "blocking":  # until the goal ends (or its connection does)
            waits = [asyncio.ensure_future(g["done"].wait()), asyncio.ensure_future(ws.wait_closed())]
            _, pending = await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
            for w in pending:
                w.cancel()

    async def _unanswered(self, ws, g):
        """A goal rosbridge 2.1.0 never answers; in blocking mode its connection is stuck for good."""
        self.goals2 = {k: v for k, v in self.goals2.items() if v is not g}
        if self.goal_mode == "blocking":
            await ws.wait_closed()

    async def execute_wait(self, gid, wait_s):
        t = 0.0
        while t < wait_s:
            step = min(0.5, wait_s - t)
            await self.sleep(step)
            t += step
            g = self.goals2.get(gid)
            if g is not None:
                left = wait_s - t
                await self.send(g["ws"], {"op": "action_feedback", "id": gid, "action": g["action"],
                                          "values": {"time_left": {"sec": int(left), "nanosec": int((left - int(left)) * 1e9)}}})
        await self.action_result(gid, G2.SUCCEEDED, {"total_elapsed_time": {"sec": int(wait_s), "nanosec": 0},
                                                     "error_code": 0, "error_msg": ""})

    async def on_action_cancel(self, doc):
        """cancel_action_goal: the goal of that id, whichever connection sent it; an unknown id: nothing."""
        gid = doc.get("id")
        self.event("cancel", id=gid, action=doc.get("action"))
        g = self.goals2.get(gid)
        if g is None or "task" not in g or g["task"].done():
            return
        g["task"].cancel()
        if gid == self.state.active:
            self.state.status = rosmsg.PREEMPTING
            await self.sleep(0.2)  # nav2 stops the base before it reports the cancel
            await self.finish(gid, rosmsg.PREEMPTED, "canceled")
        else:
            await self.action_result(gid, G2.CANCELED, {"total_elapsed_time": {"sec": 0, "nanosec": 0},
                                                        "error_code": 0, "error_msg": ""})

    async def tf_loop(self):
        """/tf at 10 Hz (also standing still): amcl's map -> odom (here the identity) and the
        odometry's odom -> base_footprint."""
        while True:
            if not self._stop_pose:
                s = self.state
                await self.publish("/tf", rosmsg.tf_message([(self.topics.frame, "odom", 0.0, 0.0, 0.0),
                                                             ("odom", "base_footprint", s.x, s.y, s.yaw)]))
            await asyncio.sleep(0.1)

    async def drop_connections(self):
        self.event("drop")
        for ws in list(self.clients):
            await ws.close(code=1011, reason="simulated connection loss")

    # -- background publishers -------------------------------------------------------------------

    async def publish_status(self):
        """move_base's GoalStatusArray: actionlib publishes it at every transition and at 5 Hz."""
        if self.ros == 2:  # nav2's status travels inside rosbridge's action ops
            return
        status_list = []
        if self.state.active is not None:
            status_list = [rosmsg.goal_status(self.state.active, self.state.status)]
        await self.publish(self.topics.action("status"), {"header": rosmsg.header(), "status_list": status_list})

    async def status_loop(self):
        """GoalStatusArray at 5 Hz, as move_base publishes it (empty while idle: actionlib clients
        wait for a first status before they consider the server up)."""
        while True:
            if not self._stop_pose:
                await self.publish_status()
            await asyncio.sleep(0.2)

    async def detector_loop(self):
        """Detections at 5 Hz (real time) while standing still: the target if it is in view."""
        opaque = self.world.opaque
        while True:
            s, pl = self.state, self.placement
            moving = self.state.status == rosmsg.ACTIVE
            dets = []
            if not moving and target_visible(self.world, self.sensor, s.x, s.y, s.yaw, pl.x, pl.y, opaque):
                if self.rng.random() < self.robot.p_detect:
                    dets.append(rosmsg.Detection(pl.target, 0.8 + 0.2 * float(self.rng.random())))
            if not moving and self.rng.random() < self.robot.p_false:
                dets.append(rosmsg.Detection(pl.target, 0.55))
            if self.detector_up():
                await self.publish(self.topics.detections, rosmsg.detections_msg(dets, self.T(self.topics.detections_type),
                                                                                 self.class_names))
            await asyncio.sleep(0.2)

    async def camera_loop(self):
        """sensor_msgs/CompressedImage (JPEG, 640 x 480) at 2 Hz: a plain frame for in-process detectors."""
        import base64

        import cv2

        frame = np.full((480, 640, 3), 90, np.uint8)
        ok, jpg = cv2.imencode(".jpg", frame)
        data = base64.b64encode(jpg.tobytes()).decode()
        raw = self.topics.camera_type.endswith("/Image")  # sensor_msgs/Image: rosbridge sends uint8[] as base64
        msg = {"height": 480, "width": 640, "encoding": "rgb8", "is_bigendian": 0, "step": 640 * 3,
               "data": base64.b64encode(frame.tobytes()).decode()} if raw else {"format": "jpeg", "data": data}
        while True:
            await self.publish(self.topics.camera, {"header": rosmsg.header("camera_rgb_optical_frame", ros=self.ros), **msg})
            await asyncio.sleep(0.5)

    async def serve(self, host="127.0.0.1", port=9090, ready=None, ssl_context=None):
        import websockets

        loop = asyncio.get_running_loop()
        stop = loop.create_future()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, lambda: stop.done() or stop.set_result(None))
            except (NotImplementedError, RuntimeError):
                pass
        async with websockets.serve(self.handler, host, port, ssl=ssl_context, max_size=2**24) as server:
            self.server = server
            self.latched["/map"] = rosmsg.map_grid(self.world.map.data, self.world.map.info, self.topics.frame, ros=self.ros)
            await self.publish_pose()
            tasks = [asyncio.ensure_future(self.status_loop() if self.ros == 1 else self.tf_loop()),
                     asyncio.ensure_future(self.detector_loop())]
            if self.camera:
                tasks.append(asyncio.ensure_future(self.camera_loop()))
            if ready:
                ready(server)
            try:
                await stop
            finally:
                for t in tasks:
                    t.cancel()
        self.event("stopped")
