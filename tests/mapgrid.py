"""A map_server map as the ROS 1 and ROS 2 stand-in robots publish it (tests/ros1/fake_turtlebot.py,
tests/ros2/standin_robot.py): plain Python, no numpy, since each runs in its ROS's own interpreter.

The stand-ins import it as a top-level module (their folder's parent on sys.path)."""

import math
import os

import yaml


def read_pgm(path):
    """(width, height, bytes) of a binary (P5) PGM, 8-bit."""
    with open(path, "rb") as fh:
        data = fh.read()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    if fields[0] != b"P5" or int(fields[3]) > 255:
        raise SystemExit(f"{path}: expected an 8-bit binary PGM (P5)")
    w, h = int(fields[1]), int(fields[2])
    return w, h, data[pos + 1:pos + 1 + w * h]


def trinary_map(yaml_path):
    """The OccupancyGrid's fields as map_server's trinary mode builds them (negate 0: p = (255 - v) /
    255; 100 above occupied_thresh, 0 below free_thresh, -1 between): ``(resolution, width, height,
    (origin x, origin y), data)``, data row 0 the image's bottom row, as ROS has it."""
    with open(yaml_path) as fh:
        doc = yaml.safe_load(fh)
    w, h, px = read_pgm(os.path.join(os.path.dirname(yaml_path), doc["image"]))
    occ, free = doc.get("occupied_thresh", 0.65), doc.get("free_thresh", 0.196)
    data = []
    for row in range(h - 1, -1, -1):
        for col in range(w):
            p = (255 - px[row * w + col]) / 255.0
            data.append(100 if p > occ else 0 if p < free else -1)
    return float(doc["resolution"]), w, h, (float(doc["origin"][0]), float(doc["origin"][1])), data


def yaw_of(q):
    """The yaw [rad] of a quaternion message (x, y, z, w)."""
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
