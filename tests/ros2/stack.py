"""Start and stop the real ROS 2 test stack (the rclpy stand-in robot, rosapi, rosbridge_websocket
2.1.0) on 127.0.0.1 with a free port and a DDS domain of its own; every process is stopped by its PID.

Needs the stack that tests/ros2/setup_ros2.sh builds (``OBJSEARCH_ROS2_PREFIX``, default
/opt/objsearch-ros2). DDS stays on the loopback (its env.sh: a Fast DDS profile with one UDPv4
transport whitelisting 127.0.0.1); :func:`udp_sockets` lists what each process bound, for the tests
to check.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import time
from pathlib import Path

from ..processes import Processes, sourced_env

HERE = Path(__file__).resolve().parent
PREFIX = Path(os.environ.get("OBJSEARCH_ROS2_PREFIX", "/opt/objsearch-ros2"))
PYTHON = PREFIX / "venv" / "bin" / "python"
RB = PREFIX / "src" / "rosbridge_suite-2.1.0"


def missing() -> str | None:
    """Why the stack cannot run here, or None."""
    if not (PREFIX / "ready").exists() or not (PREFIX / "env.sh").exists():
        return f"no ROS 2 test stack in {PREFIX}: run tests/ros2/setup_ros2.sh (see docs/testing.md)"
    return None


def claim_domain() -> tuple[int, object]:
    """A DDS domain id of this stack's own, and the open lock file that holds it: parallel test
    workers (their bridges and robots) must not see each other's graph, nor a stray ROS 2 process
    on the default domain 0. Ids 30..99 (each participant's ports are 7400 + 250 * id + offsets,
    all under 65535), each claimed with an exclusive flock for the stack's lifetime."""
    import fcntl

    for d in range(30, 100):
        fh = open(f"/tmp/objsearch-ros2-domain-{d}.lock", "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return d, fh
        except OSError:
            fh.close()
    raise RuntimeError("no free DDS domain id in 30..99 (/tmp/objsearch-ros2-domain-*.lock)")


def stack_env(tmp: Path, domain: int) -> dict:
    """The environment of env.sh, with a private ROS_HOME and the stack's domain id."""
    env = sourced_env(PREFIX / "env.sh")
    home = tmp / "ros_home"
    home.mkdir(exist_ok=True)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_HOME=str(home), ROS_LOG_DIR=str(home / "log"), PYTHONUNBUFFERED="1",
               LANG="C.UTF-8", RCUTILS_LOGGING_BUFFERED_STREAM="0")
    return env


class Stack(Processes):
    START_TIMEOUT_S = 60.0
    LOG_TAIL = 3000

    def __init__(self, tmp: Path):
        self.domain, self._domain_lock = claim_domain()
        super().__init__(tmp, stack_env(Path(tmp), self.domain))
        self.bridge_port = None
        self.new_thread_goals = False

    def close(self):
        super().close()
        self._domain_lock.close()

    # -- the graph -----------------------------------------------------------------------------

    def up(self, robot_args=(), new_thread_goals=False, rosapi=True):
        """The stand-in robot, rosapi and the bridge; ``new_thread_goals``: the bridge's
        send_action_goals_in_new_thread (false is 2.1.0's default: a running goal blocks its
        connection)."""
        self.new_thread_goals = new_thread_goals
        self.start("robot", [str(PYTHON), str(HERE / "standin_robot.py"), "--log", str(self.tmp / "robot.jsonl"),
                             *map(str, robot_args)], ready=lambda: "standin_robot ready" in self.log("robot"))
        if rosapi:
            # rosapi says nothing when it is up: the bridge's call of /rosapi/topics below waits for it
            self.start("rosapi", [str(PYTHON), str(RB / "rosapi/scripts/rosapi_node")])
        self.start_bridge()
        self.wait_bridge_sees_robot()
        if rosapi:
            self.wait_rosapi()
        return self

    def start_bridge(self, port=None):
        """rosbridge_websocket on 127.0.0.1. A first start asks for port 0 and reads the port the
        server bound from its own log line (no race with other processes for a free port); a restart
        binds the same port again, which its clients reconnect to (the server itself retries while
        the old socket lingers)."""
        argv = [str(PYTHON), str(RB / "rosbridge_server/scripts/rosbridge_websocket.py"),
                "--port", str(port or self.bridge_port or 0), "--address", "127.0.0.1", "--retry_startup_delay", "1",
                "--ros-args", "-p", f"send_action_goals_in_new_thread:={'true' if self.new_thread_goals else 'false'}"]
        marker = re.compile(r"Rosbridge WebSocket server started on port (\d+)")
        before = len(marker.findall(self.log("rosbridge")))

        def ready():
            found = marker.findall(self.log("rosbridge"))
            if len(found) <= before:
                return False
            self.bridge_port = int(found[-1])
            try:
                with socket.create_connection(("127.0.0.1", self.bridge_port), timeout=0.2):
                    return True
            except OSError:
                return False

        self.start("rosbridge", argv, ready=ready)

    def wait_bridge_sees_robot(self, timeout=60.0):
        """Until a message of the robot's reaches a websocket client through the bridge: the bridge's
        DDS participant has discovered the robot's. Before that, rosbridge 2.1.0 loses a goal: its
        send_action_goal waits 1 s for the action server, then sends the goal anyway, to a server it
        has not matched, and waits for the answer forever (measured: the first goal right after the
        stack came up, about 1 in 8 times)."""
        from websockets.sync.client import connect

        deadline = time.monotonic() + timeout
        with connect(self.url, open_timeout=timeout, close_timeout=1) as ws:
            # the stand-in publishes its String detections at 5 Hz whatever it sees
            ws.send(json.dumps({"op": "subscribe", "id": "stack-ready", "topic": "/objsearch/detections",
                                "type": "std_msgs/msg/String"}))
            while time.monotonic() < deadline:
                try:
                    msg = json.loads(ws.recv(timeout=1.0))
                except TimeoutError:
                    continue
                if msg.get("op") == "publish" and msg.get("topic") == "/objsearch/detections":
                    ws.send(json.dumps({"op": "unsubscribe", "id": "stack-ready", "topic": "/objsearch/detections"}))
                    return
        raise RuntimeError(f"the bridge saw nothing of the robot within {timeout:g} s: {self.log('rosbridge')[-2000:]}")

    def wait_rosapi(self, timeout=60.0):
        """Until rosapi answers through the bridge (its node discovered, its services up)."""
        deadline = time.monotonic() + timeout
        last = None
        while time.monotonic() < deadline:
            try:
                r = self.call_service("/rosapi/topics", "rosapi_msgs/srv/Topics", {}, timeout=5.0)
                if r.get("result"):
                    return r["values"]
                last = r
            except (OSError, TimeoutError) as e:
                last = e
            time.sleep(0.3)
        raise RuntimeError(f"rosapi not answering through the bridge within {timeout:g} s: {last}; "
                           f"{self.log('rosapi')[-2000:]}")

    @property
    def url(self):
        return f"ws://127.0.0.1:{self.bridge_port}"

    # -- the raw rosbridge protocol, for the stack's own checks --------------------------------

    def call_service(self, service, srv_type, args, timeout=10.0):
        """One call_service over a fresh websocket (the protocol as is, no client library)."""
        from websockets.sync.client import connect

        with connect(self.url, open_timeout=timeout, close_timeout=1) as ws:
            ws.send(json.dumps({"op": "call_service", "id": "stack-check", "service": service, "type": srv_type,
                                "args": args}))
            deadline = time.monotonic() + timeout
            while True:
                msg = json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic())))
                if msg.get("op") == "service_response" and msg.get("id") == "stack-check":
                    return msg

    def robot_events(self):
        path = self.tmp / "robot.jsonl"
        return [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []

    def ros_python(self, code, *args, timeout=60):
        """Run an rclpy snippet (the stack's python and environment); returns stdout."""
        r = subprocess.run([str(PYTHON), "-c", code, *map(str, args)], capture_output=True, text=True,
                           env=self.env, timeout=timeout, cwd=self.tmp)
        if r.returncode != 0:
            raise RuntimeError(f"rclpy snippet failed ({r.returncode}): {r.stderr[-3000:]}")
        return r.stdout

    def pids(self):
        return {name: p.pid for name, p in self.procs.items() if p.poll() is None}


def _inodes(pid: int) -> set[int]:
    out = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(int(target[8:-1]))
    return out


def _parse_addr(hexaddr: str) -> tuple[str, int]:
    host, port = hexaddr.split(":")
    raw = bytes.fromhex(host)
    if len(raw) == 4:
        ip = socket.inet_ntop(socket.AF_INET, raw[::-1])  # /proc prints the address little-endian
    else:  # udp6: four 32-bit words, each little-endian
        ip = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))
    return ip, int(port, 16)


def udp_sockets(pid: int) -> list[tuple[str, str, int]]:
    """(family, local address, port) of every UDP socket process ``pid`` holds, from /proc/net/udp
    and udp6 (the sockets matched by inode)."""
    mine = _inodes(pid)
    out = []
    for fam in ("udp", "udp6"):
        for line in Path(f"/proc/{pid}/net/{fam}").read_text().splitlines()[1:]:
            f = line.split()
            if int(f[9]) in mine:
                ip, port = _parse_addr(f[1])
                out.append((fam, ip, port))
    return out


def igmp_groups() -> dict[str, list[str]]:
    """Multicast groups joined per interface, from /proc/net/igmp (this network namespace)."""
    out: dict[str, list[str]] = {}
    dev = None
    for line in Path("/proc/net/igmp").read_text().splitlines()[1:]:
        if not line.startswith(("\t", " ")):
            dev = line.split()[1].rstrip(":")
            out.setdefault(dev, [])
        elif dev is not None:
            group = line.split()[0]
            if len(group) == 8:
                out[dev].append(socket.inet_ntop(socket.AF_INET, bytes.fromhex(group)[::-1]))
    return out
