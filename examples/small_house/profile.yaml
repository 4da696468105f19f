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
  detect_s: 2.0
  p_detect: 0.9
  p_false: 0.0
search:
  rho: 0.85
  beta: 2.7577
  sigma: 0.9
  sigma_mode: relative
  distance: euclidean
  update: halve
  miss_rate: 0.2
  sigma_m: 0.3
  background_scale: 0.02
  max_looks: 200
meta:
  tuned_by: objsearch tune-beta
  command: objsearch tune-beta examples/small_house/world.yaml --profile examples/small_house/base_profile.yaml
    --betas 0:4:0.25 --seeds 1 --holdout-seeds 3 --jobs 2 -o examples/small_house/profile.yaml
    --plot docs/figures/beta_fit.png --report docs/tuning.md --overwrite
  data: 306 simulated episodes (small_house/world)
  fit:
    beta_star: 2.757695
    beta_std: 0.243872
    b_m: 1.809089
    groups: 18
    mean_offset_m: 33.924029
    n: 306
    rss: 34837.608164
    rss_constant: 40071.192962
    r2: 0.130607
    f_test_p: 0.0
    beta_range:
    - 0.0
    - 4.0
    inside_range: true
    warnings: []
  beta_used: 2.7577
  held_out:
  - beta: beta*
    value: 2.758
    mean_distance_m: 35.5673
    ci95_m: 12.3311
    found: 1.0
    n: 54
  - beta: beta = 0 (greedy)
    value: 0.0
    mean_distance_m: 48.3729
    ci95_m: 16.5732
    found: 1.0
    n: 54
  - beta: beta = 1 (Shubina & Tsotsos)
    value: 1.0
    mean_distance_m: 40.5137
    ci95_m: 13.8892
    found: 0.9815
    n: 54
  - beta: grid's best
    value: 2.25
    mean_distance_m: 36.9271
    ci95_m: 12.6732
    found: 0.9815
    n: 54
