# The paper's settings (Hernandez et al., IROS 2020; METHOD.md), objsearch's defaults.
sensor: {d_min_m: 0.8, d_max_m: 3.5, fov_deg: 58.0, segments: 8, occlusion: false}   # Xtion Pro Live
# TurtleBot 2; detect_s: the paper's tables imply 22.4 s per segment including the turn (docs/method.md)
robot: {radius_m: 0.18, speed_mps: 0.2, turn_radps: 0.5, detect_s: 20.0, p_detect: 0.9, p_false: 0.0}
search:
  beta: 1.0              # Shubina & Tsotsos 2010
  sigma: 0.9             # best segments: p >= 0.9 x best segment (relative)
  sigma_mode: relative
  rho: 0.85
  distance: euclidean
  update: halve          # eq. (10)
  miss_rate: 0.2         # only used by update: bayes
  sigma_m: 0.3
  background_scale: 1.0  # eq. (2) as written
  calibration: none      # eq. (2) as written; [beyond] support: both lines on one scale
  look_from_here: false  # [beyond] paper+here
  selection: utility     # eq. (7)-(9); [beyond] rate: paper+rate; ahead: paper+ahead (lookahead)
  rooms: in_order        # eq. (1)'s order; [beyond] joint (with selection: rate): paper+joint
  max_looks: 200
  stop: covered          # the search ends when the rooms are covered; [beyond] budget: go on until max_time_s
  max_time_s: null       # [s] of robot time, null: no budget
  horizon: 3             # selection: ahead only: looks planned ahead
  beam: 8                # selection: ahead only: sequences kept at each depth
  plan_nodes: 200        # selection: ahead only: sequences scored per decision at most
  plan_deadline_s: 0.3   # selection: ahead only: [s] the lookahead stops deepening after
