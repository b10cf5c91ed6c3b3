# At least as many targets as UAVs: not every target can have its own UAV.
name: outnumbered
description: as many targets as UAVs or more (two to four UAVs, up to five targets)
arena: {width_m: [220, 320], height_m: [250, 400]}
obstacles: {count: [0, 3], shapes: [ellipse, rectangle, polygon], radius_m: [15, 40], passage_m: 20}
uavs: {count: [2, 4], speed_mps: [1.3, 1.6], sensing_radius_m: [50, 70], turn_rate_deg_s: 90}
targets:
  count: [2, 5]
  at_least_uavs: true
  speed_ratio: [1.0, 1.1]
  boost_min_ratio: [0.6, 0.75]
  boost_max_ratio: [1.2, 1.4]
  evasive_share: 0.8
  route_points: [3, 4]
ground_stations: {count: [3, 4], position_noise_m: 3.0, velocity_noise_mps: 0.5}
time: {dt_s: 1.0, steps: [160, 200]}
