goals:
- seq: 0
  x: 5.175
  y: 0.975
  yaw: 0.0
  frame_id: map
  qz: 0.0
  qw: 1.0
  viewpoint: 0
  segment: 0
