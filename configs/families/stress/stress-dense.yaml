# A stress family, not a benchmark: many small obstacles with 12 m passages, and UAVs that take
# eq. (1)'s turn at once (no turn rate). It checks that every policy flies it without a crash or
# a breach of d_min.
name: stress-dense
description: many small obstacles, narrow passages, UAVs that turn at once
arena: {width_m: [180, 260], height_m: [180, 260]}
obstacles: {count: [10, 16], radius_m: [6, 18], passage_m: 12}
uavs: {count: [2, 8], speed_mps: [1.0, 2.5], sensing_radius_m: [25, 80], turn_rate_deg_s: null}
targets: {count: [1, 3], speed_ratio: [1.0, 1.5], evasive_share: 0.9, route_points: [2, 5]}
ground_stations: {count: [1, 4]}
time: {dt_s: 1.0, steps: [60, 120]}
