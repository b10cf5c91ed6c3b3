# Drawn by `uavtrack scenarios generate --family outnumbered --seed 3` (index 1); docs/scenario-families.md.
name: outnumbered-3-001
description: 'Drawn from family outnumbered: as many targets as UAVs or more (two to four UAVs, up to
  five targets)'
arena:
  width_m: 245.3
  height_m: 311.1
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 182
obstacles:
- id: O1
  shape: rectangle
  center_m: [128.6, 244.9]
  size_m: [40.9, 31.1]
  rotation_deg: 46.9
- id: O2
  shape: polygon
  vertices_m: [[154.7, 112.0], [132.6, 134.6], [131.6, 133.1], [118.8, 136.6], [112.4, 100.6], [135.2,
      91.3], [155.5, 102.8]]
- id: O3
  shape: rectangle
  center_m: [57.9, 137.4]
  size_m: [36.0, 42.3]
  rotation_deg: 22.6
uavs:
- id: 1
  position_m: [1.8, 102.7]
  heading_deg: 10.7
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 60.0
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [70.1, 56.2]
  heading_deg: -111.0
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 60.0
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [125.8, 19.8]
  heading_deg: -9.1
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 60.0
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [72.0, 237.5]
  heading_deg: -130.3
  speed_mps: 1.47
  turn_limit_deg: 90
  sensing_radius_m: 60.0
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [153.2, 5.7]
  heading_deg: 53.4
  speed:
    base_mps: 1.5
    boost_min_mps: 0.99
    boost_max_mps: 1.85
    uav_scale_m: 60.0
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[229.4, 108.3], [83.8, 300.9], [10.3, 172.8]]
    loop: false
- id: T2
  start_m: [210.2, 270.9]
  heading_deg: 177.8
  speed:
    base_mps: 1.48
    boost_min_mps: 1.07
    boost_max_mps: 2.01
    uav_scale_m: 60.0
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[49.7, 277.2], [88.5, 165.9], [18.4, 39.6], [150.5, 49.4]]
    loop: false
- id: T3
  start_m: [212.4, 84.5]
  heading_deg: 122.5
  speed:
    base_mps: 1.59
    boost_min_mps: 0.99
    boost_max_mps: 2.01
    uav_scale_m: 60.0
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[98.5, 263.2], [241.9, 239.7], [87.9, 34.5]]
    loop: false
- id: T4
  start_m: [228.2, 187.8]
  heading_deg: -151.2
  speed:
    base_mps: 1.47
    boost_min_mps: 1.06
    boost_max_mps: 2.05
    uav_scale_m: 60.0
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[26.7, 77.2], [88.1, 58.0], [238.5, 110.7], [19.1, 7.8]]
    loop: false
ground_stations:
- id: GS1
  position_m: [1.1, 308.5]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS2
  position_m: [3.9, 306.2]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS3
  position_m: [60.0, 211.9]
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
  index: 1
  features:
    uavs: 4
    targets: 4
    obstacles: 3
    arena_m2: 76312.8
    sensing_cover: 0.5928
    obstacle_cover: 0.0533
    speed_ratio: 1.0
    evasive_targets: 4
