# The paper's method (Hernandez et al., IROS 2020; METHOD.md): objsearch's library defaults.
sensor: {d_min_m: 0.8, d_max_m: 3.5, fov_deg: 58.0, segments: 8, occlusion: false}   # Xtion Pro Live
# TurtleBot 2; detect_s: the paper's tables imply 22.4 s per segment including the turn (docs/method.md)
robot: {radius_m: 0.18, speed_mps: 0.2, turn_radps: 0.5, detect_s: 20.0, p_detect: 0.9, p_false: 0.0}
belief:
  rho: 0.85              # eq. (4): a room is covered when C(r) > rho
  sigma_m: 0.3           # [m] eq. (2)'s Gaussian
  background_scale: 1.0  # eq. (2) as written
  calibration: none      # eq. (2) as written; [beyond] support: both lines on one scale
  update: halve          # eq. (10); [beyond] bayes
  miss_rate: 0.2         # update: bayes only
planner:
  name: utility          # eq. (7)-(9)
  params: {beta: 1.0, sigma: 0.9, sigma_mode: relative, distance: euclidean, look_from_here: false}
stop:
  rule: covered          # the search ends when the rooms are covered
  max_time_s: null       # [s] of robot time, null: no budget
  max_looks: 200
