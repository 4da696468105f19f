goals:
- seq: 0
  x: 5.575
  y: -4.275
  yaw: 0.0
  frame_id: map
  qz: 0.0
  qw: 1.0
  viewpoint: 1
  segment: 0
