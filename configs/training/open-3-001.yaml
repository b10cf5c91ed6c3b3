# Drawn by `uavtrack scenarios generate --family open --seed 3` (index 1); docs/scenario-families.md.
name: open-3-001
description: 'Drawn from family open: open arenas without obstacles, two to six UAVs, one to three targets'
arena:
  width_m: 250.7
  height_m: 281.4
time:
  dt_s: 1.0
  physics_rate_hz: 10
  steps: 160
obstacles: []
uavs:
- id: 1
  position_m: [227.3, 92.5]
  heading_deg: 7.8
  speed_mps: 1.54
  turn_limit_deg: 90
  sensing_radius_m: 56.2
  turn_rate_deg_s: 90.0
- id: 2
  position_m: [187.5, 177.1]
  heading_deg: 31.0
  speed_mps: 1.54
  turn_limit_deg: 90
  sensing_radius_m: 56.2
  turn_rate_deg_s: 90.0
- id: 3
  position_m: [72.0, 95.6]
  heading_deg: 158.2
  speed_mps: 1.54
  turn_limit_deg: 90
  sensing_radius_m: 56.2
  turn_rate_deg_s: 90.0
- id: 4
  position_m: [2.0, 77.2]
  heading_deg: 90.5
  speed_mps: 1.54
  turn_limit_deg: 90
  sensing_radius_m: 56.2
  turn_rate_deg_s: 90.0
- id: 5
  position_m: [142.6, 74.8]
  heading_deg: -107.8
  speed_mps: 1.54
  turn_limit_deg: 90
  sensing_radius_m: 56.2
  turn_rate_deg_s: 90.0
targets:
- id: T1
  start_m: [123.1, 111.2]
  heading_deg: 102.3
  speed:
    base_mps: 1.61
    boost_min_mps: 1.01
    boost_max_mps: 1.59
    uav_scale_m: 56.2
    cover_scale_m: 20
  behaviour:
    kind: evasive
    points_m: [[94.0, 245.0], [128.2, 19.0], [63.0, 159.3], [71.6, 50.8]]
    loop: false
- id: T2
  start_m: [125.2, 82.6]
  heading_deg: -33.4
  speed:
    base_mps: 1.8
    boost_min_mps: 1.17
    boost_max_mps: 1.79
    uav_scale_m: 56.2
    cover_scale_m: 20
  behaviour:
    kind: waypoints
    points_m: [[191.4, 38.9], [124.4, 175.7], [4.6, 263.1], [217.7, 141.5], [25.5, 59.5]]
    loop: false
ground_stations:
- id: GS1
  position_m: [223.4, 101.5]
  position_noise_m: 3.07
  velocity_noise_mps: 0.33
- id: GS2
  position_m: [31.9, 172.6]
  position_noise_m: 2.32
  velocity_noise_mps: 0.32
- id: GS3
  position_m: [208.6, 231.8]
  position_noise_m: 2.33
  velocity_noise_mps: 0.33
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
  index: 1
  features:
    uavs: 5
    targets: 2
    obstacles: 0
    arena_m2: 70547.0
    sensing_cover: 0.7033
    obstacle_cover: 0.0
    speed_ratio: 1.0455
    evasive_targets: 1
