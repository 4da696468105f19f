# objsearch's command-line defaults (search, simulate, benchmark, serve-robot): the paper's settings
# (paper.yaml) with the extensions that measured best on the corpus's tune split (docs/results.md,
# "Defaults"): the rate selection, eq. (2) calibrated by the support model, and a search that goes on
# past coverage until found or half an hour of robot time. `--profile paper` is the paper's method.
sensor: {d_min_m: 0.8, d_max_m: 3.5, fov_deg: 58.0, segments: 8, occlusion: false}
robot: {radius_m: 0.18, speed_mps: 0.2, turn_radps: 0.5, detect_s: 20.0, p_detect: 0.9, p_false: 0.0}
search:
  beta: 1.0
  sigma: 0.9
  sigma_mode: relative
  rho: 0.85
  distance: euclidean
  update: halve
  miss_rate: 0.2
  sigma_m: 0.3
  background_scale: 1.0
  calibration: support   # eq. (2)'s two lines on one scale (docs/method.md)
  look_from_here: false
  selection: rate        # the most probability per second of robot time
  rooms: in_order
  max_looks: 200
  stop: budget           # go on past coverage with the updated map
  max_time_s: 1800.0
  horizon: 3
  beam: 8
  plan_nodes: 200
  plan_deadline_s: 0.3
