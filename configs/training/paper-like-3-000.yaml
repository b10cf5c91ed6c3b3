# Drawn by `uavtrack scenarios generate --family paper-like --seed 3` (index 0); docs/scenario-families.md.
name: paper-like-3-000
description: 'Drawn from family paper-like: arenas, teams and targets around the paper''s two scenarios
  (Table 1)'
arena:
  width_m: 225.1
  height_m: 373.7
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 161
obstacles:
- id: O1
  shape: rectangle
  center_m: [71.9, 170.2]
  size_m: [53.8, 52.1]
  rotation_deg: 14.4
uavs:
- id: 1
  position_m: [116.3, 160.9]
  heading_deg: 31.2
  speed_mps: 1.32
  turn_limit_deg: 90
  sensing_radius_m: 55.9
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [166.1, 357.4]
  heading_deg: -77.7
  speed_mps: 1.32
  turn_limit_deg: 90
  sensing_radius_m: 55.9
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [146.0, 260.2]
  heading_deg: -74.6
  speed_mps: 1.32
  turn_limit_deg: 90
  sensing_radius_m: 55.9
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [0.3, 363.8]
  heading_deg: -72.6
  speed_mps: 1.32
  turn_limit_deg: 90
  sensing_radius_m: 55.9
  turn_rate_deg_s: 90.0
- id: 5
  position_m: [70.7, 333.2]
  heading_deg: 30.7
  speed_mps: 1.32
  turn_limit_deg: 90
  sensing_radius_m: 55.9
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [106.1, 289.0]
  heading_deg: -70.4
  speed:
    base_mps: 1.35
    boost_min_mps: 0.92
    boost_max_mps: 1.96
    uav_scale_m: 55.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[159.1, 139.9], [20.5, 246.8], [209.7, 77.4]]
    loop: false
- id: T2
  start_m: [186.8, 245.8]
  heading_deg: 118.6
  speed:
    base_mps: 1.41
    boost_min_mps: 0.94
    boost_max_mps: 1.89
    uav_scale_m: 55.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[153.7, 306.5], [96.5, 283.5], [197.7, 38.2]]
    loop: false
ground_stations:
- id: GS1
  position_m: [65.7, 325.5]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS2
  position_m: [62.0, 209.9]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS3
  position_m: [90.0, 229.0]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS4
  position_m: [44.3, 67.4]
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
  family: paper-like
  seed: 3
  index: 0
  features:
    uavs: 5
    targets: 2
    obstacles: 1
    arena_m2: 84119.9
    sensing_cover: 0.5835
    obstacle_cover: 0.0333
    speed_ratio: 1.0227
    evasive_targets: 2
