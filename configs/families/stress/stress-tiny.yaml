# A stress family, not a benchmark: arenas a sensing radius across or less, a few UAVs of any
# speed and turn rate, targets up to 2.5 times as fast, routes of one point, loops. It checks
# that every policy flies whatever a user may write without a crash or a breach of d_min.
name: stress-tiny
description: tiny arenas, sensing radii up to the arena's size, few UAVs, fast targets
arena: {width_m: [60, 140], height_m: [60, 140]}
obstacles: {count: [0, 3], radius_m: [5, 15], passage_m: 12}
uavs: {count: [1, 3], speed_mps: [0.5, 3.0], sensing_radius_m: [10, 150], turn_rate_deg_s: [20, 180]}
targets:
  count: [1, 4]
  speed_ratio: [1.0, 2.5]
  boost_min_ratio: [0.3, 1.0]
  boost_max_ratio: [1.0, 3.0]
  evasive_share: 0.7
  route_points: [1, 3]
  loop_share: 0.3
ground_stations: {count: [1, 2]}
time: {dt_s: 1.0, steps: [30, 80]}
