"""What the ROS 1 and ROS 2 test stacks (tests/ros1/stack.py, tests/ros2/stack.py) share: a free
port, the environment a stack's env.sh sets, and a set of named processes, each started into its
own session with its log in the stack's folder, and stopped by its PID."""

from __future__ import annotations

import shlex
import signal
import socket
import subprocess
import time
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sourced_env(env_sh: Path) -> dict:
    """The environment after ``source env_sh`` from a bare PATH (nothing of the caller's leaks in)."""
    out = subprocess.run(["bash", "-c", f"source {shlex.quote(str(env_sh))} && env -0"], capture_output=True,
                         check=True, env={"PATH": "/usr/bin:/bin"}).stdout
    return dict(x.split("=", 1) for x in out.decode().split("\0") if "=" in x)


class Processes:
    """Named processes of one stack: ``self.tmp`` holds their logs, ``self.env`` is their environment."""

    START_TIMEOUT_S = 30.0
    LOG_TAIL = 2000  #: characters of a log quoted when a process exits or is not ready

    def __init__(self, tmp: Path, env: dict):
        self.tmp = Path(tmp)
        self.env = env
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name, argv, ready=None, timeout=None):
        """Start ``argv`` as ``name``; with ``ready`` (a callable), wait until it returns true, the
        process exits, or ``timeout`` [s] passes (the last two raise RuntimeError with the log's tail)."""
        timeout = self.START_TIMEOUT_S if timeout is None else timeout
        with open(self.tmp / f"{name}.log", "ab") as log:  # the child keeps its own descriptor
            p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=self.env, cwd=self.tmp,
                                 start_new_session=True)
        self.procs[name] = p
        if ready is not None:
            t0 = time.monotonic()
            while not ready():
                if p.poll() is not None:
                    raise RuntimeError(f"{name} exited with {p.returncode}: {self.log(name)[-self.LOG_TAIL:]}")
                if time.monotonic() - t0 > timeout:
                    raise RuntimeError(f"{name} not ready within {timeout:g} s: {self.log(name)[-self.LOG_TAIL:]}")
                time.sleep(0.1)
        return p

    def log(self, name) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def stop(self, name, sig=signal.SIGINT, timeout=10.0):
        p = self.procs.pop(name, None)
        if p is None or p.poll() is not None:
            return
        p.send_signal(sig)
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)

    def kill(self, name):
        self.stop(name, signal.SIGKILL)

    def close(self):
        for name in reversed(list(self.procs)):
            self.stop(name)
