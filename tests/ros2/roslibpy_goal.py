"""One NavigateToPose goal through a rosbridge 2.x server with plain roslibpy 2.x (no objsearch code):
the stack's own check, apart from serve-robot's client. Run with the project's python (roslibpy's
twisted reactor runs once per process, hence a process per goal):

    python tests/ros2/roslibpy_goal.py URL X Y [--cancel-after S] [--timeout S] [--hold]

Prints one JSON line: {"outcome": "result"|"error"|"timeout", "status": GoalStatus code or null,
"values": the result, "feedback": how many feedback messages came}. With ``--hold`` it first prints
{"sent": id} and waits for a line on stdin before waiting for the result (a second client, held
while the test does something else).
"""

import argparse
import json
import sys
import threading
from urllib.parse import urlparse

import roslibpy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("x", type=float)
    ap.add_argument("y", type=float)
    ap.add_argument("--action", default="/navigate_to_pose")
    ap.add_argument("--cancel-after", type=float, default=None)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--hold", action="store_true")
    a = ap.parse_args()
    u = urlparse(a.url)
    ros = roslibpy.Ros(host=u.hostname, port=u.port)
    ros.run(timeout=20)
    done = threading.Event()
    out = {"outcome": "timeout", "status": None, "values": None, "feedback": 0}

    def on_result(r):
        out.update(outcome="result", status=int(r["status"].value), values=r["values"])
        done.set()

    def on_feedback(_):
        out["feedback"] += 1

    def on_error(e):
        out.update(outcome="error", values=e if isinstance(e, (dict, str)) else repr(e))
        if isinstance(e, dict) and "status" in e:
            out["status"] = int(getattr(e["status"], "value", e["status"]))
        done.set()

    client = roslibpy.ActionClient(ros, a.action, "nav2_msgs/action/NavigateToPose")
    goal = {"pose": {"header": {"frame_id": "map"},
                     "pose": {"position": {"x": a.x, "y": a.y, "z": 0.0}, "orientation": {"w": 1.0}}},
            "behavior_tree": ""}
    gid = client.send_goal(goal, on_result, on_feedback, on_error)
    if a.hold:
        print(json.dumps({"sent": gid}), flush=True)
        sys.stdin.readline()
    if a.cancel_after is not None and not done.wait(a.cancel_after):
        client.cancel_goal(gid)
    done.wait(a.timeout)
    print(json.dumps(out, default=str), flush=True)
    ros.close()
    # the reactor's thread may hold the process on a blocked connection: leave at once
    sys.stdout.flush()
    import os

    os._exit(0)


if __name__ == "__main__":
    main()
