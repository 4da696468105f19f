goals:
- seq: 0
  x: 6.025
  y: -4.925
  yaw: 0.0
  frame_id: map
  qz: 0.0
  qw: 1.0
  viewpoint: 0
  segment: 0
