# No obstacles: nowhere for a target to hide, nothing to plan round.
name: open
description: open arenas without obstacles, two to six UAVs, one to three targets
arena: {width_m: [200, 400], height_m: [200, 400]}
obstacles: {count: 0}
uavs: {count: [2, 6], speed_mps: [1.2, 2.0], sensing_radius_m: [40, 70], turn_rate_deg_s: 90}
targets:
  count: [1, 3]
  speed_ratio: [1.0, 1.2]
  boost_min_ratio: [0.5, 0.8]
  boost_max_ratio: [1.0, 1.5]
  evasive_share: 0.75
  route_points: [2, 5]
  loop_share: 0.3
ground_stations: {count: [2, 4], position_noise_m: [2.0, 4.0], velocity_noise_mps: [0.3, 0.7]}
time: {dt_s: 1.0, steps: [150, 200]}
