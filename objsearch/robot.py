"""The robot bridge: drive a ROS 1 robot (TurtleBot 2 with amcl and move_base) over rosbridge with
roslibpy, or a ROS 2 robot with nav2 over rosbridge 2.x (:class:`Ros2Robot`), and run the search loop
on it (``objsearch serve-robot``). The two share the connection, the pose, the detections, the search
loop and its events; they differ in type names, how a goal is sent, watched and canceled, and what
its ending is called (``rosmsg`` holds both dialects' messages).

One connection per process (roslibpy's Twisted reactor cannot restart), blocking calls with
timeouts that raise, outcomes as enums, teardown in ``finally``.
"""

from __future__ import annotations

import base64
import functools
import json
import logging
import math
import os
import signal
import threading
import time
import uuid
from dataclasses import dataclass
from enum import IntEnum
from urllib.parse import urlparse

from . import rosmsg
from .episode import NavResult, Sighting  # NavResult: re-exported
from .errors import InputError, ObjsearchError


class RobotError(ObjsearchError, RuntimeError):
    """The robot or its bridge failed: no connection, refused authentication, no pose."""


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


def strict_json(doc) -> str:
    """One strict-JSON line: NaN and infinities (never valid JSON) become null."""

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(doc), allow_nan=False)


#: a PEM CA bundle (Debian's whole trust store is ~220 KB); bigger is not a certificate file
MAX_CA_BYTES = 4 * 2**20


def tls_options(host: str, cafile=None, insecure=False):
    """Twisted TLS client options for wss://: the server's certificate is verified against the
    system's trust store (or ``cafile``) and must name ``host``; ``insecure`` skips both checks."""
    from twisted.internet import ssl

    if insecure:
        return ssl.CertificateOptions(verify=False)
    trust = ssl.platformTrust()
    if cafile is not None:
        from .fileio import check_file

        path = check_file(cafile, "CA certificate", MAX_CA_BYTES)
        try:
            trust = ssl.Certificate.loadPEM(path.read_bytes())
        except OSError as exc:
            raise InputError(f"{cafile}: cannot read the CA certificate ({exc.strerror})") from None
        except Exception:  # OpenSSL's errors: not a PEM certificate
            raise InputError(f"{cafile}: not a PEM certificate") from None
    return ssl.optionsForClientTLS(host, trustRoot=trust)


class _Link:
    """What roslibpy's transport tells the robot beyond messages: malformed frames, close reasons.

    roslibpy raises on a binary frame (autobahn then drops the connection: a reconnect loop) and
    logs a traceback for a frame that is not JSON; the protocol below turns both into events.
    """

    on_malformed = staticmethod(lambda what: None)
    on_status = staticmethod(lambda level, msg: None)
    last_close_reason = ""
    last_failure = ""  # why Twisted lost or could not make the connection (a TLS verification error...)


def _install_transport(tls):
    """Use objsearch's protocol and TLS options in roslibpy's Twisted factory (one per process)."""
    from autobahn.twisted.websocket import connectWS
    from roslibpy.comm import comm_autobahn as ca

    class Protocol(ca.AutobahnRosBridgeProtocol):
        def onMessage(self, payload, isBinary):
            if isBinary:
                _Link.on_malformed("binary frame")
                return
            try:
                doc = json.loads(payload.decode("utf8"))
            except (UnicodeDecodeError, json.JSONDecodeError):
                _Link.on_malformed("frame is not JSON")
                return
            if not isinstance(doc, dict) or not isinstance(doc.get("op"), str):
                _Link.on_malformed("frame without an op")
                return
            if doc["op"] == "status":  # roslibpy has no handler for it
                _Link.on_status(str(doc.get("level", "")), str(doc.get("msg", "")))
                return
            try:
                self.on_message(payload)
            except Exception as exc:  # a handler raised: the message is unusable, the link is fine
                _Link.on_malformed(f"{doc['op']}: {type(exc).__name__}")

        def onClose(self, wasClean, code, reason):
            _Link.last_close_reason = str(reason or "")

    def _connect(self):
        self.connector = connectWS(self, tls)

    F = ca.AutobahnRosBridgeClientFactory
    lost, failed = F.clientConnectionLost, F.clientConnectionFailed

    def _lost(self, connector, reason):
        _Link.last_failure = str(getattr(reason, "value", reason))
        lost(self, connector, reason)

    def _failed(self, connector, reason):
        _Link.last_failure = str(getattr(reason, "value", reason))
        failed(self, connector, reason)

    if not getattr(F, "_objsearch", False):
        F.clientConnectionLost, F.clientConnectionFailed, F._objsearch = _lost, _failed, True
    F.protocol = Protocol
    F._connect = _connect


def _tls_probe(host, port, cafile=None) -> str | None:
    """Why a TLS handshake with host:port fails verification (Twisted only says "aborted"), or None."""
    import socket
    import ssl

    try:
        ctx = ssl.create_default_context(cafile=cafile)
        with socket.create_connection((host, port), timeout=5) as sock, ctx.wrap_socket(sock, server_hostname=host):
            return None
    except ssl.SSLCertVerificationError as exc:
        return exc.verify_message or str(exc)
    except (OSError, ssl.SSLError):
        return None


class _QuietLog(logging.Handler):
    """roslibpy's and Twisted's log records: kept for error messages, never printed as tracebacks."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.records: list[str] = []

    def emit(self, record):
        msg = record.getMessage()
        if record.exc_info and record.exc_info[1] is not None:
            msg += f" {type(record.exc_info[1]).__name__}: {record.exc_info[1]}"
        self.records = self.records[-30:] + [msg[:300]]


_twisted_quiet = False


def _quiet_twisted(handler: _QuietLog) -> None:
    """Give Twisted's log a destination, so it stops printing errors (tracebacks of sends on a
    connection the bridge just closed) to stderr; the records stay for error messages."""
    global _twisted_quiet
    if _twisted_quiet:
        return
    from twisted.logger import formatEvent, globalLogBeginner

    def observer(event):
        text = formatEvent(event) or ""
        if event.get("log_failure") is not None:
            text += f" {event['log_failure'].getErrorMessage()}"
        handler.records = handler.records[-30:] + [text[:300]]

    globalLogBeginner.beginLoggingTo([observer], discardBuffer=True, redirectStandardIO=False)
    _twisted_quiet = True


def _compose(a, b):
    """2D transform composition: pose b expressed in a's parent frame (x, y, yaw)."""
    ax, ay, ath = a
    bx, by, bth = b
    c, s = math.cos(ath), math.sin(ath)
    return ax + c * bx - s * by, ay + s * bx + c * by, math.atan2(math.sin(ath + bth), math.cos(ath + bth))


#: the robot frames looked up in /tf when --base-frame is not given, in this order
BASE_FRAMES = ("base_footprint", "base_link")


class TransformTree:
    """The latest 2D transform of every frame to its parent from /tf (tf2_msgs/TFMessage), and the
    pose of a frame in the map frame by chaining them (map → odom → base_footprint on a TurtleBot)."""

    def __init__(self):
        self.parent: dict = {}  # child -> (parent, (x, y, yaw), time received)

    def update(self, msg, now: float) -> None:
        for t in msg["transforms"]:
            tr = t["transform"]
            x, y = float(tr["translation"]["x"]), float(tr["translation"]["y"])
            yaw = rosmsg.yaw_of(tr["rotation"])
            if not all(math.isfinite(v) for v in (x, y, yaw)):
                raise ValueError("non-finite transform")
            self.parent[t["child_frame_id"].lstrip("/")] = (t["header"]["frame_id"].lstrip("/"), (x, y, yaw), now)

    def lookup(self, frame: str, child: str, now: float, max_age_s: float):
        """Pose of ``child`` in ``frame``, or None when a link is missing or older than ``max_age_s``."""
        pose = (0.0, 0.0, 0.0)
        node = child
        for _ in range(16):
            if node == frame:
                return pose
            link = self.parent.get(node)
            if link is None or now - link[2] > max_age_s:
                return None
            node, tf, _t = link
            pose = _compose(tf, pose)
        return None


def base_pose(tree: TransformTree, frame: str, base_frames, now: float, max_age_s: float):
    """The pose in ``frame`` of the first of ``base_frames`` that ``tree`` chains to it (links no
    older than ``max_age_s``), or None."""
    for f in base_frames:
        pose = tree.lookup(frame, f, now, max_age_s)
        if pose is not None:
            return pose
    return None


class RosbridgeRobot:
    """amcl pose (or /tf), move_base goals and detections over one rosbridge connection (roslibpy)."""

    ros_version = 1

    STATUS_GRACE_S = 5.0  # a goal not in move_base's status this long after sending is sent again
    TF_MAX_AGE_S = 1.0  # a /tf pose older than this gives way to the amcl pose

    def __init__(self, url: str, topics: rosmsg.TopicNames | None = None, auth: Auth | None = None,
                 connect_timeout_s=10.0, reconnect_timeout_s=30.0, pose_timeout_s=15.0, on_event=None,
                 class_names=None, max_reconnects=5, cafile=None, insecure=False, base_frame=None):
        import roslibpy

        try:
            u = urlparse(url)
            u.port  # noqa: B018 (a port out of range or a bad IPv6 address raises here)
        except ValueError as exc:
            raise InputError(f"--bridge: expected ws://HOST:PORT or wss://HOST:PORT, got {url!r} ({exc})") from None
        if u.scheme not in ("ws", "wss") or not u.hostname:
            raise InputError(f"--bridge: expected ws://HOST:PORT or wss://HOST:PORT, got {url!r}")
        self.url = url
        self._init_state(topics, on_event, pose_timeout_s, reconnect_timeout_s, max_reconnects, class_names, auth)
        # REP 105's two names for the robot's frame, the first one /tf chains to the map: a
        # TurtleBot 2 publishes base_footprint, a TurtleBot 4 (and many nav2 robots) base_link only
        self.base_frames = BASE_FRAMES if base_frame is None else (base_frame,)
        self.base_frame = " or ".join(self.base_frames)
        tls = tls_options(u.hostname, cafile, insecure) if u.scheme == "wss" else None
        self._log = _QuietLog()
        for name in ("roslibpy", "twisted", "autobahn"):
            lg = logging.getLogger(name)
            lg.addHandler(self._log)
            lg.propagate = False
        _quiet_twisted(self._log)
        _Link.on_malformed = lambda what: self._malformed(None, what)
        _Link.on_status = self._on_bridge_status
        _install_transport(tls)
        from roslibpy.comm import comm_autobahn

        # reconnect quickly: roslibpy's factory backs off from initialDelay up to maxDelay
        comm_autobahn.AutobahnRosBridgeClientFactory.set_initial_delay(0.5)
        comm_autobahn.AutobahnRosBridgeClientFactory.set_max_delay(4.0)
        self.ros = roslibpy.Ros(u.hostname, u.port or 9090, is_secure=u.scheme == "wss")
        self.ros.on("close", self._on_close)
        self.ros.on("ready", self._on_ready)
        if auth is not None:
            # rosbridge reads the first message of a connection as the auth: register it first
            self.ros.on("ready", lambda *a: self.ros.send_on_ready(roslibpy.Message({"op": "auth", **auth.message_args()})))
        self._connect_args = (u.hostname, u.port or 9090, u.scheme == "wss", connect_timeout_s, cafile,
                              tls is not None and not insecure)
        try:
            self.ros.run(timeout=connect_timeout_s)
        except Exception as exc:  # roslibpy raises RosTimeoutError (or Twisted errors) when nothing answers
            raise self._connect_error(exc) from None
        self._setup_topics()
        if auth is not None:
            time.sleep(0.5)  # a refused MAC closes the connection at once
            if self._closed_by_server or not self.ros.is_connected:
                self.close()
                raise RobotError(f"rosbridge at {url} refused the authentication (wrong secret?)")

    def _connect_error(self, exc) -> RobotError:
        host, port, _secure, timeout_s, cafile, verify = self._connect_args
        why = _Link.last_close_reason or _Link.last_failure or type(exc).__name__
        tls_why = _tls_probe(host, port, cafile) if verify else None
        if tls_why:
            return RobotError(f"rosbridge at {self.url}: TLS certificate not accepted ({tls_why or why}); --cafile FILE "
                              "trusts a private CA, --insecure skips the check")
        return RobotError(f"cannot connect to rosbridge at {self.url} within {timeout_s:g} s ({why})")

    @staticmethod
    def _t(name: str) -> str:
        """A type name in this robot's dialect (ROS 1: as written)."""
        return name

    def _setup_topics(self):
        """amcl, /tf, the navigation's and the detections' topics, and what objsearch publishes."""
        import roslibpy

        T = roslibpy.Topic
        tp = self.topics
        self._pose_sub = T(self.ros, tp.pose, self._t("geometry_msgs/PoseWithCovarianceStamped"))
        self._pose_sub.subscribe(self._on_pose)
        self._tf_sub = T(self.ros, "/tf", self._t("tf2_msgs/TFMessage"), throttle_rate=50)
        self._tf_sub.subscribe(self._on_tf)
        pubs = self._setup_navigation()
        self._map_pub = T(self.ros, tp.probability_map, self._t("nav_msgs/OccupancyGrid"), latch=True)
        self._marker_pub = T(self.ros, tp.markers, self._t("visualization_msgs/MarkerArray"))
        for t in (*pubs, self._map_pub, self._marker_pub):
            t.advertise()
        self._camera_sub = None

    def _setup_navigation(self) -> tuple:
        """move_base's action topics and the detections; returns the publishers to advertise."""
        import roslibpy

        T = roslibpy.Topic
        tp = self.topics
        self._result_sub = T(self.ros, tp.action("result"), "move_base_msgs/MoveBaseActionResult")
        self._result_sub.subscribe(self._on_result)
        self._status_sub = T(self.ros, tp.action("status"), "actionlib_msgs/GoalStatusArray")
        self._status_sub.subscribe(self._on_status)
        self._det_sub = T(self.ros, tp.detections, tp.detections_type)
        self._det_sub.subscribe(self._on_detections)
        self._goal_pub = T(self.ros, tp.action("goal"), "move_base_msgs/MoveBaseActionGoal")
        self._cancel_pub = T(self.ros, tp.action("cancel"), "actionlib_msgs/GoalID")
        return self._goal_pub, self._cancel_pub

    def _init_state(self, topics=None, on_event=None, pose_timeout_s=15.0, reconnect_timeout_s=30.0, max_reconnects=5,
                    class_names=None, auth=None):
        self.topics = topics or rosmsg.TopicNames()
        self.on_event = on_event or (lambda kind, **kw: None)
        self.pose_timeout_s = pose_timeout_s
        self.reconnect_timeout_s = reconnect_timeout_s
        self.max_reconnects = max_reconnects
        self.class_names = class_names
        self.auth = auth
        self.url = getattr(self, "url", "")
        self._lock = threading.Condition()
        self._pose = None
        self._pose_t = 0.0
        self._tf = TransformTree()
        self._tf_seen = False
        self._status_t = 0.0
        self._goal_status: dict = {}  # goal id -> latest status in move_base's status stream
        self._results: dict = {}
        self._detections: list = []
        self._image = None
        self._connected = False
        self._ever_connected = False
        self._connected_at = 0.0
        self._got_message = False  # anything received on this connection
        self._early_closes = 0  # closes by the bridge before it sent anything
        self._bridge_said = ""  # the bridge's last status message
        self._closing = False
        self._closed_by_server = 0
        self._reconnects = 0
        self.malformed = 0
        self.active_goal: str | None = None
        self._goal_seq = 0

    # -- callbacks (roslibpy's thread) --------------------------------------------------------

    def _on_ready(self, *a):
        with self._lock:
            if not self._connected and self._ever_connected:
                self._reconnects += 1
                # emitted before the waiting thread can see the connection: reconnected comes first
                self.on_event("reconnected", reconnects=self._reconnects)
            self._connected = self._ever_connected = True
            self._connected_at = time.monotonic()
            self._got_message = False
            self._lock.notify_all()

    def _on_close(self, *a):
        with self._lock:
            if self._connected and not self._got_message and time.monotonic() - self._connected_at < 3.0:
                self._early_closes += 1
            self._connected = False
            self._closed_by_server += 1
            if not self._closing:
                self.on_event("connection_lost")
            self._lock.notify_all()

    def _on_bridge_status(self, level, msg):
        self._bridge_said = msg
        self.on_event("bridge_status", level=level, msg=msg)

    def _seen(self):
        self._got_message = True

    def _malformed(self, topic, what=None):
        self.malformed += 1
        fields = {"topic": topic} if topic else {}
        if what:
            fields["what"] = what
        self.on_event("malformed", **fields)

    def _on_pose(self, msg):
        self._seen()
        try:
            pose = rosmsg.read_pose(msg)
            if not all(math.isfinite(v) for v in pose):
                raise ValueError
        except (KeyError, TypeError, ValueError, AttributeError):
            self._malformed(self.topics.pose)
            return
        with self._lock:
            self._pose, self._pose_t = pose, time.monotonic()
            self._lock.notify_all()

    def _on_tf(self, msg):
        self._seen()
        now = time.monotonic()
        try:
            self._tf.update(msg, now)
        except (KeyError, TypeError, ValueError, AttributeError):
            self._malformed("/tf")
            return
        pose = base_pose(self._tf, self.topics.frame, self.base_frames, now, self.TF_MAX_AGE_S)
        if pose is not None:
            with self._lock:
                self._pose, self._pose_t, self._tf_seen = pose, now, True
                self._lock.notify_all()

    def _on_result(self, msg):
        self._seen()
        try:
            gid = msg["status"]["goal_id"]["id"]
            status = int(msg["status"]["status"])
        except (KeyError, TypeError, ValueError):
            self._malformed(self.topics.action("result"))
            return
        with self._lock:
            self._results[gid] = status
            self._lock.notify_all()

    def _on_status(self, msg):
        """move_base's GoalStatusArray (5 Hz while it runs): the liveness signal during a goal."""
        self._seen()
        try:
            statuses = {s["goal_id"]["id"]: int(s["status"]) for s in msg["status_list"]}
        except (KeyError, TypeError, ValueError):
            self._malformed(self.topics.action("status"))
            return
        with self._lock:
            self._status_t = time.monotonic()
            self._goal_status = statuses
            for gid, st in statuses.items():
                if st in rosmsg.TERMINAL and gid == self.active_goal:
                    self._results.setdefault(gid, st)  # the result message may have been lost
            self._lock.notify_all()

    def _on_detections(self, msg):
        self._seen()
        try:
            dets = rosmsg.parse_detections(msg, self.topics.detections_type, self.class_names)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError):
            self._malformed(self.topics.detections)
            return
        with self._lock:
            self._detections.append((time.monotonic(), dets))
            del self._detections[:-200]

    def _on_image(self, msg):
        self._seen()
        with self._lock:
            self._image = msg

    # -- blocking calls ----------------------------------------------------------------------

    EARLY_CLOSES = 3  # closes before the bridge sent anything that mean "authentication wanted"

    def _auth_wanted(self) -> bool:
        return self.auth is None and (self._early_closes >= self.EARLY_CLOSES or "authenticat" in self._bridge_said)

    def _auth_hint(self) -> str:
        if not self._auth_wanted():
            return ""
        said = f"said {self._bridge_said!r}" if self._bridge_said else \
            f"closed the connection {self._early_closes} times before sending anything"
        return f"; rosbridge at {self.url} {said}: does it require authentication (--auth-secret FILE)?"

    def pose(self, timeout_s: float | None = None) -> tuple[float, float, float]:
        """The latest pose (map → base frame from /tf where published, else amcl's); waits up to
        ``timeout_s`` for a first one, then raises RobotError."""
        timeout_s = self.pose_timeout_s if timeout_s is None else timeout_s
        with self._lock:
            if not self._lock.wait_for(lambda: self._pose is not None or self._auth_wanted(), timeout=timeout_s):
                raise RobotError(f"no pose on {self.topics.pose} (or /tf) within {timeout_s:g} s{self._auth_hint()}")
            if self._pose is None:
                raise RobotError(f"no pose{self._auth_hint()}")
            return self._pose

    def _wait_connected(self):
        with self._lock:
            if not self._lock.wait_for(lambda: self._connected or self._auth_wanted(), timeout=self.reconnect_timeout_s):
                raise RobotError(f"rosbridge connection lost and not back within {self.reconnect_timeout_s:g} s"
                                 f"{self._auth_hint()}")
            if self._auth_wanted():
                raise RobotError(f"rosbridge at {self.url} keeps closing the connection{self._auth_hint()}")
            if self._reconnects > self.max_reconnects:
                raise RobotError(f"rosbridge connection lost {self._reconnects} times (more than --max-reconnects "
                                 f"{self.max_reconnects}){self._auth_hint()}")

    def go_to(self, x: float, y: float, yaw: float) -> NavResult:
        """Send a move_base goal and wait for its result.

        Liveness during a goal is move_base's status stream (5 Hz) or a pose: amcl does not
        republish while the robot stands still. Neither for ``pose_timeout_s`` cancels the goal and
        raises RobotError. A lost connection is waited out (roslibpy reconnects with back-off, at
        most ``max_reconnects`` times); a goal that move_base still reports is waited for, one it
        does not know is sent again.
        """
        import roslibpy

        self._goal_seq += 1
        gid = f"objsearch-{os.getpid()}-{self._goal_seq}"
        msg = roslibpy.Message(rosmsg.move_base_goal(gid, x, y, yaw, self.topics.frame))
        sends = 0
        while True:
            self._wait_connected()
            with self._lock:
                known = gid in self._goal_status
            if sends and known:
                self.on_event("goal_resumed", goal_id=gid)
            else:
                if sends:
                    self._back_off(sends)
                with self._lock:
                    self.active_goal = gid
                    self._results.pop(gid, None)
                self._goal_pub.publish(msg)
                self.on_event("goal_sent", goal_id=gid, x=x, y=y, yaw=yaw)
            sends += 1
            t_sent = time.monotonic()
            with self._lock:
                while True:
                    if gid in self._results:
                        status = self._results.pop(gid)
                        self.active_goal = None
                        return _STATUS.get(status, NavResult.LOST)
                    if not self._connected:
                        break  # wait for the connection, then resume or re-send
                    now = time.monotonic()
                    last = max(self._pose_t, self._status_t, t_sent)
                    if now - last > self.pose_timeout_s:
                        self._cancel_in_loop(gid)
                        raise RobotError(f"no pose on {self.topics.pose} and no status on {self.topics.action('status')} "
                                         f"for {self.pose_timeout_s:g} s during a goal: canceled it")
                    if (now - t_sent > self.STATUS_GRACE_S and self._status_t > t_sent
                            and gid not in self._goal_status):
                        if sends >= 3:
                            self.active_goal = None
                            return NavResult.LOST
                        break  # move_base never saw it: send it again
                    self._lock.wait(timeout=0.1)
            if not self._connected:
                self.on_event("goal_interrupted", goal_id=gid)

    @staticmethod
    def _back_off(sends: int) -> None:
        """Wait before sending a goal again after ``sends`` tries: 0.5 s, doubling, at most 4 s."""
        time.sleep(min(4.0, 0.5 * 2 ** (sends - 1)))

    def _cancel_in_loop(self, gid):
        """Cancel ``gid`` from a goal's wait loop, which holds the lock that the callbacks need."""
        self.active_goal = None
        self._lock.release()
        try:
            self.cancel(gid)
        finally:
            self._lock.acquire()

    def cancel(self, goal_id: str | None = None) -> None:
        """Cancel one goal by its id. The stamp stays zero: actionlib reads a non-zero stamp as
        "also cancel every goal stamped at or before it", other clients' goals included."""
        import roslibpy

        gid = goal_id or self.active_goal
        if gid is None or not self.ros.is_connected:
            return
        self._cancel_pub.publish(roslibpy.Message(rosmsg.cancel_goal(gid)))
        self.on_event("goal_canceled", goal_id=gid)
        time.sleep(0.2)  # let the message leave before a teardown

    def check_detection_topic(self, timeout_s=3.0) -> str | None:
        """Ask rosapi (when the bridge runs it) for the detection topic's type: a type other than
        --detection-type, or one the bridge cannot load, would never deliver a detection (rosbridge
        0.11 only logs it). Returns a problem as one line, or None."""
        import roslibpy

        tp = self.topics

        def call(service, srv_type, args):
            return roslibpy.Service(self.ros, service, srv_type).call(roslibpy.ServiceRequest(args), timeout=timeout_s)

        try:
            published = call("/rosapi/topic_type", "rosapi/TopicType", {"topic": tp.detections}).get("type", "")
        except Exception:  # no rosapi on this bridge: nothing to check against
            return None
        if published and published != tp.detections_type:
            return f"{tp.detections} has type {published}, not {tp.detections_type} (--detection-type)"
        try:
            call("/rosapi/message_details", "rosapi/MessageDetails", {"type": tp.detections_type})
        except Exception as exc:
            return f"the bridge cannot load {tp.detections_type} for {tp.detections} ({str(exc)[:120] or type(exc).__name__})"
        if not published:
            self.on_event("warning", msg=f"nothing publishes {tp.detections} yet")
        return None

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
        """The latest camera frame as a BGR array (sensor_msgs/CompressedImage, JPEG or PNG), or None.

        A frame is sized from its header before it is decoded, with the limits of a detector's
        input file (:func:`objsearch.detector.encoded_image_size`): a few hundred bytes of PNG can
        announce 30 GB of pixels. A frame that is not an image, or too big, is a ``malformed``
        event and None."""
        import cv2
        import numpy as np

        from .detector import MAX_IMAGE_BYTES, encoded_image_size

        with self._lock:
            msg = self._image
        if msg is None:
            return None
        if isinstance(msg, dict) and "encoding" in msg:  # sensor_msgs/msg/Image: raw pixels
            try:
                return rosmsg.raw_image_bgr(msg, MAX_IMAGE_BYTES)
            except (KeyError, TypeError, ValueError) as exc:
                self._malformed(self.topics.camera, str(exc)[:200] or None)
                return None
        try:
            b64 = msg["data"]
            if len(b64) > MAX_IMAGE_BYTES * 4 // 3 + 4:  # refused before base64 decodes it
                raise InputError(f"camera frame: above the {MAX_IMAGE_BYTES / 2**20:.0f} MiB limit for an image")
            data = base64.b64decode(b64)
            encoded_image_size(data, "camera frame")
        except InputError as exc:
            self._malformed(self.topics.camera, str(exc))
            return None
        except (KeyError, TypeError, ValueError):
            self._malformed(self.topics.camera)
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


class _ActionLink:
    """The websocket that carries nav2 goals, apart from the one of the topics: rosbridge 2.1.0 (in
    its default mode) runs a goal inside its connection's reader, so everything sent after it on
    that connection, a cancel too, waits until the goal ends, and after a goal it never answered
    (a rejection) the connection reads nothing more. So goals go here, cancels on the main
    connection, and a link whose goal got no answer is closed and replaced."""

    def __init__(self, robot: "Ros2Robot"):
        import roslibpy

        host, port, secure, timeout_s, _cafile, _verify = robot._connect_args
        self.robot = robot
        self.connected = False
        self.epoch = 0  # connections made so far: a goal sent in an earlier one is lost
        self._proto = None
        self.closing = False
        self.ros = roslibpy.Ros(host, port, is_secure=secure)
        self.ros.on("ready", self._on_ready)
        self.ros.on("close", self._on_close)
        self.client = _nav_action_client(self.ros, robot.topics.nav_action, rosmsg.NAV_ACTION_TYPE)
        try:
            self.ros.run(timeout=timeout_s)
        except Exception as exc:
            self.close()
            raise robot._connect_error(exc) from None
        # the reactor already runs (the main connection's), so this connection may have been ready
        # before the handler above was registered: ask for the ready one again
        self.ros.factory.on_ready(self._on_ready)

    def _on_ready(self, proto=None, *a):
        with self.robot._lock:
            if proto is not None and proto is self._proto:
                return proto  # the same connection, seen twice
            self._proto = proto
            self.connected = True
            self.epoch += 1
            self.robot._lock.notify_all()
        return proto

    def _on_close(self, *a):
        with self.robot._lock:
            self.connected = False
            self.robot._lock.notify_all()

    def close(self):
        self.closing = True
        try:
            self.ros.close(timeout=2)
        except Exception:  # a connection stuck in the bridge, or gone already
            pass


@functools.lru_cache(maxsize=None)
def _nav_action_client_class():
    import roslibpy

    class NavActionClient(roslibpy.ActionClient):
        """roslibpy's ActionClient with goal ids of objsearch's own. roslibpy numbers goals per
        connection (``send_action_goal:/navigate_to_pose:7``) and rosbridge 2.1.0 keeps every
        connection's goals in one table by that id, so two clients' goals can share an id and a
        cancel by it can stop another client's goal: ours carry the process id and a random token."""

        def send_goal(self, goal, resultback, feedback, errback, goal_id=None):
            if goal_id is None:
                return super().send_goal(goal, resultback, feedback, errback)
            message = roslibpy.Message({"op": "send_action_goal", "id": goal_id, "action": self.name,
                                        "action_type": self.action_type, "args": dict(goal), "feedback": True})
            self.ros.call_async_action(message, resultback, feedback, errback)
            return goal_id

    return NavActionClient


def _nav_action_client(ros, name, action_type):
    return _nav_action_client_class()(ros, name, action_type)


class Ros2Robot(RosbridgeRobot):
    """A ROS 2 robot with nav2 over rosbridge 2.x: NavigateToPose goals through roslibpy's
    ActionClient, the pose from /tf (map → base frame) or amcl's transient-local /amcl_pose,
    detections of the type rosapi reports (or the one given), no rosauth (2.x has none).

    Works with both of rosbridge 2.1.0's goal modes: goals on a connection of their own
    (:class:`_ActionLink`), cancels on the main one; a goal with neither feedback nor result
    within ``answer_timeout_s`` is taken as rejected (2.1.0 answers a rejection with nothing) and
    its connection replaced; ``MAX_UNANSWERED`` such goals in a row are a robot failure (no nav2,
    or nav2 not active).
    """

    ros_version = 2
    RESUBSCRIBE_S = 2.0  # no pose this long after subscribing: subscribe again (transient-local)
    MAX_UNANSWERED = 3
    RECHECK_S = 2.0  # how often a detection topic nobody published yet is asked about again
    FEEDBACK_EVENT_S = 1.0  # feedback events at most this often

    def __init__(self, url, topics=None, answer_timeout_s=5.0, **kw):
        if kw.get("auth") is not None:
            raise InputError("--auth-secret: rosbridge 2.x has no rosauth")
        self.answer_timeout_s = answer_timeout_s
        self._act = None
        self._token = uuid.uuid4().hex[:8]
        self._feedback_t: dict = {}  # goal id -> when its last feedback came
        self._unanswered = 0
        self._goal_details: dict = {}
        self._det_type_auto = (topics or rosmsg.TopicNames()).detections_type is None
        self._recheck_at = None  # when to ask rosapi again about a detection topic not yet published
        self._recheck_until = 0.0
        self._feedback_event_t = 0.0
        super().__init__(url, topics, **kw)

    # -- topics ----------------------------------------------------------------------------------

    _t = staticmethod(rosmsg.ros2_type)

    def _setup_navigation(self) -> tuple:
        """Goals travel in action ops, not topics: only the detections (once their type is known)."""
        self._det_sub = None
        if self.topics.detections_type is not None:
            self._subscribe_detections(self.topics.detections_type)
        return ()

    def _subscribe_detections(self, msg_type):
        import roslibpy
        from dataclasses import replace

        if self._det_sub is not None:
            self._det_sub.unsubscribe()
        self.topics = replace(self.topics, detections_type=msg_type)
        self._det_sub = roslibpy.Topic(self.ros, self.topics.detections, msg_type)
        self._det_sub.subscribe(self._on_detections)

    def _on_detections(self, msg):
        if self.topics.detections_type is not None:
            super()._on_detections(msg)

    def _resubscribe_pose(self):
        """A subscription rosbridge 2.x made before its node saw amcl is VOLATILE and never gets the
        latched pose: a new one, made now, is transient-local (the vendored README measured it)."""
        import roslibpy

        old = self._pose_sub
        self._pose_sub = roslibpy.Topic(self.ros, self.topics.pose, "geometry_msgs/msg/PoseWithCovarianceStamped")
        try:
            old.unsubscribe()
        except Exception:
            pass
        self._pose_sub.subscribe(self._on_pose)

    def pose(self, timeout_s=None):
        timeout_s = self.pose_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while self._pose is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RobotError(f"no pose on {self.topics.pose} (or /tf: map → {self.base_frame}) within "
                                     f"{timeout_s:g} s")
                if not self._lock.wait_for(lambda: self._pose is not None, timeout=min(left, self.RESUBSCRIBE_S)):
                    self._lock.release()
                    try:
                        self._resubscribe_pose()
                        self.on_event("warning", msg=f"no pose yet on {self.topics.pose} or /tf: subscribed again "
                                                     "(a latched topic the bridge had not seen yet)")
                    finally:
                        self._lock.acquire()
            return self._pose

    def subscribe_camera(self):
        import roslibpy

        published = self._rosapi_type(self.topics.camera)
        msg_type = published if published in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage") else \
            self.topics.camera_type
        self._camera_sub = roslibpy.Topic(self.ros, self.topics.camera, msg_type)
        self._camera_sub.subscribe(self._on_image)

    # -- rosapi ------------------------------------------------------------------------------------

    def _rosapi_type(self, topic, timeout_s=3.0):
        """The topic's type as rosapi reports it ('' while nothing publishes it), or None when the
        bridge runs no rosapi (or it does not answer)."""
        import roslibpy

        try:
            svc = roslibpy.Service(self.ros, "/rosapi/topic_type", "rosapi_msgs/srv/TopicType")
            return str(svc.call(roslibpy.ServiceRequest({"topic": topic}), timeout=timeout_s).get("type", ""))
        except Exception:
            return None

    SUPPORTED = ("std_msgs/msg/String", "vision_msgs/msg/Detection2DArray")

    def _use_published_type(self, published) -> str | None:
        tp = self.topics
        if published not in self.SUPPORTED:
            return (f"{tp.detections} has type {published}, which serve-robot does not read "
                    f"({' or '.join(self.SUPPORTED)})")
        if published != tp.detections_type:
            self._subscribe_detections(published)
        self.on_event("detection_type", topic=tp.detections, type=published, source="rosapi")
        return None

    RECHECK_FOR_S = 30.0  # rosapi still knows no type after this: subscribe with the default one

    def check_detection_topic(self, timeout_s=3.0) -> str | None:
        """With no --detection-type: the detection topic's type from rosapi when it is one
        serve-robot reads; std_msgs/msg/String when rosapi is absent. While nothing publishes the
        topic (rosapi answers '') it is not subscribed to at all, since a subscription of a guessed
        type would enter the ROS graph and rosapi would then report that type: it is asked again
        every ``RECHECK_S`` while looking, and only after ``RECHECK_FOR_S`` is the default type
        taken. With a type given: refused when rosapi reports another. Returns a problem as one
        line, or None."""
        tp = self.topics
        published = self._rosapi_type(tp.detections, timeout_s)
        if not self._det_type_auto:
            if published and published != tp.detections_type:
                return f"{tp.detections} has type {published}, not {tp.detections_type} (--detection-type)"
            if published == "":
                self.on_event("warning", msg=f"nothing publishes {tp.detections} yet")
            return None
        if published:
            return self._use_published_type(published)
        if published is None:
            self._subscribe_detections(DEFAULT_DETECTION_TYPE_2)
            self.on_event("warning", msg=f"no rosapi on the bridge: reading {tp.detections} as {DEFAULT_DETECTION_TYPE_2} "
                                         "(--detection-type to choose)")
        else:
            self._recheck_at = time.monotonic() + self.RECHECK_S
            self._recheck_until = time.monotonic() + self.RECHECK_FOR_S
            self.on_event("warning", msg=f"nothing publishes {tp.detections} yet: subscribing once rosapi knows its type")
        return None

    def detections(self, window_s: float) -> list:
        if self._recheck_at is not None and time.monotonic() >= self._recheck_at:
            published = self._rosapi_type(self.topics.detections, 1.0)
            if published:
                self._recheck_at = None
                problem = self._use_published_type(published)
                if problem:
                    self.on_event("detection_topic", error=problem)
                    raise RobotError(problem)
            elif time.monotonic() >= self._recheck_until:
                self._recheck_at = None
                self._subscribe_detections(DEFAULT_DETECTION_TYPE_2)
                self.on_event("warning", msg=f"rosapi still knows no type for {self.topics.detections}: reading it as "
                                             f"{DEFAULT_DETECTION_TYPE_2} (--detection-type to choose)")
            else:
                self._recheck_at = time.monotonic() + self.RECHECK_S
        return super().detections(window_s)

    # -- goals -------------------------------------------------------------------------------------

    def _action_link(self) -> _ActionLink:
        """The goal connection: made on first use, waited for while roslibpy reconnects it,
        replaced when it does not come back."""
        link = self._act
        if link is not None:
            with self._lock:
                if self._lock.wait_for(lambda: link.connected, timeout=self.reconnect_timeout_s):
                    return link
            self._replace_link()
        link = self._act = _ActionLink(self)
        with self._lock:  # roslibpy's run() may return before our ready handler has run
            self._lock.wait_for(lambda: link.connected, timeout=self._connect_args[3])
        return link

    def _replace_link(self):
        link, self._act = self._act, None
        if link is not None:
            link.close()

    def goal_details(self) -> dict:
        """How the last goal ended, in nav2's words (status name, error_code, error_msg): added to
        the ``unreachable`` event."""
        return dict(self._goal_details)

    def _on_feedback(self, gid, fb):
        now = time.monotonic()
        with self._lock:
            self._feedback_t[gid] = now
            self._lock.notify_all()
        try:
            cur = fb["current_pose"]
            pose = rosmsg.read_pose(cur)
            frame = str(cur.get("header", {}).get("frame_id", "")).lstrip("/")
        except (KeyError, TypeError, ValueError, AttributeError):
            pose, frame = None, ""
        if pose is not None and frame == self.topics.frame and all(math.isfinite(v) for v in pose):
            with self._lock:
                if now - self._pose_t > self.TF_MAX_AGE_S / 2:  # /tf and amcl first; feedback when they are quiet
                    self._pose, self._pose_t = pose, now
        if now - self._feedback_event_t >= self.FEEDBACK_EVENT_S:
            self._feedback_event_t = now
            fields = {"goal_id": gid}
            for key, name in (("distance_remaining", "distance_remaining_m"), ("number_of_recoveries", "recoveries")):
                v = fb.get(key) if hasattr(fb, "get") else None  # roslibpy's Feedback is a UserDict
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    fields[name] = round(float(v), 3) if key == "distance_remaining" else int(v)
            if pose is not None:
                fields.update(x=round(pose[0], 3), y=round(pose[1], 3))
            self.on_event("feedback", **fields)

    def _on_goal_result(self, gid, result, ok):
        try:
            status = result["status"]
            status = int(getattr(status, "value", status))
        except (KeyError, TypeError, ValueError):
            status = rosmsg.GoalStatus2.UNKNOWN
        values = result.get("values") if hasattr(result, "get") else None
        with self._lock:
            self._results[gid] = (status, values, ok)
            self._lock.notify_all()

    def go_to(self, x: float, y: float, yaw: float) -> NavResult:
        """Send a NavigateToPose goal and wait for its result.

        Liveness is the goal's feedback (nav2 sends it at every tick of its behaviour tree) or a
        pose. No feedback and no result for ``answer_timeout_s`` after sending: rejected (the goal is
        canceled in case it runs after all, its connection replaced). Feedback that stops with
        the pose for ``pose_timeout_s``: canceled, RobotError. A lost connection is waited out and
        the goal sent again under a new id (nav2 takes a new goal in place of its current one).
        """
        self._goal_seq += 1
        base = f"objsearch-{os.getpid()}-{self._token}-{self._goal_seq}"
        goal = rosmsg.navigate_to_pose_goal(x, y, yaw, self.topics.frame)
        sends = 0
        while True:
            self._wait_connected()
            if sends:
                self._back_off(sends)
                self._wait_connected()
            link = self._action_link()
            gid = base if sends == 0 else f"{base}.{sends}"
            with self._lock:
                self.active_goal = gid
                epoch = link.epoch
            link.client.send_goal(goal, lambda r, g=gid: self._on_goal_result(g, r, True),
                                  lambda fb, g=gid: self._on_feedback(g, fb),
                                  lambda r, g=gid: self._on_goal_result(g, r, False), goal_id=gid)
            self.on_event("goal_sent", goal_id=gid, x=x, y=y, yaw=yaw)
            sends += 1
            t_sent = time.monotonic()
            with self._lock:
                while True:
                    if gid in self._results:
                        status, values, ok = self._results.pop(gid)
                        self.active_goal = None
                        self._feedback_t.pop(gid, None)
                        self._unanswered = 0
                        return self._ending(gid, status, values, ok)
                    if not self._connected or not link.connected or link.epoch != epoch:
                        break  # wait for the connections, then send again
                    now = time.monotonic()
                    fb_t = self._feedback_t.get(gid)
                    if fb_t is None and now - t_sent > self.answer_timeout_s:
                        self.active_goal = None
                        self._lock.release()
                        try:
                            return self._unanswered_goal(gid)
                        finally:
                            self._lock.acquire()
                    last = max(self._pose_t, fb_t or 0.0, t_sent)
                    if fb_t is not None and now - last > self.pose_timeout_s:
                        self._cancel_in_loop(gid)
                        raise RobotError(f"no pose on {self.topics.pose} or /tf and no feedback from "
                                         f"{self.topics.nav_action} for {self.pose_timeout_s:g} s during a goal: canceled it")
                    self._lock.wait(timeout=0.1)
            self.on_event("goal_interrupted", goal_id=gid)

    def _unanswered_goal(self, gid) -> NavResult:
        self.cancel(gid, quiet=True)  # in case it was accepted after all
        self._replace_link()
        self._unanswered += 1
        why = (f"no feedback and no result from {self.topics.nav_action} within {self.answer_timeout_s:g} s "
               "(nav2 rejected the goal, or no action server)")
        self.on_event("goal_unanswered", goal_id=gid, msg=why)
        if self._unanswered >= self.MAX_UNANSWERED:
            raise RobotError(f"{self._unanswered} goals in a row got no answer from {self.topics.nav_action} within "
                             f"{self.answer_timeout_s:g} s: is nav2 running and active (and --nav-action right)?")
        self._goal_details = {"status": "REJECTED", "error_msg": why}
        return NavResult.REJECTED

    def _ending(self, gid, status, values, ok) -> NavResult:
        G = rosmsg.GoalStatus2
        if not ok:  # rosbridge could not send the goal at all: every goal would fail alike
            raise RobotError(f"rosbridge could not send a goal to {self.topics.nav_action} "
                             f"({str(values)[:200] or 'no reason given'}): is nav2_msgs installed beside the bridge?")
        name = G.NAMES[status] if 0 <= status < len(G.NAMES) else str(status)
        details = {"status": name}
        if isinstance(values, dict):
            for key in ("error_code", "error_msg"):
                if key in values:
                    details[key] = values[key]
        self._goal_details = details
        return {G.SUCCEEDED: NavResult.SUCCEEDED, G.ABORTED: NavResult.ABORTED,
                G.CANCELED: NavResult.PREEMPTED}.get(status, NavResult.LOST)

    def cancel(self, goal_id: str | None = None, quiet=False) -> None:
        """Cancel our goal by its id, on the main connection (never behind a running goal)."""
        import roslibpy

        gid = goal_id or self.active_goal
        if gid is None or not self.ros.is_connected:
            return
        roslibpy.ActionClient(self.ros, self.topics.nav_action, rosmsg.NAV_ACTION_TYPE).cancel_goal(gid)
        if not quiet:
            self.on_event("goal_canceled", goal_id=gid)
        time.sleep(0.2)  # let the message leave before a teardown

    def close(self):
        self._closing = True
        self._replace_link()
        super().close()


DEFAULT_DETECTION_TYPE_2 = "std_msgs/msg/String"


def make_robot(url, topics=None, ros=1, **kw) -> RosbridgeRobot:
    """The robot of ``ros`` (1: move_base over rosbridge 1.x, 2: nav2 over rosbridge 2.x)."""
    if ros == 2:
        return Ros2Robot(url, topics, **kw)
    kw.pop("answer_timeout_s", None)
    return RosbridgeRobot(url, topics, **kw)


# ---------------------------------------------------------------------------------------------


def save_state(path, loop, extra) -> None:
    from .fileio import atomic_text

    with atomic_text(path) as fh:
        json.dump({"format": "objsearch-search-state", "loop": loop.state(), **extra}, fh)


def state_identity(world, target) -> dict:
    """What a saved search belongs to: a state is resumed only on the same world, map and target.
    The world is named by the digest of its file's bytes (``world_sha256_16``), not by its path:
    another spelling of the same file is the same world, another file at the same path is not."""
    import hashlib

    import numpy as np

    from .fileio import file_digest

    info = world.map.info
    grid = hashlib.sha256(np.ascontiguousarray(world.map.data).tobytes()).hexdigest()[:16]
    return {"target": target, "world": str(world.path), "world_sha256_16": file_digest(world.path),
            "rooms": [r.id for r in world.rooms],
            "map": {"sha256_16": grid, "resolution": info.resolution, "width": info.width, "height": info.height,
                    "origin": [info.origin_x, info.origin_y]}}


# What SearchLoop.restore reads, and the JSON kind of each (search.py's SearchLoop.state()).
_LOOP_FIELDS = {"room_order": list, "room_index": int, "prob": dict, "explored": dict, "looks": int,
                "viewpoints": int, "rooms_searched": list, "found": bool, "rng": dict}
_KIND_NAMES = {list: "a list", int: "an integer", dict: "an object", bool: "true or false"}
#: the identity keys a state must carry (state_identity), compared with the world's
IDENTITY_KEYS = ("target", "world_sha256_16", "rooms", "map")
MAX_STATE_BYTES = 256 * 2**20  # every room's map as JSON numbers: a house of 8 large rooms is ~10 MB


def load_state(path, identity: dict | None = None) -> dict:
    """A saved search, checked: readable JSON of the right format, for the same target, world and
    map as ``identity`` (each refused by name; a state without them is refused too), with the
    fields a resume needs. :func:`check_loop_state` checks the values against the world."""
    from .fileio import read_json

    doc = read_json(path, "search state", MAX_STATE_BYTES)
    if not isinstance(doc, dict) or doc.get("format") != "objsearch-search-state":
        raise InputError(f"{path}: format: not an objsearch search state")
    if not isinstance(doc.get("loop"), dict):
        raise InputError(f"{path}: loop: missing or not an object (a corrupt search state)")
    for key, kind in _LOOP_FIELDS.items():
        if not isinstance(doc["loop"].get(key), kind) or isinstance(doc["loop"].get(key), bool) and kind is int:
            raise InputError(f"{path}: loop.{key}: missing or not {_KIND_NAMES[kind]} (a corrupt search state)")
    if identity is not None:
        for key in IDENTITY_KEYS:
            if key not in doc:
                raise InputError(f"{path}: {key}: missing: the state does not say which search it belongs to "
                                 "(saved by another version, or edited); start the search again without it")
        if doc.get("target") != identity["target"]:
            raise InputError(f"{path}: target: the saved search is for {doc.get('target')!r}, not {identity['target']!r}"[:300])
        if doc["rooms"] != identity["rooms"]:
            raise InputError(f"{path}: world: the saved search is for other rooms ({', '.join(map(str, doc['rooms']))}) "
                             f"than {identity['world']}'s ({', '.join(identity['rooms'])})"[:300])
        if doc["world_sha256_16"] != identity["world_sha256_16"]:
            raise InputError(f"{path}: world_sha256_16: the saved search was made on another world file than "
                             f"{identity['world']} (or on an earlier version of it)")
        if doc["map"] != identity["map"]:
            raise InputError(f"{path}: map: the saved search was made on another map than {identity['world']}'s")
    return doc


def check_loop_state(d: dict, loop, path) -> None:
    """The ``loop`` of a saved search checked against the world before it is restored: every field's
    type, range and size (a room of the world, a probability map of the room's window with finite
    values in [0, 1], explored cells inside the room's search space, counts >= 0, a numpy generator
    state). One InputError naming the file and the field."""
    import numpy as np

    from .fileio import is_whole
    from .viewpoints import space_window

    def bad(field, why):
        return InputError(f"{path}: loop.{field}: {why} (a corrupt search state)"[:300])

    rooms = {r.id for r in loop.world.rooms}

    def room_list(field, value, unique=False):
        if not isinstance(value, list) or not all(isinstance(r, str) and r in rooms for r in value):
            raise bad(field, "expected a list of the world's room ids")
        if unique and len(set(value)) != len(value):
            raise bad(field, "a room is listed twice")

    room_list("room_order", d["room_order"], unique=True)
    if not is_whole(d["room_index"], 0, len(d["room_order"])):
        raise bad("room_index", f"expected an integer in [0, {len(d['room_order'])}], got {d['room_index']!r}")
    for key, lo in (("looks", 0), ("viewpoints", 0), ("passes", 1), ("pass_looks", 0)):
        if key in d and not is_whole(d[key], lo):
            raise bad(key, f"expected an integer >= {lo}, got {d[key]!r}")
    if not d.get("pass_looks", 0) <= d["looks"]:
        raise bad("pass_looks", "more than looks")
    room_list("rooms_searched", d["rooms_searched"])
    room_list("closed", d.get("closed", []))
    sizes = {}
    for room, prob in d["prob"].items():
        if room not in rooms:
            raise bad(f"prob.{room}", "not a room of the world")
        rs, cs = space_window(loop.world, room, loop.config.sensor)
        sizes[room] = (rs.stop - rs.start) * (cs.stop - cs.start)
        if not isinstance(prob, list) or len(prob) != sizes[room]:
            raise bad(f"prob.{room}", f"expected a list of the {sizes[room]} values of the room's window "
                                      f"(a state of another world, sensor or version)")
        try:
            arr = np.asarray(prob, dtype=float)
        except (TypeError, ValueError):
            raise bad(f"prob.{room}", "expected numbers") from None
        if arr.ndim != 1 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in prob):
            raise bad(f"prob.{room}", "expected numbers")
        if not np.isfinite(arr).all() or (arr < 0).any() or (arr > 1).any():
            raise bad(f"prob.{room}", "expected finite probabilities in [0, 1]")
    for room, cells in d["explored"].items():
        if room not in rooms:
            raise bad(f"explored.{room}", "not a room of the world")
        n = loop.space(room).scene.searchable.size
        if not isinstance(cells, list) or not all(is_whole(c, 0, n - 1) for c in cells):
            raise bad(f"explored.{room}", f"expected cell indices in [0, {n - 1}]")
        if any(b <= a for a, b in zip(cells, cells[1:])):
            raise bad(f"explored.{room}", "expected increasing cell indices")
    blocked = d.get("blocked", [])
    if not isinstance(blocked, list) or not all(
            isinstance(b, list) and len(b) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                         and math.isfinite(v) for v in b) for b in blocked):
        raise bad("blocked", "expected a list of [x, y] positions")
    last = d.get("last_stop")
    if last is not None and not (isinstance(last, list) and len(last) == 2 and all(is_whole(v) for v in last)):
        raise bad("last_stop", "expected null or [row, col]")
    visit = d.get("visit")
    if visit is not None and not (isinstance(visit, list) and len(visit) == 3 and visit[0] in rooms
                                  and all(is_whole(v) for v in visit[1:])):
        raise bad("visit", "expected null or [room, row, col]")
    halved = d.get("visit_halved", [])
    n = sizes.get(visit[0], 0) if visit else 0
    if not isinstance(halved, list) or not all(is_whole(c, 0, max(n - 1, 0)) for c in halved) or (halved and not visit):
        raise bad("visit_halved", "expected cell indices of the visited room's map")
    try:
        type(loop.rng.bit_generator)().state = d["rng"]
    except (TypeError, ValueError, KeyError, OverflowError, AttributeError):
        raise bad("rng", f"not a numpy {type(loop.rng.bit_generator).__name__} generator state") from None


class RobotBody:
    """A rosbridge connection to a robot (:class:`RosbridgeRobot`, or a test double offering
    ``pose()``, ``go_to()``, ``detections()``, ``cancel()``) as the episode driver's :class:`~objsearch.episode.Body`: looks
    are the detections of the target above ``threshold`` within ``look_s`` seconds (or ``detect_fn``,
    the in-process detector), the clock is wall-clock time since the body was made."""

    def __init__(self, bridge, target, look_s=1.0, threshold=0.5, detect_fn=None, clock=time.monotonic):
        self.bridge, self.target, self.look_s, self.threshold, self.detect_fn = bridge, target, look_s, threshold, detect_fn
        self._clock = clock
        self._t0 = clock()
        self.path = []  # (x, y) where the robot planned from and where it looked

    def pose(self):
        x, y, yaw = self.bridge.pose()
        self.path.append((x, y))
        return x, y, yaw

    def go_to(self, x, y, yaw):
        result = self.bridge.go_to(x, y, yaw)
        if result is NavResult.SUCCEEDED:
            self.path.append((x, y))
        return result

    def look(self) -> Sighting:
        from .vocabulary import normalise

        dets = self.detect_fn(self.bridge) if self.detect_fn is not None else self.bridge.detections(self.look_s)
        hits = [d for d in dets if normalise(d.cls) == self.target and d.score >= self.threshold]
        best = max(hits, key=lambda d: d.score) if hits else None
        return Sighting(bool(hits), len(dets), (best.cls, best.score) if best else None)

    def cancel(self):
        self.bridge.cancel()

    def clock(self) -> float:
        return self._clock() - self._t0


def memory_state(doc: dict | None, path) -> dict | None:
    """The ``memory`` of a saved search ({search id, the Adjustment's factors or null}), checked;
    None when the state has none (saved without --memory)."""
    m = (doc or {}).get("memory")
    if m is None:
        return None
    bad = lambda why: InputError(f"{path}: memory: {why} (a corrupt search state)")
    if not isinstance(m, dict) or not isinstance(m.get("search"), str) or not m["search"]:
        raise bad("expected {search, adjust}")
    a = m.get("adjust")
    if a is not None:
        if not isinstance(a, dict):
            raise bad("adjust: expected an object or null")
        for key in ("objects", "floors", "rooms"):
            d = a.get(key, {})
            if not isinstance(d, dict) or not all(isinstance(k, str) and isinstance(v, (int, float)) and not
                                                  isinstance(v, bool) and 0 <= v < float("inf") for k, v in d.items()):
                raise bad(f"adjust.{key}: expected {{id: factor >= 0}}")
    return m


def remember(memory_path, house, target, search_id, fields) -> bool:
    """Append a finished search to the house's memory unless it is there already (a resumed
    search that had been recorded); returns whether it was appended."""
    from . import memory

    if any(r.search == search_id for r in memory.read(memory_path)[0]):
        return False
    memory.append(memory_path, memory.record(house, target, search_id, fields))
    return True


def remember_finished(memory_path, house, target, doc, loop) -> bool:
    """A state that holds a finished search, given again: make sure the memory has it (a run
    stopped between saving the state and appending). The finding look is not in the state: the
    record says where the robot stood, with no support."""
    m = memory_state(doc, memory_path)
    if m is None:
        return False
    from .memory import learned

    fields = learned(loop)
    at = doc.get("found_at") or {}
    fields.update(found=True, shares={}, at={"x": float(at.get("x", 0.0)), "y": float(at.get("y", 0.0)),
                                             "yaw": float(at.get("yaw", 0.0)), "room": loop.room, "support": None})
    return remember(memory_path, house, target, m["search"], fields)


def serve(world, priors, target, config, bridge, emit, state_path=None, look_s=1.0, threshold=0.5,
          detect_fn=None, seed=0, on_update=None, timing=None, planner=None, memory_path=None, house=None) -> Exit:
    """Run a whole search on a robot; returns the outcome. ``emit(kind, **fields)`` gets every event.

    ``bridge`` offers ``pose()``, ``go_to()``, ``detections()``, ``cancel()``, ``publish_map()`` and
    ``publish_markers()`` (:class:`RosbridgeRobot`, or a test double). ``detect_fn(bridge)``, when
    given, replaces topic detections (the in-process detector on camera images). ``on_update(loop,
    path, viewpoint, segment, detected)`` is called after every look (live plots). ``timing``: the
    robot's :class:`~objsearch.search.RobotModel` (speeds, time per look) for the rate planners.
    ``planner``: a planner object or name (objsearch/planners.py; default the paper's ``utility``).
    The search itself is :func:`objsearch.episode.run`, the simulator's driver too.

    ``memory_path``: [beyond] the house's memory (objsearch/memory.py; ``house`` its name there):
    the search starts from the posterior it gives, and its outcome (found or not) is appended when
    it ends. The search's id and the adjustment it started from are saved in the state, so a
    resumed search continues from the same map and is recorded once, when it ends.
    """
    from . import episode
    from .probmap import Adjustment, build_probmap
    from .search import SearchLoop

    identity = state_identity(world, target)
    doc = load_state(state_path, identity) if state_path and os.path.exists(state_path) else None
    mem = None
    if memory_path is not None:
        import uuid

        from . import memory

        mem = memory_state(doc, state_path)
        if mem is None:  # a new search (or a state saved without --memory): the memory as it is now
            hm = memory.for_search(world, priors, target, config, memory.read(memory_path)[0], house)
            a = hm.adjust
            mem = {"search": uuid.uuid4().hex[:16],
                   "adjust": None if a is None else {"objects": a.objects, "floors": a.floors, "rooms": a.rooms}}
    adjust = None if mem is None or mem["adjust"] is None else Adjustment(**mem["adjust"])
    loop = SearchLoop(world, priors, target, config, planner, rng=seed, robot=timing, adjust=adjust)
    found_at = None
    if doc is not None:
        check_loop_state(doc["loop"], loop, state_path)
        try:
            loop.restore(doc["loop"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise InputError(f"{state_path}: loop: a corrupt search state ({type(exc).__name__}: {exc})") from None
        if loop.found:  # a finished search: say what it found, move nothing
            found_at = doc.get("found_at") or {}
            if memory_path is not None:
                remember_finished(memory_path, house, target, doc, loop)
            emit("found", resumed=True, looks=loop.s.looks, **found_at)
            return Exit.FOUND
        emit("resumed", looks=loop.s.looks, room=loop.room)

    def checkpoint(at=None):
        nonlocal found_at
        found_at = at or found_at
        if state_path:
            save_state(state_path, loop, {**identity, **({"found_at": found_at} if found_at else {}),
                                          **({"memory": mem} if mem is not None else {})})

    def handler(signum, frame):
        raise Interrupted(signum)

    body = RobotBody(bridge, target, look_s, threshold, detect_fn)

    ros = getattr(bridge, "ros_version", 1)

    def on_plan(step):  # the viewpoint and its segments for RViz
        bridge.publish_markers(rosmsg.marker_array([step.viewpoint], step.viewpoint.id, step.segments,
                                                  config.sensor.d_max_m, ros=ros))

    def emit_with_details(kind, **fields):  # nav2 says why a goal failed: keep it in the event
        if kind == "unreachable" and hasattr(bridge, "goal_details"):
            fields.update({k: v for k, v in bridge.goal_details().items() if k not in fields})
        emit(kind, **fields)

    found_look = []

    def on_look(loop_, step, seg, detected, pose):
        if detected:
            found_look[:] = [(step, seg), pose]
        if on_update is not None:
            on_update(loop_, body.path, step.viewpoint, seg, detected)

    old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        try:
            house_map, _ = build_probmap(world, priors, target, all_rooms=True, sigma_m=config.sigma_m,
                                         background_scale=config.background_scale, calibration=config.calibration,
                                         rank=config.room_rank, adjust=adjust)
            bridge.publish_map(rosmsg.occupancy_grid(house_map.values, world.map.info, ros=ros))
        except Exception:  # visualisation must never stop a search
            pass
        outcome = episode.run(loop, body, emit_with_details, checkpoint, on_look, on_plan)
        if mem is not None:  # the search is over (found, or every room covered): the memory learns it
            from .memory import learned

            if remember(memory_path, house, target, mem["search"], learned(loop, *(found_look or [None, None]))):
                emit("remembered", memory=str(memory_path), search=mem["search"], found=bool(outcome.found))
        return Exit.FOUND if outcome.found else Exit.NOT_FOUND
    except Interrupted as exc:
        bridge.cancel()
        checkpoint()
        emit("interrupted", signal=signal.Signals(exc.signum).name, state=state_path)
        return Exit.INTERRUPTED
    except RobotError:
        try:
            bridge.cancel()
        finally:
            checkpoint()
        raise
    finally:
        for s, h in old.items():
            signal.signal(s, h)
