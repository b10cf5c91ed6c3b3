# Around the paper's Table 1: a 250 m x 400 m arena, one or two obstacles, four or five slow
# UAVs with r = 50-65 m, one or two evasive targets a little faster than them.
name: paper-like
description: arenas, teams and targets around the paper's two scenarios (Table 1)
arena: {width_m: [220, 280], height_m: [350, 450]}
obstacles: {count: [1, 2], shapes: [ellipse, rectangle], radius_m: [20, 50], passage_m: 25}
uavs: {count: [4, 5], speed_mps: [1.3, 1.5], sensing_radius_m: [50, 65], turn_rate_deg_s: 90}
targets:
  count: [1, 2]
  speed_ratio: [1.0, 1.1]
  boost_min_ratio: [0.67, 0.77]
  boost_max_ratio: [1.33, 1.54]
  evasive_share: 1.0
  route_points: [3, 4]
ground_stations: {count: 4, position_noise_m: 3.0, velocity_noise_mps: 0.5}
time: {dt_s: 1.0, steps: [160, 200]}
