"""MDA distance and the MDA-Voronoi partition, eq. (15)-(16).

Eq. (15): d(U_i, q) = α̃ d_min(U_i, q) + β̃ θ_min(U_i, q), where d_min is the length of the
shortest obstacle-avoiding route from the UAV to q and θ_min the sum of the turns along that route,
including the first turn from the UAV's heading (Fig. 4a: θ = ∠EAB + ∠FBQ for the route A→B→Q).
The route is exact: a taut polyline through the vertices of the obstacles inflated by d_min
(:mod:`planner.partition.planning_map`), never a grid path. Angles enter eq. (15) in degrees
(docs/paper-notes.md, eq. 15), so with α̃ = 2/3, β̃ = 1/3 a 180° turn weighs as 90 m of path.

Eq. (16): Π_i = {q : d(U_i, q) <= d(U_j, q) for all j}; ties go to the lower index.

>>> import numpy as np
>>> from planner.world.geometry import WorldMap
>>> from planner.partition.planning_map import PlanningMap
>>> pm = PlanningMap(WorldMap(100.0, 100.0, []), d_min_m=5.0, resolution_m=10.0)
>>> f = mda_to_points(pm, np.array([0.0, 0.0]), 0.0, np.array([[30.0, 40.0]]))
>>> round(float(f.length_m[0]), 6), round(float(np.degrees(f.turn_rad[0])), 4)
(50.0, 53.1301)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import shapely
from numpy.typing import NDArray

from planner.partition.planning_map import PlanningMap, ViewTangents, turn_between_rad

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class MdaField:
    """Shortest-route length (Q,), total turning (Q,), and the route's first aim point (Q, 2):
    the point itself when seen directly, else the first inflated-hull vertex of the route."""

    length_m: FloatArray
    turn_rad: FloatArray
    first_hop_m: FloatArray
    last_vertex: IntArray  # -1: direct line of sight

    def mda(self, alpha_tilde: float, beta_tilde: float) -> FloatArray:
        """Eq. (15), with θ in degrees."""
        return alpha_tilde * self.length_m + beta_tilde * np.degrees(self.turn_rad)


@dataclass(frozen=True)
class _Source:
    """The route's start after leaving an inflated hull if the UAV is inside one."""

    start_m: FloatArray
    heading_vec: FloatArray
    prefix_m: float
    prefix_turn_rad: float
    hull: int  # a hull the route's start is still inside (it stepped out of another), or -1
    vertex_seen: NDArray[np.bool_]
    vertex_cost_m: FloatArray  # D[v]: route length from start to each vertex
    vertex_turn_rad: FloatArray  # turning up to arriving at v (incl. initial turn)
    vertex_in_dir: FloatArray  # (K, 2) direction of arrival at v
    vertex_first_hop: FloatArray  # (K, 2) first vertex of the route to v
    vertex_first_index: IntArray  # (K,) index of that first vertex (-1: unreachable)
    tangents: ViewTangents  # every hull's and core's tangents from the start (view_tangents)


#: How many UAV poses' sources a planning map keeps: a step routes from each pose several times
#: (the partition of eq. 16, then the steering of eq. 26), and a new step brings new poses.
SOURCE_MEMO_SIZE = 64


def _source(pm: PlanningMap, position_m: FloatArray, heading_rad: float) -> _Source:
    """The routes' start from a UAV pose: computed once per pose and kept in the planning map
    (a pure function of the map and the pose, so a kept one is the one that would be made)."""
    p = np.array(position_m, dtype=float).reshape(2)  # a copy: the kept source must not move
    key = (float(p[0]), float(p[1]), float(heading_rad))
    memo = pm.source_memo
    src = memo.get(key)
    if src is None:
        if len(memo) >= SOURCE_MEMO_SIZE:
            memo.clear()
        src = memo[key] = _make_source(pm, p, float(heading_rad))
    return src


def _make_source(pm: PlanningMap, position_m: FloatArray, heading_rad: float) -> _Source:
    p = np.asarray(position_m, dtype=float)
    heading = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    prefix, prefix_turn, hull_in = 0.0, 0.0, -1
    start = p
    inside = pm.hull_index(p[None, 0], p[None, 1])[0]
    if inside >= 0:
        # Closer than d_min to an obstacle: the route first leaves the inflated hull by the
        # nearest boundary point (so the UAV is never trapped), then plans as usual. Where
        # hulls overlap it leaves all of them at once: the outline of their union.
        ring = pm.hull_regions[int(inside)].exterior
        near = shapely.line_interpolate_point(
            ring, shapely.line_locate_point(ring, shapely.Point(p))
        )
        e = np.array([near.x, near.y])
        out = e - p
        norm = float(np.linalg.norm(out))
        if norm > 1e-9:
            start = e + out / norm * 1e-3
            prefix = norm
            prefix_turn = float(turn_between_rad(heading, out))
            heading = out / norm
        hull_in = int(pm.hull_index(start[None, 0], start[None, 1])[0])
    k = len(pm.vertices_m)
    seen = np.zeros(k, dtype=bool)
    if k:
        seen = pm.segments_clear(np.repeat(start[None], k, 0), pm.vertices_m)
        seen &= np.linalg.norm(pm.vertices_m - start, axis=1) > 1e-9
    direct = np.where(seen, np.linalg.norm(pm.vertices_m - start, axis=1), np.inf)
    if k:
        via = direct[:, None] + pm.vertex_dist  # (u, v)
        best_u = np.argmin(via, axis=0)
        cost = via[best_u, np.arange(k)]
    else:
        best_u = np.zeros(0, dtype=np.int64)
        cost = np.zeros(0)
    turn = np.full(k, np.inf)
    in_dir = np.zeros((k, 2))
    first_hop = np.zeros((k, 2))
    # Every reachable vertex v at once, by its route's first vertex u: the turn onto the first
    # leg, then (u != v) onto the second leg and along the rest (added in that order).
    vs = np.flatnonzero(np.isfinite(cost))
    us = best_u[vs]
    first_leg = pm.vertices_m[us] - start  # (F, 2)
    t = turn_between_rad(heading[None, :], first_leg)
    first_hop[vs] = pm.vertices_m[us]
    in_dir[vs] = first_leg
    on = us != vs  # routes with more than one vertex
    u2, v2 = us[on], vs[on]
    second = pm.vertices_m[pm.vertex_succ[u2, v2]] - pm.vertices_m[u2]
    t[on] = t[on] + turn_between_rad(first_leg[on], second)
    t[on] = t[on] + pm.vertex_inner_turn[u2, v2]
    in_dir[v2] = pm.vertices_m[v2] - pm.vertices_m[pm.vertex_pred[u2, v2]]
    turn[vs] = t
    first_index = np.where(np.isfinite(cost), best_u, -1).astype(np.int64)
    return _Source(
        start,
        heading,
        prefix,
        prefix_turn,
        hull_in,
        seen,
        cost,
        turn,
        in_dir,
        first_hop,
        first_index,
        pm.view_tangents(start, hull_in),
    )


def _route_points(
    xs, ys, seen, visible, sx, sy, hx, hy, verts, cost, vturn, in_dir, length, turn, last
):  # type: ignore[no-untyped-def]  # noqa: E501
    """Per point: the direct route if the start sees it, else the best last vertex v (visible
    from the point, ``visible`` is (Q, K)) of start -> ... -> v -> point. Writes the length, the
    turning (initial turn or the final turn at v included) and v (-1 for direct)."""
    k = verts.shape[0]
    for c in range(xs.shape[0]):
        if seen[c]:
            bx, by = xs[c] - sx, ys[c] - sy
            length[c] = math.hypot(bx, by)
            turn[c] = abs(math.atan2(hx * by - hy * bx, hx * bx + hy * by))
            last[c] = -1
            continue
        best = np.inf
        bv = -1
        for v in range(k):
            if visible[c, v] and cost[v] < best:
                d = cost[v] + math.hypot(xs[c] - verts[v, 0], ys[c] - verts[v, 1])
                if d < best:
                    best = d
                    bv = v
        last[c] = bv
        if bv >= 0:
            length[c] = best
            ax, ay = in_dir[bv, 0], in_dir[bv, 1]
            bx, by = xs[c] - verts[bv, 0], ys[c] - verts[bv, 1]
            turn[c] = vturn[bv] + abs(math.atan2(ax * by - ay * bx, ax * bx + ay * by))
        else:
            length[c] = np.inf
            turn[c] = np.inf


#: The compiled kernel. The plain function above stays undecorated so that it can be read, tested
#: and mutated as Python (``NUMBA_DISABLE_JIT=1`` makes this the plain function itself).
_route_kernel = numba.njit(cache=True)(_route_points)


def _route(
    pm: PlanningMap,
    src: _Source,
    xs: FloatArray,
    ys: FloatArray,
    point_hull: IntArray,
    in_core: NDArray[np.bool_],
    vertex_visible: NDArray[np.bool_],
    in_obstacle: NDArray[np.bool_],
) -> MdaField:
    """``vertex_visible`` is (Q, K): which vertices each point sees."""
    q = len(xs)
    length = np.empty(q)
    turn = np.empty(q)
    last = np.empty(q, dtype=np.int64)
    seen = pm.visible_from(src.start_m, xs, ys, point_hull, src.hull, in_core, src.tangents)
    _route_kernel(
        xs,
        ys,
        seen,
        vertex_visible,
        float(src.start_m[0]),
        float(src.start_m[1]),
        float(src.heading_vec[0]),
        float(src.heading_vec[1]),
        pm.vertices_m.reshape(-1, 2),
        src.vertex_cost_m,
        src.vertex_turn_rad,
        src.vertex_in_dir.reshape(-1, 2),
        length,
        turn,
        last,
    )
    hop = np.stack([xs, ys], axis=1).astype(float)
    via = last >= 0
    hop[via] = src.vertex_first_hop[last[via]]
    if src.prefix_m > 0:
        length += src.prefix_m
        turn += src.prefix_turn_rad
        hop[:] = src.start_m  # the first aim point is the way out of the inflated hull
    length[in_obstacle] = np.inf
    turn[in_obstacle] = np.inf
    return MdaField(length, turn, hop, last)


def _point_view(
    pm: PlanningMap, points_m: FloatArray
) -> tuple[
    FloatArray, FloatArray, IntArray, NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]
]:
    """What routes to points (Q, 2) need whoever flies them: x, y, the hull each lies in, whether
    it lies inside that hull's core, which vertices each sees (Q, K), and whether it is inside an
    obstacle."""
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    xs, ys = pts[:, 0], pts[:, 1]
    point_hull = pm.hull_index(xs, ys)
    in_core = pm.in_own_core(xs, ys, point_hull)
    vis = np.ascontiguousarray(pm.vertex_visibility(xs, ys, point_hull).T)
    return xs, ys, point_hull, in_core, vis, pm.world.inside_obstacle(pts)


def mda_to_points(
    pm: PlanningMap, position_m: FloatArray, heading_rad: float, points_m: FloatArray
) -> MdaField:
    """Shortest routes from one UAV (position, heading) to arbitrary points (Q, 2)."""
    return _route(pm, _source(pm, position_m, heading_rad), *_point_view(pm, points_m))


def mda_each_to_point(
    pm: PlanningMap, positions_m: FloatArray, headings_rad: FloatArray, points_m: FloatArray
) -> MdaField:
    """UAV i's shortest route to point i (N >= 1, 2), for every i, with one visibility pass
    for all the points: the same numbers as ``mda_to_points`` per UAV."""
    view = _point_view(pm, points_m)
    rows = [
        _route(pm, _source(pm, p, float(h)), *(a[i : i + 1] for a in view))
        for i, (p, h) in enumerate(zip(positions_m, headings_rad, strict=True))
    ]
    return MdaField(
        *(np.concatenate([getattr(r, f) for r in rows]) for f in MdaField.__dataclass_fields__)
    )


def route_polylines(
    pm: PlanningMap, position_m: FloatArray, heading_rad: float, points_m: FloatArray
) -> list[FloatArray]:
    """The whole shortest route from one UAV to each of the points (Q, 2), as polylines (P, 2):
    the UAV, any way out of an inflated hull, the hull vertices in order, the point. One source
    and one visibility pass serve all the points. A point no route reaches (inside an obstacle)
    gets the straight line to it."""
    pts_q = np.asarray(points_m, dtype=float).reshape(-1, 2)
    src = _source(pm, position_m, heading_rad)
    field = _route(pm, src, *_point_view(pm, pts_q))
    head = [np.asarray(position_m, dtype=float)]
    if src.prefix_m > 0:
        head.append(src.start_m)
    out = []
    for q, v in enumerate(field.last_vertex.tolist()):
        pts = list(head)
        if v >= 0:
            u = int(src.vertex_first_index[v])
            chain = [v]
            while chain[-1] != u:
                chain.append(int(pm.vertex_pred[u, chain[-1]]))
            pts.extend(pm.vertices_m[c] for c in reversed(chain))
        pts.append(pts_q[q])
        out.append(np.array(pts))
    return out


def route_polyline(
    pm: PlanningMap, position_m: FloatArray, heading_rad: float, point_m: FloatArray
) -> FloatArray:
    """The whole shortest route from a UAV to one point, as its polyline (P, 2)
    (:func:`route_polylines` for one point)."""
    return route_polylines(pm, position_m, heading_rad, np.asarray(point_m, dtype=float)[None])[0]


def mda_to_grid(pm: PlanningMap, position_m: FloatArray, heading_rad: float) -> MdaField:
    """Shortest routes from one UAV to every cell of the planning grid (cached rasters)."""
    return _route(
        pm,
        _source(pm, position_m, heading_rad),
        pm.cell_x,
        pm.cell_y,
        pm.cell_hull,
        pm.cell_in_core,
        pm.cell_vertex_visible,
        pm.cell_in_obstacle,
    )


def mda_partition(
    pm: PlanningMap,
    positions_m: FloatArray,
    headings_rad: FloatArray,
    alpha_tilde: float,
    beta_tilde: float,
) -> tuple[IntArray, FloatArray]:
    """Eq. (16) on the grid: labels (C,) with the index of the MDA-nearest UAV (-1 in obstacles),
    and the MDA distances (N, C)."""
    fields = [mda_to_grid(pm, p, float(h)) for p, h in zip(positions_m, headings_rad, strict=True)]
    dist = np.stack([f.mda(alpha_tilde, beta_tilde) for f in fields])
    labels = np.argmin(dist, axis=0).astype(np.int64)
    labels[~np.isfinite(dist.min(axis=0))] = -1
    return labels, dist


def nearest_uav_by_mda(
    pm: PlanningMap,
    positions_m: FloatArray,
    headings_rad: FloatArray,
    points_m: FloatArray,
    alpha_tilde: float,
    beta_tilde: float,
) -> tuple[IntArray, list[MdaField]]:
    """Eq. (16) for arbitrary points: the MDA-Voronoi owner of each point (-1 if unreachable),
    and each UAV's routes to the points."""
    view = _point_view(pm, points_m)  # once for all UAVs
    fields = [
        _route(pm, _source(pm, p, float(h)), *view)
        for p, h in zip(positions_m, headings_rad, strict=True)
    ]
    dist = np.stack([f.mda(alpha_tilde, beta_tilde) for f in fields]).reshape(len(fields), -1)
    owner = np.argmin(dist, axis=0).astype(np.int64)
    owner[~np.isfinite(dist.min(axis=0))] = -1
    return owner, fields
