"""sim-robot: the simulator behind a rosbridge v2 websocket, with a TurtleBot 2's topics.

It offers what amcl, move_base and a detector node offer on a real robot: ``/amcl_pose``
(PoseWithCovarianceStamped, latched, published while moving), the move_base action topics
(``/move_base/goal``, ``/status``, ``/feedback``, ``/result``, ``/cancel``) with realistic timing
on the simulated clock (``time_scale`` times faster than real time), and detections of the hidden
target whenever it is in view. Only the rosbridge operations a client needs are implemented:
``subscribe``, ``unsubscribe``, ``advertise``, ``unadvertise``, ``publish``, ``auth`` (rosauth MAC),
and ``call_service`` (answered with an error). Faults can be injected for tests.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
from dataclasses import dataclass, field

import numpy as np

from . import rosmsg
from .mapio import world_to_cell
from .search import passable_grid
from .simulation import Placement, RobotModel, descend, target_visible
from .utility import geodesic_distance
from .visibility import SensorModel, wrap_angle


@dataclass
class Faults:
    """Test faults, counted in goals received (1 = the first goal)."""

    drop_connection_at_goal: int | None = None  # close every connection mid-goal, then accept again
    abort_goal: int | None = None  # move_base aborts this goal
    stop_pose_after_goal: int | None = None  # no more poses (and no motion) after this goal starts
    malformed_at_goal: int | None = None  # send a malformed message when this goal starts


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
                 robot: RobotModel | None = None, robot_radius_m=0.18, time_scale=1.0, topics=None,
                 auth_secret: str | None = None, faults: Faults | None = None, seed=0, log=None, camera=False):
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
        self.clients: dict = {}  # websocket -> {"subs": set, "authed": bool}
        self.latched: dict = {}
        self.received: dict = {}  # topic -> last message published by a client
        self.log = log
        self.camera = camera
        self._goal_task = None
        self._stop_pose = False
        self.server = None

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
            if topic in c["subs"]:
                await self.send(ws, {"op": "publish", "topic": topic, "msg": msg})

    async def publish_pose(self):
        if self._stop_pose:
            return
        s = self.state
        await self.publish(self.topics.pose, rosmsg.amcl_pose(s.x, s.y, s.yaw, self.topics.frame), latch=True)

    # -- the websocket protocol --------------------------------------------------------------

    async def handler(self, ws):
        self.clients[ws] = {"subs": set(), "authed": self.auth_secret is None}
        self.event("connected")
        try:
            async for raw in ws:
                try:
                    doc = json.loads(raw)
                except (json.JSONDecodeError, TypeError):
                    await self.send(ws, {"op": "status", "level": "error", "msg": "malformed JSON"})
                    continue
                await self.on_message(ws, doc)
        except Exception:
            pass
        finally:
            self.clients.pop(ws, None)
            self.event("disconnected")

    async def on_message(self, ws, doc):
        op = doc.get("op")
        c = self.clients[ws]
        if op == "auth":
            ok = self.auth_secret is not None and doc.get("mac") == rosmsg.auth_mac(
                self.auth_secret, doc.get("client", ""), doc.get("dest", ""), doc.get("rand", ""),
                int(doc.get("t", 0)), doc.get("level", ""), int(doc.get("end", 0)))
            self.event("auth", ok=bool(ok))
            if ok:
                c["authed"] = True
            else:
                await self.send(ws, {"op": "status", "level": "error", "msg": "authentication failed"})
                await ws.close(code=4001, reason="authentication failed")
            return
        if not c["authed"]:
            await self.send(ws, {"op": "status", "level": "error", "msg": "not authenticated"})
            await ws.close(code=4001, reason="not authenticated")
            return
        topic = doc.get("topic")
        if op == "subscribe":
            c["subs"].add(topic)
            if topic in self.latched:
                await self.send(ws, {"op": "publish", "topic": topic, "msg": self.latched[topic]})
        elif op == "unsubscribe":
            c["subs"].discard(topic)
        elif op in ("advertise", "unadvertise"):
            pass
        elif op == "publish":
            msg = doc.get("msg", {})
            self.received[topic] = msg
            if topic == self.topics.action("goal"):
                await self.on_goal(msg)
            elif topic == self.topics.action("cancel"):
                await self.on_cancel(msg)
        elif op == "call_service":
            await self.send(ws, {"op": "service_response", "service": doc.get("service"), "id": doc.get("id"),
                                 "values": {}, "result": False})

    # -- move_base -----------------------------------------------------------------------------

    async def on_goal(self, msg):
        gid = msg.get("goal_id", {}).get("id") or f"sim-{self.state.goals + 1}"
        try:
            x, y, yaw = rosmsg.read_pose(msg["goal"]["target_pose"])
        except (KeyError, TypeError, ValueError):
            await self.finish(gid, rosmsg.REJECTED, "malformed goal")
            return
        if self._goal_task is not None and not self._goal_task.done():
            self._goal_task.cancel()
            await self.finish(self.state.active, rosmsg.PREEMPTED, "preempted by a new goal")
        self.state.goals += 1
        n = self.state.goals
        self.event("goal", id=gid, x=x, y=y, yaw=yaw, n=n)
        self._goal_task = asyncio.ensure_future(self.execute(gid, x, y, yaw, n))

    async def on_cancel(self, msg):
        gid = msg.get("id", "")
        self.event("cancel", id=gid)
        if self._goal_task is not None and not self._goal_task.done() and (gid in ("", self.state.active)):
            self._goal_task.cancel()
            await self.finish(self.state.active, rosmsg.PREEMPTED, "canceled")

    async def finish(self, gid, status, text=""):
        self.state.status = status
        self.event("result", id=gid, status=status, text=text)
        st = rosmsg.goal_status(gid, status, text)
        await self.publish(self.topics.action("result"), {"header": rosmsg.header(), "status": st, "result": {}})
        await self.publish(self.topics.action("status"), {"header": rosmsg.header(), "status_list": [st]})

    async def execute(self, gid, x, y, yaw, n):
        s, info, f = self.state, self.world.map.info, self.faults
        s.active, s.status = gid, rosmsg.ACTIVE
        if f.malformed_at_goal == n:
            for ws in list(self.clients):
                await self.send(ws, "{not json")
                await self.send(ws, {"op": "publish", "topic": self.topics.detections, "msg": {"data": "not json either"}})
                await self.send(ws, {"op": "publish", "topic": self.topics.pose, "msg": {"pose": "garbage"}})
        if f.stop_pose_after_goal is not None and n > f.stop_pose_after_goal:
            self._stop_pose = True
            return  # the robot is lost: no pose, no result
        gr, gc = world_to_cell(info, x, y)
        r, c = world_to_cell(info, s.x, s.y)
        field_m = geodesic_distance(self.passable, (int(r), int(c)), info.resolution)
        reachable = 0 <= gr < info.height and 0 <= gc < info.width and np.isfinite(field_m[gr, gc])
        if f.abort_goal == n or not reachable:
            await self.sleep(1.0)
            await self.finish(gid, rosmsg.ABORTED, "no path" if not reachable else "aborted (fault)")
            return
        path = descend(field_m, (int(gr), int(gc)), info) + [(x, y)]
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
                await self.publish(self.topics.action("feedback"), {
                    "header": rosmsg.header(), "status": rosmsg.goal_status(gid, rosmsg.ACTIVE),
                    "feedback": {"base_position": {"header": rosmsg.header(), "pose": rosmsg.pose_msg(s.x, s.y, s.yaw)}}})
                if f.drop_connection_at_goal == n and not dropped:
                    dropped = True
                    await self.drop_connections()
        turn = abs(float(wrap_angle(yaw - s.yaw)))
        await self.sleep(turn / self.robot.turn_radps)
        s.x, s.y, s.yaw = x, y, yaw
        await self.publish_pose()
        await self.finish(gid, rosmsg.SUCCEEDED, "goal reached")

    async def drop_connections(self):
        self.event("drop")
        for ws in list(self.clients):
            await ws.close(code=1011, reason="simulated connection loss")

    # -- background publishers -------------------------------------------------------------------

    async def status_loop(self):
        """GoalStatusArray at 5 Hz, as move_base publishes it (empty while idle: actionlib clients
        wait for a first status before they consider the server up)."""
        while True:
            status_list = []
            if self.state.active is not None:
                status_list = [rosmsg.goal_status(self.state.active, self.state.status)]
            await self.publish(self.topics.action("status"), {"header": rosmsg.header(), "status_list": status_list})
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
            await self.publish(self.topics.detections, rosmsg.detections_msg(dets, self.topics.detections_type))
            await asyncio.sleep(0.2)

    async def camera_loop(self):
        """sensor_msgs/CompressedImage (JPEG, 640 x 480) at 2 Hz: a plain frame for in-process detectors."""
        import base64

        import cv2

        frame = np.full((480, 640, 3), 90, np.uint8)
        ok, jpg = cv2.imencode(".jpg", frame)
        data = base64.b64encode(jpg.tobytes()).decode()
        while True:
            await self.publish(self.topics.camera, {"header": rosmsg.header("camera_rgb_optical_frame"), "format": "jpeg", "data": data})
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
            await self.publish_pose()
            tasks = [asyncio.ensure_future(self.status_loop()), asyncio.ensure_future(self.detector_loop())]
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
