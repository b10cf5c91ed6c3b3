# Scenario 2 of Cai & Zheng, Table 1 (read as docs/paper-notes.md "Table 1" says):
# five UAVs, two targets that curve to the top right and the top left, two obstacles.
name: scenario2
description: >-
  Paper scenario 2: N = 5 UAVs at V = 1.3 m/s with r = 50 m, targets starting at [60, 75] and
  [185, 50], obstacles centred at [90, 80] and [165, 120]. Obstacle shapes chosen here.
arena: {width_m: 250, height_m: 400}
time: {dt_s: 1.0, physics_rate_hz: 10, steps: 200}

obstacles:
  - {id: block, shape: rectangle, center_m: [90, 80], size_m: [24, 36]}
  - {id: oval, shape: ellipse, center_m: [165, 120], semi_axes_m: [20, 26]}

x-uav: &uav {speed_mps: 1.3, turn_limit_deg: 90, turn_rate_deg_s: 90, sensing_radius_m: 50}
uavs:
  - {<<: *uav, id: 1, position_m: [36, 135], heading_deg: 45}
  - {<<: *uav, id: 2, position_m: [86, 30], heading_deg: 60}
  - {<<: *uav, id: 3, position_m: [135, 27], heading_deg: -45}
  - {<<: *uav, id: 4, position_m: [192, 83], heading_deg: 90}
  - {<<: *uav, id: 5, position_m: [115, 303], heading_deg: 135}

x-speed: &speed {base_mps: 1.3, boost_min_mps: 1.0, boost_max_mps: 2.0, uav_scale_m: 50, cover_scale_m: 20}
targets:
  - id: T1
    start_m: [60, 75]
    heading_deg: 60
    speed: *speed
    behaviour:
      kind: evasive
      points_m: [[115, 150], [185, 250], [225, 370]]   # a curve to the top right
      cover_range_m: 60
      decoy_rate_hz: 0.06
      decoy_turn_deg: [30, 70]
      decoy_duration_s: 3
      max_turn_rate_deg_s: 120
    process_noise_mps2: 0.05
  - id: T2
    start_m: [185, 50]
    heading_deg: 120
    speed: *speed
    behaviour:
      kind: evasive
      points_m: [[125, 175], [65, 270], [30, 370]]     # a curve to the top left
      cover_range_m: 60
      decoy_rate_hz: 0.06
      decoy_turn_deg: [30, 70]
      decoy_duration_s: 3
      max_turn_rate_deg_s: 120
    process_noise_mps2: 0.05

x-station: &station {position_noise_m: 3.0, velocity_noise_mps: 0.5}
ground_stations:
  - {<<: *station, id: GS1, position_m: [80, 60]}
  - {<<: *station, id: GS2, position_m: [80, 380]}
  - {<<: *station, id: GS3, position_m: [150, 60]}
  - {<<: *station, id: GS4, position_m: [150, 380]}

fusion: {method: average, process_noise_mps2: 0.5}

algorithm:
  sensing_threshold: 360   # D̄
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
