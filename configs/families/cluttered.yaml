# Many obstacles of every shape with narrow passages: cover everywhere, sight lines short.
name: cluttered
description: many obstacles of every shape with passages of 15 m and up
arena: {width_m: [300, 400], height_m: [300, 400]}
obstacles: {count: [5, 9], shapes: [ellipse, rectangle, polygon], radius_m: [12, 35], passage_m: 15}
uavs: {count: [3, 6], speed_mps: [1.3, 1.8], sensing_radius_m: [45, 70], turn_rate_deg_s: 90}
targets:
  count: [1, 3]
  speed_ratio: [1.0, 1.15]
  boost_min_ratio: [0.6, 0.8]
  boost_max_ratio: [1.2, 1.5]
  evasive_share: 0.9
  route_points: [3, 5]
ground_stations: {count: [3, 4], position_noise_m: 3.0, velocity_noise_mps: 0.5}
time: {dt_s: 1.0, steps: [160, 200]}
