# Drawn by `uavtrack scenarios generate --family paper-like --seed 3` (index 1); docs/scenario-families.md.
name: paper-like-3-001
description: 'Drawn from family paper-like: arenas, teams and targets around the paper''s two scenarios
  (Table 1)'
arena:
  width_m: 235.2
  height_m: 390.7
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 172
obstacles:
- id: O1
  shape: ellipse
  center_m: [122.2, 307.2]
  semi_axes_m: [32.8, 19.6]
  rotation_deg: 93.9
- id: O2
  shape: rectangle
  center_m: [126.9, 139.4]
  size_m: [61.4, 47.7]
  rotation_deg: 84.5
uavs:
- id: 1
  position_m: [176.7, 222.2]
  heading_deg: -84.2
  speed_mps: 1.3
  turn_limit_deg: 90
  sensing_radius_m: 54.1
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [47.2, 191.9]
  heading_deg: -37.7
  speed_mps: 1.3
  turn_limit_deg: 90
  sensing_radius_m: 54.1
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [228.1, 226.7]
  heading_deg: -107.0
  speed_mps: 1.3
  turn_limit_deg: 90
  sensing_radius_m: 54.1
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [88.1, 340.1]
  heading_deg: 4.1
  speed_mps: 1.3
  turn_limit_deg: 90
  sensing_radius_m: 54.1
  turn_rate_deg_s: 90.0
- id: 5
  position_m: [15.9, 162.5]
  heading_deg: 37.0
  speed_mps: 1.3
  turn_limit_deg: 90
  sensing_radius_m: 54.1
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [133.2, 195.4]
  heading_deg: -153.2
  speed:
    base_mps: 1.36
    boost_min_mps: 0.9
    boost_max_mps: 1.87
    uav_scale_m: 54.1
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[1.8, 129.0], [69.4, 238.6], [82.8, 111.6]]
    loop: false
- id: T2
  start_m: [55.3, 195.2]
  heading_deg: -48.6
  speed:
    base_mps: 1.4
    boost_min_mps: 0.9
    boost_max_mps: 1.97
    uav_scale_m: 54.1
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[179.6, 54.0], [116.7, 244.0], [4.3, 365.3], [81.8, 133.5]]
    loop: false
ground_stations:
- id: GS1
  position_m: [9.9, 217.0]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS2
  position_m: [21.0, 192.8]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS3
  position_m: [69.8, 39.7]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS4
  position_m: [49.7, 334.8]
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
  index: 1
  features:
    uavs: 5
    targets: 2
    obstacles: 2
    arena_m2: 91892.6
    sensing_cover: 0.5003
    obstacle_cover: 0.0538
    speed_ratio: 1.0462
    evasive_targets: 2
