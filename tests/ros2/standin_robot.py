#!/usr/bin/env python3
"""A real rclpy node standing in for a nav2 robot (TurtleBot 4 style) with amcl and a detector.

Runs in the ROS 2 test stack's venv and environment (tests/ros2/setup_ros2.sh's env.sh;
tests/ros2/stack.py starts it):

* ``/map``: nav_msgs/msg/OccupancyGrid, transient-local (latched), read from a map_server YAML + PGM
  as map_server does (the same reading as tests/ros1/fake_turtlebot.py);
* ``/amcl_pose``: geometry_msgs/msg/PoseWithCovarianceStamped, transient-local, republished only
  after the robot moved 0.2 m or pi/6 since the last one (amcl's update_min_d / update_min_a);
* ``/tf``: map -> odom (fixed) and odom -> base_footprint at 20 Hz;
* ``/navigate_to_pose``: a nav2_msgs/action/NavigateToPose server that drives the pose straight to
  the goal at ``--speed`` through free space (no planner, as the ROS 1 stand-in), with feedback
  (current_pose, distance_remaining); ``--abort N`` aborts the Nth goal with ``--abort-code`` /
  ``--abort-msg`` in the result, ``--reject N`` rejects it, ``--hang N`` accepts it and then says
  nothing (no feedback, no result, a cancel refused); a cancel stops a goal (CANCELED);
* detections of ``--target`` at (``--target-x``, ``--target-y``) while the robot stands within
  ``--see-m`` of it, facing it (``--fov-deg``): std_msgs/msg/String JSON (docs/robot.md's format) on
  /objsearch/detections and vision_msgs/msg/Detection2DArray (``results[].hypothesis.class_id`` =
  ``--class-id``, default the target's name) on /detector/detections.

Every goal, cancel and result is appended to ``--log`` (JSON Lines) for the tests to read.
"""

import argparse
import collections
import json
import math
import os
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
from nav2_msgs.action import NavigateToPose
from nav_msgs.msg import OccupancyGrid
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from vision_msgs.msg import Detection2D, Detection2DArray, ObjectHypothesisWithPose

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # tests/: mapgrid
import mapgrid  # noqa: E402

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
RATE_HZ = 20.0


def load_map(yaml_path):
    """OccupancyGrid as map_server's trinary mode builds it (tests/mapgrid.py)."""
    res, w, h, (ox, oy), data = mapgrid.trinary_map(yaml_path)
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info.resolution = res
    grid.info.width, grid.info.height = w, h
    grid.info.origin.position.x, grid.info.origin.position.y = ox, oy
    grid.info.origin.orientation.w = 1.0
    grid.data = data
    return grid


def set_quat(q, yaw):
    q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


class StandinRobot(Node):
    def __init__(self, args):
        super().__init__("standin_robot")
        self.args = args
        self.lock = threading.Lock()
        self.x, self.y, self.yaw = args.x, args.y, args.yaw
        self.moving = False
        self.goals = 0
        self.last_amcl = None
        self.log = open(args.log, "a") if args.log else None
        self.hung = set()
        self.accepted = collections.deque()  # goal numbers, in the order rclpy will execute them
        self.map_pub = self.create_publisher(OccupancyGrid, "/map", LATCHED)
        self.amcl_pub = self.create_publisher(PoseWithCovarianceStamped, "/amcl_pose", LATCHED)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", 10)
        self.str_pub = self.create_publisher(String, "/objsearch/detections", 5)
        self.vis_pub = self.create_publisher(Detection2DArray, "/detector/detections", 5)
        if args.map:
            self.map_pub.publish(load_map(args.map))
        self.publish_amcl(force=True)
        group = ReentrantCallbackGroup()
        self.server = ActionServer(self, NavigateToPose, args.action, execute_callback=self.execute,
                                   goal_callback=self.on_goal, cancel_callback=self.on_cancel, callback_group=group)
        self.create_timer(1.0 / RATE_HZ, self.publish_tf)
        self.create_timer(0.2, self.publish_detections)

    def record(self, **rec):
        if self.log:
            with self.lock:
                self.log.write(json.dumps(rec) + "\n")
                self.log.flush()

    # -- pose: amcl-style and /tf -----------------------------------------------------------

    def pose(self):
        with self.lock:
            return self.x, self.y, self.yaw

    def publish_amcl(self, force=False):
        x, y, yaw = self.pose()
        if not force and self.last_amcl is not None:
            lx, ly, lyaw = self.last_amcl
            turned = abs(math.atan2(math.sin(yaw - lyaw), math.cos(yaw - lyaw)))
            if math.hypot(x - lx, y - ly) < 0.2 and turned < math.pi / 6:
                return  # amcl's update_min_d / update_min_a: no update while (nearly) still
        self.last_amcl = (x, y, yaw)
        m = PoseWithCovarianceStamped()
        m.header.frame_id = "map"
        m.header.stamp = self.get_clock().now().to_msg()
        m.pose.pose.position.x, m.pose.pose.position.y = x, y
        set_quat(m.pose.pose.orientation, yaw)
        self.amcl_pub.publish(m)

    def publish_tf(self):
        if self.args.no_tf:
            return
        x, y, yaw = self.pose()
        now = self.get_clock().now().to_msg()
        # map -> odom: a fixed offset (amcl's correction); odom -> base_footprint: the rest
        ox, oy, oyaw = 1.0, -0.5, 0.3
        c, s = math.cos(-oyaw), math.sin(-oyaw)
        dx, dy = x - ox, y - oy
        bx, by, byaw = c * dx - s * dy, s * dx + c * dy, yaw - oyaw
        msg = TFMessage()
        for parent, child, (tx, ty, tyaw) in (("map", "odom", (ox, oy, oyaw)),
                                               ("odom", self.args.base_frame, (bx, by, byaw))):
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = now, parent, child
            t.transform.translation.x, t.transform.translation.y = tx, ty
            set_quat(t.transform.rotation, tyaw)
            msg.transforms.append(t)
        self.tf_pub.publish(msg)

    # -- detector ---------------------------------------------------------------------------

    def publish_detections(self):
        a = self.args
        with self.lock:
            dx, dy = a.target_x - self.x, a.target_y - self.y
            off = math.atan2(dy, dx) - self.yaw
            facing = abs(math.atan2(math.sin(off), math.cos(off))) <= math.radians(a.fov_deg) / 2
            seen = not self.moving and facing and math.hypot(dx, dy) <= a.see_m
        score = 0.9
        dets = [{"class": a.target, "score": score}] if seen else []
        self.str_pub.publish(String(data=json.dumps({"detections": dets})))
        arr = Detection2DArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.header.frame_id = "camera"
        if seen:
            d = Detection2D()
            h = ObjectHypothesisWithPose()
            h.hypothesis.class_id = a.class_id or a.target
            h.hypothesis.score = score
            d.results.append(h)
            arr.detections.append(d)
        self.vis_pub.publish(arr)

    # -- NavigateToPose -----------------------------------------------------------------------

    def on_goal(self, request):
        with self.lock:
            self.goals += 1
            n = self.goals
        p = request.pose.pose
        self.record(event="goal", n=n, x=p.position.x, y=p.position.y, yaw=mapgrid.yaw_of(p.orientation),
                    frame=request.pose.header.frame_id, behavior_tree=request.behavior_tree)
        if n == self.args.reject:
            self.record(event="result", n=n, status="rejected")
            return GoalResponse.REJECT
        with self.lock:
            self.accepted.append(n)
        return GoalResponse.ACCEPT

    def on_cancel(self, goal_handle):
        gid = bytes(goal_handle.goal_id.uuid).hex()
        hung = gid in self.hung
        self.record(event="cancel", id=gid, accepted=not hung)
        return CancelResponse.REJECT if hung else CancelResponse.ACCEPT

    def execute(self, goal_handle):
        a = self.args
        with self.lock:
            n = self.accepted.popleft()  # the goal callback sees the request only, not its id
        gid = bytes(goal_handle.goal_id.uuid).hex()
        self.record(event="executing", n=n, id=gid)
        p = goal_handle.request.pose.pose
        gx, gy, gyaw = p.position.x, p.position.y, mapgrid.yaw_of(p.orientation)
        result = NavigateToPose.Result()
        if n == a.hang:
            self.hung.add(gid)
            while rclpy.ok():  # accepted, then silence: no feedback, no result, a cancel refused
                time.sleep(0.1)
            return result
        if n == a.abort:
            time.sleep(0.3)
            result.error_code, result.error_msg = a.abort_code, a.abort_msg
            self.record(event="result", n=n, id=gid, status="aborted")
            goal_handle.abort()
            return result
        t_end = time.monotonic() + (a.delay_s if n == a.delay_goal else 0.0)
        while time.monotonic() < t_end:  # planning: standing still, amcl silent
            if goal_handle.is_cancel_requested or not rclpy.ok():
                return self.canceled(goal_handle, n, gid, result)
            time.sleep(1.0 / RATE_HZ)
        with self.lock:
            self.moving = True
        t0 = time.monotonic()
        try:
            step = a.speed / RATE_HZ
            while True:
                if goal_handle.is_cancel_requested or not rclpy.ok():
                    return self.canceled(goal_handle, n, gid, result)
                with self.lock:
                    dx, dy = gx - self.x, gy - self.y
                    d = math.hypot(dx, dy)
                    if d <= step:
                        self.x, self.y = gx, gy
                        break
                    self.yaw = math.atan2(dy, dx)
                    self.x += step * dx / d
                    self.y += step * dy / d
                    x, y, yaw = self.x, self.y, self.yaw
                self.publish_amcl()
                fb = NavigateToPose.Feedback()
                fb.current_pose.header.frame_id = "map"
                fb.current_pose.pose.position.x, fb.current_pose.pose.position.y = x, y
                set_quat(fb.current_pose.pose.orientation, yaw)
                fb.distance_remaining = float(d - step)
                elapsed = time.monotonic() - t0
                fb.navigation_time.sec, fb.navigation_time.nanosec = int(elapsed), int((elapsed % 1) * 1e9)
                goal_handle.publish_feedback(fb)
                time.sleep(1.0 / RATE_HZ)
            with self.lock:
                self.yaw = gyaw
            self.publish_amcl()
        finally:
            with self.lock:
                self.moving = False
        self.record(event="result", n=n, id=gid, status="succeeded")
        goal_handle.succeed()
        return result

    def canceled(self, goal_handle, n, gid, result):
        self.record(event="result", n=n, id=gid, status="canceled")
        goal_handle.canceled()
        return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", help="map_server YAML to publish on /map")
    ap.add_argument("--x", type=float, default=0.0)
    ap.add_argument("--y", type=float, default=0.0)
    ap.add_argument("--yaw", type=float, default=0.0)
    ap.add_argument("--speed", type=float, default=2.0, help="[m/s] (fast: the tests wait for it)")
    ap.add_argument("--delay-s", type=float, default=0.0, help="stand still this long before moving ...")
    ap.add_argument("--delay-goal", type=int, default=1, help="... on the Nth goal (1 = first)")
    ap.add_argument("--abort", type=int, default=0, help="abort the Nth goal (1 = first)")
    ap.add_argument("--abort-code", type=int, default=9000, help="the aborted result's error_code")
    ap.add_argument("--abort-msg", default="stand-in robot: goal aborted (test)")
    ap.add_argument("--reject", type=int, default=0, help="reject the Nth goal")
    ap.add_argument("--hang", type=int, default=0, help="accept the Nth goal, then never answer")
    ap.add_argument("--action", default="/navigate_to_pose")
    ap.add_argument("--base-frame", default="base_footprint")
    ap.add_argument("--target", default="cup")
    ap.add_argument("--class-id", default="", help="Detection2DArray's class_id (default: --target)")
    ap.add_argument("--target-x", type=float, default=0.0)
    ap.add_argument("--target-y", type=float, default=0.0)
    ap.add_argument("--see-m", type=float, default=3.0)
    ap.add_argument("--fov-deg", type=float, default=58.0)
    ap.add_argument("--no-tf", action="store_true")
    ap.add_argument("--log")
    args = ap.parse_args()
    rclpy.init()
    node = StandinRobot(args)
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    print("standin_robot ready", flush=True)
    try:
        executor.spin()
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
