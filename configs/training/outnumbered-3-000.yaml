# Drawn by `uavtrack scenarios generate --family outnumbered --seed 3` (index 0); docs/scenario-families.md.
name: outnumbered-3-000
description: 'Drawn from family outnumbered: as many targets as UAVs or more (two to four UAVs, up to
  five targets)'
arena:
  width_m: 228.6
  height_m: 285.5
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 197
obstacles: []
uavs:
- id: 1
  position_m: [99.0, 136.8]
  heading_deg: -122.5
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 51.9
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [167.9, 32.5]
  heading_deg: -39.2
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 51.9
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [118.1, 122.9]
  heading_deg: 31.2
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 51.9
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [168.7, 273.0]
  heading_deg: -77.7
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 51.9
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [159.2, 83.6]
  heading_deg: 129.3
  speed:
    base_mps: 1.57
    boost_min_mps: 1.04
    boost_max_mps: 1.87
    uav_scale_m: 51.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[0.3, 277.9], [68.2, 89.6], [203.8, 167.1], [107.7, 220.8]]
    loop: false
- id: T2
  start_m: [212.9, 59.2]
  heading_deg: 133.5
  speed:
    base_mps: 1.55
    boost_min_mps: 0.95
    boost_max_mps: 2.02
    uav_scale_m: 51.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[68.2, 211.8], [189.7, 187.8], [156.1, 234.1], [109.7, 41.8]]
    loop: false
- id: T3
  start_m: [91.4, 175.0]
  heading_deg: -110.6
  speed:
    base_mps: 1.61
    boost_min_mps: 1.09
    boost_max_mps: 1.95
    uav_scale_m: 51.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[45.0, 51.5], [170.7, 214.8], [129.6, 263.0], [47.0, 242.9]]
    loop: false
- id: T4
  start_m: [179.9, 225.5]
  heading_deg: -115.4
  speed:
    base_mps: 1.57
    boost_min_mps: 1.03
    boost_max_mps: 1.87
    uav_scale_m: 51.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[84.4, 24.2], [196.3, 36.2], [67.8, 140.7], [124.6, 201.6]]
    loop: false
ground_stations:
- id: GS1
  position_m: [153.0, 149.3]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS2
  position_m: [126.8, 56.6]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS3
  position_m: [113.2, 35.8]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
fusion:
  method: average
  process_noise_mps2: 0.5
algorithm:
  sensing_threshold: 200
  xi: 10
  d_bar_m: 100
  d_min_m: 5
  alpha: 1
  beta: 3
  alpha_tilde: 0.6666666666666666
  beta_tilde: 0.3333333333333333
  h_bar: 12
  delta_m: 20
  sigma: 0.6
  gamma: 0.9
  initial_exploration: 0.125
  dt_o_s: 2.5
  dt_p_bar_s: 1.5
  learning_cycles: 500
  learning_steps: 80
  grid_resolution_m: 1.0
x-generated:
  family: outnumbered
  seed: 3
  index: 0
  features:
    uavs: 4
    targets: 4
    obstacles: 0
    arena_m2: 65265.3
    sensing_cover: 0.5186
    obstacle_cover: 0.0
    speed_ratio: 1.0544
    evasive_targets: 4
