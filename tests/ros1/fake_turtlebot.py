#!/usr/bin/env python3
"""A real rospy node standing in for a TurtleBot 2 with amcl, move_base and a detector.

Runs with Debian's /usr/bin/python3 against a real rosmaster (tests/integration/test_ros1.py starts it):

* ``/map``: nav_msgs/OccupancyGrid, latched, read from a map_server YAML + PGM (as map_server);
* ``/amcl_pose``: PoseWithCovarianceStamped, latched, republished only after the robot moved
  0.2 m or pi/6 since the last one (amcl's update_min_d / update_min_a);
* ``/tf``: map -> odom (fixed) and odom -> base_footprint at 20 Hz, as amcl and odometry do;
* ``move_base``: an actionlib SimpleActionServer (MoveBaseAction) that waits ``--delay-s``
  standing still (planning) on goal ``--delay-goal``, then drives straight to the goal at ``--speed`` and turns, publishing
  feedback; ``--abort N`` aborts the Nth goal; a preempt or cancel stops it;
* detections of ``--target`` at (``--target-x``, ``--target-y``) whenever the robot stands within
  ``--see-m`` of it, facing it (``--fov-deg``), on three topics in the three types serve-robot reads.

Every goal and cancel it receives is appended to ``--log`` (JSON Lines) for the tests to read.
"""

import argparse
import json
import math
import os
import sys
import threading

import actionlib
import rospy
from actionlib_msgs.msg import GoalID
from darknet_ros_msgs.msg import BoundingBox, BoundingBoxes
from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseFeedback, MoveBaseResult
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from vision_msgs.msg import Detection2D, Detection2DArray, ObjectHypothesisWithPose

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # tests/: mapgrid
import mapgrid  # noqa: E402

COCO_CUP = 41  # COCO's contiguous id of "cup", as YOLO-family nodes publish it in vision_msgs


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


def quat(yaw):
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


class FakeTurtleBot:
    def __init__(self, args):
        self.args = args
        self.lock = threading.Lock()
        self.x, self.y, self.yaw = args.x, args.y, args.yaw
        self.moving = False
        self.goals = 0
        self.last_amcl = None
        self.log = open(args.log, "a") if args.log else None
        self.map_pub = rospy.Publisher("/map", OccupancyGrid, queue_size=1, latch=True)
        self.amcl_pub = rospy.Publisher("/amcl_pose", PoseWithCovarianceStamped, queue_size=1, latch=True)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=10)
        self.det_pubs = {
            "string": rospy.Publisher("/objsearch/detections", String, queue_size=5),
            "vision": rospy.Publisher("/detector/detections", Detection2DArray, queue_size=5),
            "darknet": rospy.Publisher("/darknet_ros/bounding_boxes", BoundingBoxes, queue_size=5),
        }
        rospy.Subscriber("/move_base/cancel", GoalID, self.on_cancel)
        if args.map:
            self.map_pub.publish(load_map(args.map))
        self.server = actionlib.SimpleActionServer("move_base", MoveBaseAction, execute_cb=self.execute, auto_start=False)
        self.server.start()
        self.publish_amcl(force=True)
        rospy.Timer(rospy.Duration(0.05), lambda e: self.publish_tf())
        rospy.Timer(rospy.Duration(0.2), lambda e: self.publish_detections())

    def record(self, **rec):
        if self.log:
            self.log.write(json.dumps(rec) + "\n")
            self.log.flush()

    def on_cancel(self, msg):
        self.record(event="cancel", id=msg.id, stamp=msg.stamp.to_sec())

    # -- pose: amcl-style and /tf -----------------------------------------------------------

    def publish_amcl(self, force=False):
        with self.lock:
            x, y, yaw = self.x, self.y, self.yaw
        if not force and self.last_amcl is not None:
            lx, ly, lyaw = self.last_amcl
            turned = abs(math.atan2(math.sin(yaw - lyaw), math.cos(yaw - lyaw)))
            if math.hypot(x - lx, y - ly) < 0.2 and turned < math.pi / 6:
                return  # amcl's update_min_d / update_min_a: no update while (nearly) still
        self.last_amcl = (x, y, yaw)
        m = PoseWithCovarianceStamped()
        m.header.frame_id = "map"
        m.header.stamp = rospy.Time.now()
        m.pose.pose.position.x, m.pose.pose.position.y = x, y
        (m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z,
         m.pose.pose.orientation.w) = quat(yaw)
        self.amcl_pub.publish(m)

    def publish_tf(self):
        if self.args.no_tf:
            return
        with self.lock:
            x, y, yaw = self.x, self.y, self.yaw
        now = rospy.Time.now()
        # map -> odom: a fixed offset (amcl's correction); odom -> base_footprint: the rest
        ox, oy, oyaw = 1.0, -0.5, 0.3
        c, s = math.cos(-oyaw), math.sin(-oyaw)
        dx, dy = x - ox, y - oy
        bx, by, byaw = c * dx - s * dy, s * dx + c * dy, yaw - oyaw
        msg = TFMessage()
        for parent, child, (tx, ty, tyaw) in (("map", "odom", (ox, oy, oyaw)), ("odom", "base_footprint", (bx, by, byaw))):
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = now, parent, child
            t.transform.translation.x, t.transform.translation.y = tx, ty
            (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
             t.transform.rotation.w) = quat(tyaw)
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
        self.det_pubs["string"].publish(String(data=json.dumps({"detections": dets})))
        arr = Detection2DArray()
        arr.header.stamp = rospy.Time.now()
        if seen:
            d = Detection2D()
            d.results.append(ObjectHypothesisWithPose(id=COCO_CUP, score=score))
            arr.detections.append(d)
        self.det_pubs["vision"].publish(arr)
        bb = BoundingBoxes()
        bb.header.stamp = rospy.Time.now()
        if seen:
            bb.bounding_boxes.append(BoundingBox(probability=score, xmin=300, ymin=220, xmax=340, ymax=260, id=COCO_CUP,
                                                 Class=a.target))
        self.det_pubs["darknet"].publish(bb)

    # -- move_base --------------------------------------------------------------------------

    def execute(self, goal):
        a = self.args
        self.goals += 1
        n = self.goals
        p = goal.target_pose.pose
        gx, gy, gyaw = p.position.x, p.position.y, mapgrid.yaw_of(p.orientation)
        self.record(event="goal", n=n, x=gx, y=gy, yaw=gyaw, frame=goal.target_pose.header.frame_id)
        rate = rospy.Rate(20)
        if a.abort == n:
            rospy.sleep(0.3)
            self.record(event="result", n=n, status="aborted")
            self.server.set_aborted(MoveBaseResult(), "aborted (test)")
            return
        t_end = rospy.Time.now() + rospy.Duration(a.delay_s if n == a.delay_goal else 0.0)
        while rospy.Time.now() < t_end:  # planning: standing still, amcl silent
            if self.server.is_preempt_requested() or rospy.is_shutdown():
                return self.preempted(n)
            rate.sleep()
        with self.lock:
            self.moving = True
        try:
            step = a.speed / 20.0
            while True:
                if self.server.is_preempt_requested() or rospy.is_shutdown():
                    return self.preempted(n)
                with self.lock:
                    dx, dy = gx - self.x, gy - self.y
                    d = math.hypot(dx, dy)
                    if d <= step:
                        self.x, self.y = gx, gy
                        break
                    self.yaw = math.atan2(dy, dx)
                    self.x += step * dx / d
                    self.y += step * dy / d
                self.publish_amcl()
                fb = MoveBaseFeedback()
                fb.base_position.header.frame_id = "map"
                fb.base_position.pose.position.x, fb.base_position.pose.position.y = self.x, self.y
                self.server.publish_feedback(fb)
                rate.sleep()
            with self.lock:
                self.yaw = gyaw
            self.publish_amcl()
        finally:
            with self.lock:
                self.moving = False
        self.record(event="result", n=n, status="succeeded")
        self.server.set_succeeded(MoveBaseResult(), "goal reached")

    def preempted(self, n):
        self.record(event="result", n=n, status="preempted")
        self.server.set_preempted(MoveBaseResult(), "preempted")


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
    ap.add_argument("--target", default="cup")
    ap.add_argument("--target-x", type=float, default=0.0)
    ap.add_argument("--target-y", type=float, default=0.0)
    ap.add_argument("--see-m", type=float, default=3.0)
    ap.add_argument("--fov-deg", type=float, default=58.0)
    ap.add_argument("--no-tf", action="store_true")
    ap.add_argument("--log")
    args = ap.parse_args(rospy.myargv()[1:])
    rospy.init_node("fake_turtlebot")
    FakeTurtleBot(args)
    print("fake_turtlebot ready", flush=True)
    rospy.spin()


if __name__ == "__main__":
    main()
