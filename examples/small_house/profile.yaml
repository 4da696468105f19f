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
  beta: 2.1958
  sigma: 0.9
  sigma_mode: relative
  distance: euclidean
  update: halve
  miss_rate: 0.2
  sigma_m: 0.3
  background_scale: 0.02
  look_from_here: false
  max_looks: 200
meta:
  tuned_by: objsearch tune-beta
  command: objsearch tune-beta examples/small_house/world.yaml --profile examples/small_house/base_profile.yaml
    --betas 0:4:0.25 --seeds 1 --holdout-seeds 3 --jobs 2 -o examples/small_house/profile.yaml
    --plot docs/figures/beta_fit.png --report docs/tuning.md --overwrite
  data: 306 simulated episodes (small_house/world)
  fit:
    beta_star: 2.19576
    beta_std: 0.122414
    b_m: 2.210672
    groups: 18
    mean_offset_m: 35.298468
    n: 306
    rss: 34058.297622
    rss_constant: 37065.90646
    r2: 0.081142
    f_test_p: 6.0e-06
    beta_range:
    - 0.0
    - 4.0
    inside_range: true
    warnings: []
  beta_used: 2.1958
  held_out:
  - beta: beta*
    value: 2.196
    mean_distance_m: 35.6973
    ci95_m: 12.0167
    found: 1.0
    n: 54
  - beta: beta = 0 (greedy)
    value: 0.0
    mean_distance_m: 44.4342
    ci95_m: 14.569
    found: 0.9815
    n: 54
  - beta: beta = 1 (Shubina & Tsotsos)
    value: 1.0
    mean_distance_m: 36.5667
    ci95_m: 11.8853
    found: 0.9815
    n: 54
  - beta: grid's best
    value: 2.5
    mean_distance_m: 34.5051
    ci95_m: 11.1086
    found: 1.0
    n: 54
