"""The paper (Cai & Zheng) as a pure library: no sockets, no clocks, no file I/O.

The subpackages follow the paper and the data's way through it:

- :mod:`planner.world` — Sect. 2: the arena and obstacles, UAV kinematics (eq. 1), sensing (eq. 2),
  target motion (eq. 3-5), the ground stations' Kalman filters and their fusion, separation.
- :mod:`planner.predict` — Sect. 3.1-3.2: the trunk trajectory (eq. 6-7) and intent (eq. 8-13).
- :mod:`planner.partition` — Sect. 3.3: the planning map, MDA distance and MDA-Voronoi partition
  (eq. 15-16), sensing regions, reachable regions and coverage holes (Def. 2-5, eq. 17-21).
- :mod:`planner.tactics` — Sect. 3.4: Def. 6 strategies, relay planning, the action set of eq. (26)
  and the safe choice among it, the safety layer, search, and the strategy policy.
- :mod:`planner.learn` — Sect. 4: stage-game equilibria, Nash-Q and independent Q (eq. 22-25),
  the reward (eq. 27-30) and training.
- :mod:`planner.sim` — Sect. 5: what a policy sees (snapshot), the policy interface and the
  catalogue of policies, the in-process simulator, the metrics and the passive baseline.

Top level: :mod:`planner.config` (the scenario, validated once) and :mod:`planner.wire` (what the
MAVLink links carry, as numbers).
"""
