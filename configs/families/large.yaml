# Twenty to fifty UAVs against five to ten targets over a kilometre-scale arena.
name: large
description: large teams (20-50 UAVs, 5-10 targets) over arenas of 0.6-1.2 km
arena: {width_m: [600, 1200], height_m: [600, 1200]}
obstacles: {count: [3, 10], shapes: [ellipse, rectangle, polygon], radius_m: [20, 60], passage_m: 25}
uavs: {count: [20, 50], speed_mps: [1.3, 2.0], sensing_radius_m: [50, 80], turn_rate_deg_s: 90}
targets:
  count: [5, 10]
  speed_ratio: [1.0, 1.15]
  boost_min_ratio: [0.6, 0.8]
  boost_max_ratio: [1.2, 1.5]
  evasive_share: 0.8
  route_points: [3, 6]
ground_stations: {count: [4, 8], position_noise_m: 3.0, velocity_noise_mps: 0.5}
time: {dt_s: 1.0, steps: [200, 300]}
