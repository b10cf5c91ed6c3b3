# Scenario 1 of Cai & Zheng, Table 1 (read as docs/paper-notes.md "Table 1" says):
# four UAVs, one evasive target that escapes round an oval obstacle at [125, 200].
name: scenario1
description: >-
  Paper scenario 1: N = 4 UAVs at V = 1.5 m/s with r = 65 m, one target starting at [65, 325]
  that uses the oval obstacle as cover. Obstacle size chosen here (not in the paper).
arena: {width_m: 250, height_m: 400}
time: {dt_s: 1.0, physics_rate_hz: 10, steps: 160}

obstacles:
  - {id: oval, shape: ellipse, center_m: [125, 200], semi_axes_m: [30, 50]}

x-uav: &uav {speed_mps: 1.5, turn_limit_deg: 90, turn_rate_deg_s: 90, sensing_radius_m: 65}
uavs:
  - {<<: *uav, id: 1, position_m: [52, 333], heading_deg: -45}
  - {<<: *uav, id: 2, position_m: [206, 125], heading_deg: 180}
  - {<<: *uav, id: 3, position_m: [156, 358], heading_deg: 180}
  - {<<: *uav, id: 4, position_m: [212, 225], heading_deg: 180}

targets:
  - id: T1
    start_m: [65, 325]
    heading_deg: -45
    # eq. (4)-(5): v = V + R(1, 2) exp(-(d_uav / r) min(d_obs / delta, 1))
    speed: {base_mps: 1.5, boost_min_mps: 1.0, boost_max_mps: 2.0, uav_scale_m: 65, cover_scale_m: 20}
    behaviour:
      kind: evasive
      # First the upper edge of the oval, then round its right side, then away to the south-west.
      points_m: [[118, 262], [172, 220], [160, 140], [70, 40]]
      cover_range_m: 70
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
  sensing_threshold: 200   # D̄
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
