# A stress family, not a benchmark: one UAV against eight targets and twelve against one,
# decision steps of 2 s, routes of one to six points, half of them looping. It checks that every
# policy flies it without a crash or a breach of d_min.
name: stress-swarm
description: one or two UAVs against many targets, many UAVs against one, steps of 2 s
arena: {width_m: [150, 500], height_m: [100, 500]}
obstacles: {count: [0, 5], radius_m: [10, 40], passage_m: 15}
uavs: {count: [1, 12], speed_mps: [0.8, 2.0], sensing_radius_m: [20, 90]}
targets:
  count: [1, 8]
  speed_ratio: [1.0, 2.0]
  evasive_share: 0.5
  route_points: [1, 6]
  loop_share: 0.5
ground_stations: {count: [1, 6]}
time: {dt_s: 2.0, steps: [30, 90]}
