"""Start and stop the real ROS 1 test stack (rosmaster, rosapi, rosbridge, rosauth, the stand-in
TurtleBot) on 127.0.0.1 with free ports; every process is stopped by its PID.

Needs the stack that tests/ros1/setup_ros1.sh builds (``OBJSEARCH_ROS1``, default /opt/objsearch-ros1).
"""

from __future__ import annotations

import os
import socket
import subprocess
import xmlrpc.client
from pathlib import Path

from ..processes import Processes, free_port, sourced_env

HERE = Path(__file__).resolve().parent
PREFIX = Path(os.environ.get("OBJSEARCH_ROS1", "/opt/objsearch-ros1"))
ROS_PYTHON = "/usr/bin/python3"


def missing() -> str | None:
    """Why the stack cannot run here, or None."""
    if not Path("/usr/bin/rosmaster").exists():
        return "no /usr/bin/rosmaster (Debian's ros-core): run tests/ros1/setup_ros1.sh as root"
    if not (PREFIX / "ready").exists() or not (PREFIX / "env.sh").exists():
        return f"no ROS 1 test stack in {PREFIX}: run tests/ros1/setup_ros1.sh as root"
    return None


def stack_env(tmp: Path, master_port: int) -> dict:
    """The environment of env.sh, plus loopback-only ROS settings and a private ROS_HOME."""
    env = sourced_env(PREFIX / "env.sh")
    env.pop("ROS_HOSTNAME", None)
    home = tmp / "ros_home"
    home.mkdir(exist_ok=True)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{master_port}", ROS_IP="127.0.0.1", ROS_HOME=str(home),
               ROS_LOG_DIR=str(home / "log"), PYTHONUNBUFFERED="1", LANG="C.UTF-8")
    return env


class Stack(Processes):
    def __init__(self, tmp: Path):
        self.master_port = free_port()
        super().__init__(tmp, stack_env(Path(tmp), self.master_port))
        self.bridge_port = None
        self.secret_file = None

    # -- the graph -----------------------------------------------------------------------------

    def call_master(self, method, *args):
        """One call of the master's XML-RPC API (the proxy's socket closed after it)."""
        with xmlrpc.client.ServerProxy(f"http://127.0.0.1:{self.master_port}") as m:
            return getattr(m, method)("/test", *args)

    def _master_up(self):
        try:
            return self.call_master("getSystemState")[0] == 1
        except OSError:
            return False

    def _has_service(self, name):
        try:
            code, _, uri = self.call_master("lookupService", name)
            return code == 1
        except OSError:
            return False

    def _has_topic_publisher(self, topic):
        try:
            _, _, state = self.call_master("getSystemState")
        except OSError:
            return False
        return any(t == topic and nodes for t, nodes in state[0])

    def up(self, robot_args=(), authenticate=False, secret="0123456789abcdef", hide_vision_msgs=False):
        if hide_vision_msgs:
            # the packages the bridge finds by manifest: rosbridge_suite's and rosauth, not vision_msgs
            # (the Python classes stay importable, so the stand-in robot still publishes them)
            self.env["ROS_PACKAGE_PATH"] = f"{PREFIX}/src/rosbridge_suite:{PREFIX}/src/rosauth:/usr/share"
        self.start("rosmaster", ["/usr/bin/rosmaster", "--core", "-p", str(self.master_port)], ready=self._master_up)
        if authenticate:
            self.secret_file = self.tmp / "secret.txt"
            self.secret_file.write_text(secret + "\n")  # rosauth: exactly 16 characters on one line
            self.call_master("setParam", "/ros_mac_authentication/secret_file_location", str(self.secret_file))
            self.start("rosauth", [str(PREFIX / "bin" / "ros_mac_authentication")],
                       ready=lambda: self._has_service("/authenticate"))
        self.start("rosapi", [ROS_PYTHON, str(PREFIX / "src/rosbridge_suite/rosapi/scripts/rosapi_node")],
                   ready=lambda: self._has_service("/rosapi/topic_type"))
        self.start("robot", [ROS_PYTHON, str(HERE / "fake_turtlebot.py"), "--log", str(self.tmp / "robot.jsonl"),
                             *map(str, robot_args)], ready=lambda: "fake_turtlebot ready" in self.log("robot"))
        self.start_bridge(authenticate)
        return self

    def start_bridge(self, authenticate=False, port=None):
        # a fresh port may be taken by another test's process between free_port() and the bridge's
        # bind (parallel workers): then the bridge exits, and a first start tries another port; a
        # restart keeps its port, which its clients reconnect to
        fresh = port is None and self.bridge_port is None
        for attempt in range(3 if fresh else 1):
            self.bridge_port = port or self.bridge_port or free_port()
            argv = [ROS_PYTHON, str(HERE / "rosbridge_loopback.py"), str(self.bridge_port)]
            if authenticate:
                argv.append("--authenticate")
            # ready when *this* process says it listens (the log is appended to across restarts)
            # and the port answers: a connect alone may reach another process on a reused port
            marker = f"rosbridge ready ws://127.0.0.1:{self.bridge_port}"
            before = self.log("rosbridge").count(marker)

            def ready():
                if self.log("rosbridge").count(marker) <= before:
                    return False
                try:
                    with socket.create_connection(("127.0.0.1", self.bridge_port), timeout=0.2):
                        return True
                except OSError:
                    return False

            try:
                self.start("rosbridge", argv, ready=ready)
                return
            except RuntimeError:
                self.kill("rosbridge")
                if attempt == (2 if fresh else 0):
                    raise
                self.bridge_port = None

    @property
    def url(self):
        return f"ws://127.0.0.1:{self.bridge_port}"

    def robot_events(self):
        import json

        path = self.tmp / "robot.jsonl"
        return [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []

    def ros_python(self, code, *args, timeout=60):
        """Run a rospy snippet (Debian's python, this stack's environment); returns stdout."""
        r = subprocess.run([ROS_PYTHON, "-c", code, *map(str, args)], capture_output=True, text=True, env=self.env,
                           timeout=timeout, cwd=self.tmp)
        if r.returncode != 0:
            raise RuntimeError(f"rospy snippet failed ({r.returncode}): {r.stderr[-3000:]}")
        return r.stdout
