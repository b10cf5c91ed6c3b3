# The six UAVs of the paper's Fig. 4b caption, round one rectangular obstacle (its place and size
# are not given: chosen here), for `uavtrack partition configs/fig4b.yaml --out fig4b.png`.
name: fig4b
description: Fig. 4b of Cai & Zheng, an MDA-Voronoi diagram of six UAVs and one obstacle.
arena: {width_m: 250, height_m: 400}
time: {dt_s: 1.0, physics_rate_hz: 10, steps: 60}

obstacles:
  - {id: block, shape: rectangle, center_m: [125, 240], size_m: [50, 40]}

x-uav: &uav {speed_mps: 1.5, turn_limit_deg: 90, turn_rate_deg_s: 90, sensing_radius_m: 40}
uavs:
  - {<<: *uav, id: 1, position_m: [52, 333], heading_deg: -45}
  - {<<: *uav, id: 2, position_m: [156, 358], heading_deg: -90}
  - {<<: *uav, id: 3, position_m: [200, 350], heading_deg: -135}
  - {<<: *uav, id: 4, position_m: [206, 125], heading_deg: 135}
  - {<<: *uav, id: 5, position_m: [140, 150], heading_deg: 45}
  - {<<: *uav, id: 6, position_m: [60, 100], heading_deg: 45}

targets:
  - id: T1
    start_m: [120, 300]
    heading_deg: -90
    speed: {base_mps: 1.5, boost_min_mps: 1.0, boost_max_mps: 2.0, uav_scale_m: 40, cover_scale_m: 20}
    behaviour: {kind: waypoints, points_m: [[60, 240], [120, 180], [200, 200]]}

ground_stations:
  - {id: GS1, position_m: [80, 60], position_noise_m: 3.0, velocity_noise_mps: 0.5}
  - {id: GS2, position_m: [150, 380], position_noise_m: 3.0, velocity_noise_mps: 0.5}

fusion: {method: average, process_noise_mps2: 0.5}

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
