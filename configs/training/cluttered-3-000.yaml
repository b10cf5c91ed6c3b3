# Drawn by `uavtrack scenarios generate --family cluttered --seed 3` (index 0); docs/scenario-families.md.
name: cluttered-3-000
description: 'Drawn from family cluttered: many obstacles of every shape with passages of 15 m and up'
arena:
  width_m: 308.6
  height_m: 323.7
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 198
obstacles:
- id: O1
  shape: polygon
  vertices_m: [[78.7, 160.3], [75.2, 166.6], [48.5, 156.5], [42.4, 154.6], [40.0, 143.3], [47.0, 136.6],
    [60.4, 131.7]]
- id: O2
  shape: rectangle
  center_m: [112.0, 120.0]
  size_m: [31.6, 61.1]
  rotation_deg: 52.7
- id: O3
  shape: ellipse
  center_m: [51.4, 210.3]
  semi_axes_m: [29.8, 18.6]
  rotation_deg: 16.4
- id: O4
  shape: rectangle
  center_m: [251.0, 91.8]
  size_m: [34.3, 42.2]
  rotation_deg: 26.8
- id: O5
  shape: polygon
  vertices_m: [[155.6, 234.5], [156.4, 245.0], [122.5, 234.8], [114.2, 225.1], [131.6, 200.5], [153.8,
      201.3]]
uavs:
- id: 1
  position_m: [230.5, 243.5]
  heading_deg: 24.1
  speed_mps: 1.4
  turn_limit_deg: 90
  sensing_radius_m: 49.5
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [284.2, 66.6]
  heading_deg: 126.3
  speed_mps: 1.4
  turn_limit_deg: 90
  sensing_radius_m: 49.5
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [52.1, 312.2]
  heading_deg: 44.5
  speed_mps: 1.4
  turn_limit_deg: 90
  sensing_radius_m: 49.5
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [187.3, 314.2]
  heading_deg: 103.3
  speed_mps: 1.4
  turn_limit_deg: 90
  sensing_radius_m: 49.5
  turn_rate_deg_s: 90.0
- id: 5
  position_m: [243.8, 17.5]
  heading_deg: -47.1
  speed_mps: 1.4
  turn_limit_deg: 90
  sensing_radius_m: 49.5
  turn_rate_deg_s: 90.0
- id: 6
  position_m: [26.2, 62.6]
  heading_deg: -103.0
  speed_mps: 1.4
  turn_limit_deg: 90
  sensing_radius_m: 49.5
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [39.1, 96.1]
  heading_deg: 57.7
  speed:
    base_mps: 1.52
    boost_min_mps: 1.03
    boost_max_mps: 1.96
    uav_scale_m: 49.5
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[152.1, 275.0], [297.9, 229.2], [65.9, 176.4], [217.9, 16.8], [209.8, 119.2]]
    loop: false
- id: T2
  start_m: [38.7, 155.6]
  heading_deg: -8.0
  speed:
    base_mps: 1.5
    boost_min_mps: 1.07
    boost_max_mps: 2.02
    uav_scale_m: 49.5
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[238.9, 127.4], [63.3, 239.9], [148.4, 30.2], [168.7, 298.3], [292.3, 272.6]]
    loop: false
ground_stations:
- id: GS1
  position_m: [105.8, 84.7]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS2
  position_m: [176.4, 102.9]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS3
  position_m: [190.9, 188.5]
  position_noise_m: 3.0
  velocity_noise_mps: 0.5
- id: GS4
  position_m: [32.2, 143.2]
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
  index: 0
  features:
    uavs: 6
    targets: 2
    obstacles: 5
    arena_m2: 99893.8
    sensing_cover: 0.4624
    obstacle_cover: 0.0716
    speed_ratio: 1.0714
    evasive_targets: 2
