# objsearch search profile (docs/formats.md)
sensor:
  d_min_m: 0.8
  d_max_m: 3.5
  fov_deg: 58.0
  segments: 8
  occlusion: false
robot:
  radius_m: 0.18
  speed_mps: 0.2
  turn_radps: 0.5
  detect_s: 20.0
  p_detect: 0.9
  p_false: 0.0
belief:
  rho: 0.85
  sigma_m: 0.3
  background_scale: 0.02
  calibration: none
  update: halve
  miss_rate: 0.2
planner:
  name: utility
  params:
    beta: 2.2188
    sigma: 0.9
    sigma_mode: relative
    distance: euclidean
    look_from_here: false
stop:
  rule: covered
  max_time_s: null
  max_looks: 200
meta:
  tuned_by: objsearch tune-beta
  command: objsearch tune-beta examples/small_house/world.yaml --profile examples/small_house/base_profile.yaml
    --betas 0:4:0.25 --seeds 1 --holdout-seeds 3 --jobs 2 -o examples/small_house/profile.yaml
    --plot docs/figures/beta_fit.png --report docs/tuning.md --overwrite
  data: 306 simulated episodes (small_house/world)
  tuned_on:
    corpus: null
    split: null
    worlds:
    - small_house/world
  fit:
    beta_star: 2.218794
    beta_std: 0.154924
    b_m: 1.988486
    groups: 18
    mean_offset_m: 37.667059
    n: 306
    rss: 42913.77249
    rss_constant: 45416.518185
    r2: 0.055107
    f_test_p: 0.000302
    beta_range:
    - 0.0
    - 4.0
    inside_range: true
    warnings: []
  beta_used: 2.2188
  held_out:
  - beta: beta*
    value: 2.219
    mean_distance_m: 39.6257
    ci95_m: 14.2974
    found: 1.0
    n: 54
  - beta: beta = 0 (greedy)
    value: 0.0
    mean_distance_m: 49.2819
    ci95_m: 16.7806
    found: 0.9815
    n: 54
  - beta: beta = 1 (Shubina & Tsotsos)
    value: 1.0
    mean_distance_m: 41.0944
    ci95_m: 14.3597
    found: 0.9815
    n: 54
  - beta: grid's best
    value: 2.75
    mean_distance_m: 38.8978
    ci95_m: 14.0679
    found: 1.0
    n: 54
