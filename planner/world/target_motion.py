"""Target motion, eq. (3)-(5): near-constant velocity, with a UAV- and cover-dependent speed.

Eq. (3): X(k) = Γ X(k-1) + ω_X(k-1) with X = [x, y, ẋ, ẏ] and Γ the constant-velocity transition.
Eq. (4)-(5), normalised (docs/paper-notes.md, eq. 4-5):

    v(k) = V + R(r_lo, r_hi) * exp(-(d_uav / L_uav) * min(d_obs / L_cover, 1))

where d_uav is the distance to the nearest UAV (the paper's U_j), d_obs the distance to the nearest
obstacle's surface (so ϖ = 1/d_obs of eq. 5 becomes L_cover / d_obs, and an obstacle farther than
L_cover offers no cover), and L_uav, L_cover are scale lengths (by default the sensing radius r
and the neighbourhood radius δ). The closer the target is to a UAV, and the closer to cover, the
faster it runs; it is always faster than V.

The direction comes from a behaviour (the paper leaves it open; docs/paper-notes.md, eq. 3):
``waypoints`` (scripted) or ``evasive`` (destination, cover from the nearest UAV, decoy turns).
Both steer around obstacles and stay in the arena.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import SpeedModel, TargetSpec
from planner.world.geometry import WorldMap
from planner.world.kinematics import wrap_angle_rad

FloatArray = NDArray[np.float64]

#: Distance at which a waypoint or destination counts as reached.
ARRIVAL_RADIUS_M = 6.0
#: Clearance the targets keep from obstacle surfaces and the arena edge while steering.
TARGET_CLEARANCE_M = 2.0
#: Steering candidates are tried at this spacing on each side of the desired heading.
_CANDIDATE_STEP_RAD = math.radians(10.0)
_CANDIDATE_OFFSETS = np.array(
    [0.0] + [s * k * _CANDIDATE_STEP_RAD for k in range(1, 18) for s in (1.0, -1.0)] + [math.pi]
)


def _norm(v: FloatArray) -> float:
    """|v| of a 2-vector: sqrt(x² + y²), without ``np.linalg.norm``'s overhead. numpy's is
    sqrt of a BLAS dot product, whose last bit depends on the BLAS kernel: with OpenBLAS's
    Haswell kernel it is this, with its SkylakeX kernel it differs on about 8 % of vectors."""
    x, y = float(v[0]), float(v[1])
    return math.sqrt(x * x + y * y)


def _unit(v: FloatArray) -> FloatArray:
    norm = _norm(v)
    return v / norm if norm > 1e-12 else np.zeros(2)


def transition_matrix(dt_s: float) -> FloatArray:
    """Γ of eq. (3) for the state [x, y, ẋ, ẏ]."""
    return np.array(
        [[1.0, 0.0, dt_s, 0.0], [0.0, 1.0, 0.0, dt_s], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


def target_speed_mps(
    model: SpeedModel, nearest_uav_m: float, nearest_obstacle_m: float, boost_mps: float
) -> float:
    """Eq. (4)-(5), normalised. ``boost_mps`` is the draw R(r_lo, r_hi).

    The cover factor d_obs / L_cover is capped at 1: an obstacle farther than L_cover (δ, the
    neighbourhood of eq. 10) gives no cover, so the target is then V + R exp(-d_uav / L_uav).

    >>> from planner.config import SpeedModel
    >>> m = SpeedModel(1.5, 1.0, 2.0, 65.0, 20.0)
    >>> round(target_speed_mps(m, 65.0, 20.0, 1.0), 6)  # 1.5 + exp(-1)
    1.867879
    """
    cover = min(nearest_obstacle_m / model.cover_scale_m, 1.0)
    exponent = (nearest_uav_m / model.uav_scale_m) * cover
    return model.base_mps + boost_mps * math.exp(-exponent)


@dataclass
class TargetState:
    """The true state of one target (mutable: owned by the simulator)."""

    position_m: FloatArray
    velocity_mps: FloatArray
    heading_rad: float
    speed_mps: float


class TargetMover:
    """Moves one target: behaviour -> desired heading -> obstacle-aware steering -> eq. (3)-(5).

    All random draws come from the ``rng`` passed to :meth:`step`.
    """

    def __init__(self, spec: TargetSpec, world: WorldMap) -> None:
        self.spec = spec
        self.world = world
        heading = math.radians(spec.heading_deg)
        self.state = TargetState(
            position_m=np.asarray(spec.start_m, dtype=float),
            velocity_mps=np.zeros(2),
            heading_rad=heading,
            speed_mps=spec.speed.base_mps,
        )
        self.point_index = 0
        self.boost_mps = spec.speed.boost_min_mps
        self.next_boost_draw_s = 0.0
        self.decoy_offset_rad = 0.0
        self.decoy_until_s = -1.0
        self.avoid_side = 0.0
        self.mode = "destination"
        self.cover_since_s: float | None = None
        self.cover_ready_s = 0.0

    # ------------------------------------------------------------------ behaviour

    def _goal_heading(self, uav_positions_m: FloatArray, time_s: float) -> float:
        """The heading the behaviour asks for, before obstacle avoidance."""
        spec = self.spec.behaviour
        pos = self.state.position_m
        points = spec.points_m
        while self.point_index < len(points):
            goal = np.asarray(points[self.point_index])
            if _norm(goal - pos) > ARRIVAL_RADIUS_M:
                break
            self.point_index += 1
            if spec.loop and self.point_index >= len(points):
                self.point_index = 0
                break
        goal_dir = None
        if self.point_index < len(points):
            goal_dir = _unit(np.asarray(points[self.point_index]) - pos)
        self.mode = "destination" if goal_dir is not None else "hold-course"
        if spec.kind == "evasive" and len(uav_positions_m):
            gaps = np.linalg.norm(uav_positions_m - pos, axis=1)
            nearest = uav_positions_m[int(np.argmin(gaps))]
            gap = float(gaps.min())
            if goal_dir is None:
                # Destinations used up: run from the nearest UAV.
                self.mode = "flee"
                goal_dir = _unit(pos - nearest)
            elif gap <= spec.cover_range_m and time_s >= self.cover_ready_s:
                # Run for the far side of the nearest obstacle (as seen from the nearest UAV)
                # while that UAV can see the target and cover is not behind it; a cover dash
                # lasts at most cover_max_s, then the target ignores cover for cover_cooldown_s
                # (so it does not circle one obstacle for ever).
                seen = not self.world.polygons or bool(
                    self.world.line_of_sight(nearest[None], pos[None])[0]
                )
                hide = self._hiding_point(nearest) if seen else None
                if hide is not None and float(np.dot(_unit(hide - pos), goal_dir)) > -0.5:
                    if self.cover_since_s is None:
                        self.cover_since_s = time_s
                    if time_s - self.cover_since_s <= spec.cover_max_s:
                        self.mode = "cover"
                        goal_dir = _unit(hide - pos)
                    else:
                        self.cover_since_s = None
                        self.cover_ready_s = time_s + spec.cover_cooldown_s
        if self.mode != "cover" and self.cover_since_s is not None:
            self.cover_since_s = None
            self.cover_ready_s = time_s + spec.cover_cooldown_s
        if goal_dir is None:
            return self.state.heading_rad
        return math.atan2(goal_dir[1], goal_dir[0])

    def _hiding_point(self, uav_m: FloatArray) -> FloatArray | None:
        """A point just behind the obstacle nearest to the target, as seen from the UAV; None when
        there is no obstacle, or the nearest one is more than the cover range away (in the open
        the target keeps to its destinations, makes its decoy turns, and flees the nearest UAV
        once its destinations are used up)."""
        if not self.world.polygons:
            return None
        pos = self.state.position_m
        dists = self.world.distances_to_each_obstacle_m(pos[None])[0]
        k = int(np.argmin(dists))
        if dists[k] > self.spec.behaviour.cover_range_m:
            return None
        poly = self.world.polygons[k]
        centre = self.world.centroids_m[k]
        away = centre - uav_m
        norm = _norm(away)
        if norm < 1e-9:
            return None
        minx, miny, maxx, maxy = poly.bounds
        reach = 0.5 * math.hypot(maxx - minx, maxy - miny) + 3.0 * TARGET_CLEARANCE_M
        point = centre + away / norm * reach
        point[0] = min(
            max(point[0], 2 * TARGET_CLEARANCE_M), self.world.width_m - 2 * TARGET_CLEARANCE_M
        )
        point[1] = min(
            max(point[1], 2 * TARGET_CLEARANCE_M), self.world.height_m - 2 * TARGET_CLEARANCE_M
        )
        return point

    def _steer(
        self, desired_rad: float, lookahead_m: float, clearance_m: float | None = None
    ) -> float:
        """The candidate heading nearest to ``desired_rad`` whose look-ahead segment is clear of
        inflated obstacles and stays inside the arena; keeps to one side while going round.
        ``clearance_m``: the target's distance to the nearest obstacle now, if the caller has it."""
        pos = self.state.position_m
        # The end of the look-ahead must keep the clearance, or at least not lose any when the
        # target is already closer than that (so it can always back away from a wall).
        if clearance_m is None:
            clearance_m = float(self.world.obstacle_distance_m(pos[None])[0])
        need = min(TARGET_CLEARANCE_M, clearance_m)
        # The desired heading itself (offset 0, first in either order) is tried first, alone: in
        # the open it is clear and the other candidates are not needed (the same test, element
        # by element).
        headings = desired_rad + _CANDIDATE_OFFSETS[:1]
        ok = self._clear(pos, headings, lookahead_m, need)
        if ok[0]:
            self.avoid_side = 0.0
            return float(wrap_angle_rad(float(headings[0])))
        offsets = _CANDIDATE_OFFSETS
        if self.avoid_side != 0.0:
            # Prefer the side already chosen, so the target does not dither at an obstacle.
            offsets = np.concatenate([[0.0], np.abs(offsets[1:-1:2]) * self.avoid_side, [math.pi]])
            offsets = np.concatenate([offsets, -offsets[1:-1]])
        headings = desired_rad + offsets
        ok = self._clear(pos, headings, lookahead_m, need)
        if not ok.any():
            return float(wrap_angle_rad(desired_rad + math.pi))
        first = int(np.argmax(ok))  # not 0: that one was tried first
        if self.avoid_side == 0.0:
            self.avoid_side = float(np.sign(offsets[first]))
        return float(wrap_angle_rad(float(headings[first])))

    def _clear(
        self, pos: FloatArray, headings: FloatArray, lookahead_m: float, need_m: float
    ) -> NDArray[np.bool_]:
        """Which of the ``headings`` have a look-ahead segment that meets no obstacle, ends
        inside the arena by the clearance and ends at least ``need_m`` from every obstacle."""
        ends = pos + lookahead_m * np.stack([np.cos(headings), np.sin(headings)], axis=1)
        margin = TARGET_CLEARANCE_M
        in_arena = (
            (ends[:, 0] >= margin)
            & (ends[:, 0] <= self.world.width_m - margin)
            & (ends[:, 1] >= margin)
            & (ends[:, 1] <= self.world.height_m - margin)
        )
        starts = np.repeat(pos[None], len(ends), axis=0)
        hits = ~self.world.line_of_sight(starts, ends)
        return in_arena & ~hits & ~self.world.within_obstacle_distance(ends, need_m)

    # ------------------------------------------------------------------ dynamics

    def step(
        self, time_s: float, dt_s: float, uav_positions_m: FloatArray, rng: np.random.Generator
    ) -> TargetState:
        """Advance the target by ``dt_s``. ``uav_positions_m`` (N, 2): the target sees the UAVs."""
        spec = self.spec
        beh = spec.behaviour
        st = self.state
        uavs = np.asarray(uav_positions_m, dtype=float).reshape(-1, 2)

        if time_s >= self.next_boost_draw_s:
            # R(r_lo, r_hi) of eq. (4) is drawn once per second of world time.
            self.boost_mps = float(rng.uniform(spec.speed.boost_min_mps, spec.speed.boost_max_mps))
            self.next_boost_draw_s = math.floor(time_s) + 1.0
        if beh.decoy_rate_hz > 0 and time_s >= self.decoy_until_s:
            self.decoy_offset_rad = 0.0
            if rng.random() < 1.0 - math.exp(-beh.decoy_rate_hz * dt_s):
                lo, hi = beh.decoy_turn_deg
                side = 1.0 if rng.random() < 0.5 else -1.0
                self.decoy_offset_rad = side * math.radians(float(rng.uniform(lo, hi)))
                self.decoy_until_s = time_s + beh.decoy_duration_s

        desired = self._goal_heading(uavs, time_s)
        if self.mode != "cover":
            desired += self.decoy_offset_rad

        d_uav = (
            float(np.min(np.linalg.norm(uavs - st.position_m, axis=1))) if len(uavs) else math.inf
        )
        # Beyond the cover scale (eq. 5's cap) and the steering clearance every distance
        # counts alike: it is measured only where it may be nearer.
        d_obs = float(
            self.world.obstacle_distance_below_m(
                st.position_m[None], max(spec.speed.cover_scale_m, TARGET_CLEARANCE_M)
            )[0]
        )
        speed = target_speed_mps(spec.speed, d_uav, d_obs, self.boost_mps)
        lookahead = max(10.0, 3.0 * speed)
        chosen = self._steer(desired, lookahead, d_obs)
        max_turn = math.radians(beh.max_turn_rate_deg_s) * dt_s
        error = float(wrap_angle_rad(chosen - st.heading_rad))
        heading = float(wrap_angle_rad(st.heading_rad + max(-max_turn, min(max_turn, error))))

        # Eq. (3): X(k) = Γ X(k-1) + ω_X, with the velocity set by eq. (4) and the heading.
        velocity = speed * np.array([math.cos(heading), math.sin(heading)])
        velocity = velocity + rng.normal(0.0, spec.process_noise_mps2 * dt_s, size=2)
        state = np.concatenate([st.position_m, velocity])
        nxt = transition_matrix(dt_s) @ state
        new_pos = nxt[:2]
        blocked = bool(self.world.inside_obstacle(new_pos[None])[0]) or not bool(
            self.world.inside_arena(new_pos[None])[0]
        )
        if blocked:
            # The heading lags the steering (turn-rate limit): step along the steered heading
            # instead, and stay put only if that is blocked too.
            velocity = speed * np.array([math.cos(chosen), math.sin(chosen)])
            new_pos = st.position_m + velocity * dt_s
            if bool(self.world.inside_obstacle(new_pos[None])[0]) or not bool(
                self.world.inside_arena(new_pos[None])[0]
            ):
                new_pos = st.position_m.copy()
                velocity = np.zeros(2)
        self.state = TargetState(new_pos, velocity, heading, speed)
        return self.state
