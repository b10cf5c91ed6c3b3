# Drawn by `uavtrack scenarios generate --family open --seed 3` (index 0); docs/scenario-families.md.
name: open-3-000
description: 'Drawn from family open: open arenas without obstacles, two to six UAVs, one to three targets'
arena:
  width_m: 217.1
  height_m: 247.4
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 175
obstacles: []
uavs:
- id: 1
  position_m: [94.0, 118.5]
  heading_deg: -122.5
  speed_mps: 1.67
  turn_limit_deg: 90
  sensing_radius_m: 42.8
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [159.5, 28.1]
  heading_deg: -39.2
  speed_mps: 1.67
  turn_limit_deg: 90
  sensing_radius_m: 42.8
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [112.2, 106.5]
  heading_deg: 69.7
  speed:
    base_mps: 1.68
    boost_min_mps: 1.13
    boost_max_mps: 2.06
    uav_scale_m: 42.8
    cover_scale_m: 20
  behaviour:
    kind: waypoints
    points_m: [[160.2, 236.6], [61.7, 160.5], [0.3, 240.8], [64.8, 77.7]]
    loop: false
- id: T2
  start_m: [153.5, 92.6]
  heading_deg: 152.1
  speed:
    base_mps: 1.76
    boost_min_mps: 1.18
    boost_max_mps: 1.91
    uav_scale_m: 42.8
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[19.7, 163.4], [202.2, 51.3], [161.0, 178.7], [85.5, 118.7]]
    loop: false
- id: T3
  start_m: [122.0, 98.9]
  heading_deg: -145.6
  speed:
    base_mps: 1.73
    boost_min_mps: 1.3
    boost_max_mps: 1.84
    uav_scale_m: 42.8
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[42.7, 44.6], [162.1, 186.1]]
    loop: false
ground_stations:
- id: GS1
  position_m: [209.4, 154.3]
  position_noise_m: 3.21
  velocity_noise_mps: 0.69
- id: GS2
  position_m: [170.9, 195.4]
  position_noise_m: 2.11
  velocity_noise_mps: 0.45
- id: GS3
  position_m: [18.4, 47.9]
  position_noise_m: 2.43
  velocity_noise_mps: 0.64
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
  family: open
  seed: 3
  index: 0
  features:
    uavs: 2
    targets: 3
    obstacles: 0
    arena_m2: 53710.5
    sensing_cover: 0.2143
    obstacle_cover: 0.0
    speed_ratio: 1.006
    evasive_targets: 2
