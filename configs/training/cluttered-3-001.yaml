# Drawn by `uavtrack scenarios generate --family cluttered --seed 3` (index 1); docs/scenario-families.md.
name: cluttered-3-001
description: 'Drawn from family cluttered: many obstacles of every shape with passages of 15 m and up'
arena:
  width_m: 325.3
  height_m: 340.7
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 180
obstacles:
- id: O1
  shape: rectangle
  center_m: [172.4, 278.9]
  size_m: [34.7, 26.5]
  rotation_deg: 46.9
- id: O2
  shape: polygon
  vertices_m: [[200.4, 116.3], [181.5, 135.8], [180.6, 134.5], [169.5, 137.6], [164.0, 106.5], [183.7,
      98.5], [201.2, 108.4]]
- id: O3
  shape: rectangle
  center_m: [55.5, 148.2]
  size_m: [30.8, 36.2]
  rotation_deg: 22.6
- id: O4
  shape: ellipse
  center_m: [162.7, 42.0]
  semi_axes_m: [25.0, 17.1]
  rotation_deg: 42.3
- id: O5
  shape: ellipse
  center_m: [111.4, 239.8]
  semi_axes_m: [23.5, 11.3]
  rotation_deg: 89.3
- id: O6
  shape: polygon
  vertices_m: [[289.9, 129.5], [282.3, 134.0], [275.1, 134.9], [271.8, 126.7], [281.3, 119.6], [285.7,
      121.0], [291.7, 124.5]]
- id: O7
  shape: rectangle
  center_m: [248.3, 259.7]
  size_m: [33.2, 20.4]
  rotation_deg: 80.2
- id: O8
  shape: rectangle
  center_m: [78.2, 69.0]
  size_m: [43.1, 28.7]
  rotation_deg: 32.3
uavs:
- id: 1
  position_m: [316.2, 121.2]
  heading_deg: 30.9
  speed_mps: 1.56
  turn_limit_deg: 90
  sensing_radius_m: 50.9
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [65.9, 26.6]
  heading_deg: -171.0
  speed_mps: 1.56
  turn_limit_deg: 90
  sensing_radius_m: 50.9
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [318.0, 28.0]
  heading_deg: -178.9
  speed_mps: 1.56
  turn_limit_deg: 90
  sensing_radius_m: 50.9
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [1.5, 337.8]
  heading_deg: -174.3
  speed_mps: 1.56
  turn_limit_deg: 90
  sensing_radius_m: 50.9
  turn_rate_deg_s: 90.0
- id: 5
  position_m: [320.2, 83.3]
  heading_deg: 65.2
  speed_mps: 1.56
  turn_limit_deg: 90
  sensing_radius_m: 50.9
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [101.5, 43.7]
  heading_deg: 97.9
  speed:
    base_mps: 1.71
    boost_min_mps: 1.07
    boost_max_mps: 2.15
    uav_scale_m: 50.9
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[64.5, 309.7], [192.5, 327.2], [106.7, 209.1]]
    loop: false
ground_stations:
- id: GS1
  position_m: [110.9, 88.3]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS2
  position_m: [141.6, 225.8]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS3
  position_m: [147.2, 22.6]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS4
  position_m: [150.4, 184.6]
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
  family: cluttered
  seed: 3
  index: 1
  features:
    uavs: 5
    targets: 1
    obstacles: 8
    arena_m2: 110829.7
    sensing_cover: 0.3672
    obstacle_cover: 0.0655
    speed_ratio: 1.0962
    evasive_targets: 1
