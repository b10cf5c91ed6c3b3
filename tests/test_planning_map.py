"""The planner's static map (Sect. 2.4, eq. 15): inflated hulls, visibility, graph and grid."""

import math

import numpy as np
import pytest
import shapely

from planner.partition.planning_map import (
    PlanningMap,
    shadow_mask,
    shadow_masks,
    shadow_tangents,
    turn_between_rad,
)
from planner.world.geometry import WorldMap

WALL = [(40, 20), (60, 20), (60, 100), (40, 100)]
WALLS = [WALL, [(100, 60), (120, 60), (120, 180), (100, 180)]]


def _walls_map(resolution_m=10.0, tol=0.0):
    return PlanningMap(WorldMap(200, 200, WALLS), 5.0, resolution_m, hull_tolerance_m=tol)


def _clear(a, b, hulls):
    """Independent: the open segment meets no hull's interior (DE-9IM 'T********')."""
    seg = shapely.LineString([a, b])
    return not any(seg.relate_pattern(h, "T********") for h in hulls)


def test_turn_between_is_the_unsigned_angle():
    a = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    b = np.array([[0.0, 3.0], [-1.0, 0.0], [1.0, -1.0], [1.0, 0.0], [2.0, 2.0]])
    assert turn_between_rad(a, b).tolist() == pytest.approx(
        [math.pi / 2, math.pi, math.pi / 4, math.pi / 2, 0.0]
    )
    assert float(turn_between_rad(np.array([0.0, -1.0]), np.array([-1.0, 1.0]))) == pytest.approx(
        3 * math.pi / 4
    )


def test_inflated_hull_of_a_rectangle_is_the_rectangle_grown_by_d_min_plus_tolerance():
    """Mitred offset by d_min + tol (5 + 1), simplified by tol, convex, counter-clockwise."""
    pm = PlanningMap(WorldMap(200, 200, [WALL]), 5.0, 10.0)
    (hull,) = pm.hulls
    assert hull.vertices_m.tolist() == [[34, 14], [66, 14], [66, 106], [34, 106]]
    assert hull.polygon.exterior.is_ccw and hull.polygon.area == pytest.approx(32 * 92)
    # The interior is shrunk by a hair: the boundary itself is not inside.
    assert not shapely.contains_xy(hull.interior, 34.0 + 5e-7, 50.0)
    assert shapely.contains_xy(hull.interior, 34.0 + 5e-6, 50.0)
    assert pm.d_min_m == 5.0 and pm.hull_tolerance_m == 1.0
    exact = PlanningMap(WorldMap(200, 200, [WALL]), 5.0, 10.0, hull_tolerance_m=0.0)
    assert exact.hulls[0].vertices_m.tolist() == [[35, 15], [65, 15], [65, 105], [35, 105]]


def test_inflated_hull_of_a_sharp_spike_is_mitred_up_to_ten_times_d_min():
    """The mitre limit 10: an 11° spike's mitre (5 / sin 5.5° = 52.2 m) is cut at 50 m."""
    spike = [(0.0, 100.0), (100.0, 100.0 - 9.63), (100.0, 100.0 + 9.63)]
    pm = PlanningMap(WorldMap(300, 300, [[(x + 100, y) for x, y in spike]]), 5.0, 10.0,
                     hull_tolerance_m=0.0)  # fmt: skip
    assert pm.hulls[0].vertices_m[:, 0].min() == pytest.approx(100.0 - 50.0)


def test_hull_index_interior_only_and_overlaps_go_to_the_lower_index():
    pm = PlanningMap(
        WorldMap(200, 200, [WALL, [(62, 50), (80, 50), (80, 70), (62, 70)]]), 5.0, 10.0,
        hull_tolerance_m=0.0,
    )  # fmt: skip
    xs = np.array([50.0, 35.0, 34.0, 63.0, 80.0, 150.0])
    ys = np.array([60.0, 60.0, 60.0, 60.0, 60.0, 60.0])
    # inside hull 0; on hull 0's edge; outside; in both (lower index); in hull 1 only; outside.
    assert pm.hull_index(xs, ys).tolist() == [0, -1, -1, 0, 1, -1]


def test_graph_drops_vertices_inside_other_hulls_and_outside_the_arena():
    near = [(62, 50), (80, 50), (80, 70), (62, 70)]
    edge = [(2, 150), (20, 150), (20, 160), (2, 160)]
    world = WorldMap(200, 200, [WALL, near, edge])
    pm = PlanningMap(world, 5.0, 10.0, hull_tolerance_m=0.0)
    # Hull 1 = [57, 85] x [45, 75]: its left corners lie inside hull 0 = [35, 65] x [15, 105].
    # Hull 2 = [-3, 25] x [145, 165]: its left corners lie outside the arena.
    assert pm.vertices_m.tolist() == [
        [35, 15], [65, 15], [65, 105], [35, 105], [85, 45], [85, 75], [25, 145], [25, 165]
    ]  # fmt: skip
    assert pm.vertex_hull.tolist() == [0, 0, 0, 0, 1, 1, 2, 2]


def test_graph_all_pairs_shortest_paths_with_inner_turns_by_hand():
    pm = _walls_map()
    v = {tuple(p): i for i, p in enumerate(pm.vertices_m.tolist())}
    a, b, c = v[(35.0, 15.0)], v[(65.0, 15.0)], v[(125.0, 55.0)]
    # (35, 15) -> (65, 15) -> (125, 55): (35, 15) does not see (125, 55) past wall 1's hull.
    assert pm.vertex_dist[a, c] == pytest.approx(30 + math.hypot(60, 40))
    assert pm.vertex_dist[c, a] == pytest.approx(30 + math.hypot(60, 40))
    assert pm.vertex_pred[a, c] == b and pm.vertex_succ[a, c] == b
    assert pm.vertex_succ[a, b] == b and pm.vertex_pred[a, b] == a
    assert pm.vertex_inner_turn[a, c] == pytest.approx(math.atan2(40, 60))  # the turn at (65,15)
    assert pm.vertex_inner_turn[a, b] == 0.0 and pm.vertex_inner_turn[a, a] == 0.0
    assert pm.vertex_succ[a, a] == -1 and pm.vertex_dist[a, a] == 0.0
    # Along an edge of a hull is clear: the two ends of wall 1's bottom edge see each other.
    assert pm.vertex_dist[a, b] == pytest.approx(30.0)
    # Independent: the graph's distances against shapely + csgraph on the same vertices.
    from scipy.sparse.csgraph import shortest_path

    hulls = [h.polygon for h in pm.hulls]
    k = len(pm.vertices_m)
    adj = np.zeros((k, k))
    for i in range(k):
        for j in range(k):
            if i != j and _clear(pm.vertices_m[i], pm.vertices_m[j], hulls):
                adj[i, j] = np.linalg.norm(pm.vertices_m[i] - pm.vertices_m[j])
    assert pm.vertex_dist == pytest.approx(shortest_path(adj, directed=False))
    # Every inner turn is the turning along the predecessor chain.
    for u in range(k):
        for w in range(k):
            path = [w]
            while path[-1] != u:
                path.append(int(pm.vertex_pred[u, path[-1]]))
            pts = pm.vertices_m[path[::-1]]
            seg = np.diff(pts, axis=0)
            ang = np.arctan2(seg[:, 1], seg[:, 0])
            inner = np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi).sum()
            assert pm.vertex_inner_turn[u, w] == pytest.approx(inner, abs=1e-12)
            if u != w:
                assert pm.vertex_succ[u, w] == path[-2]


def test_map_without_obstacles_has_an_empty_graph():
    pm = PlanningMap(WorldMap(100, 50, []), 5.0, 10.0)
    assert pm.hulls == () and pm.vertices_m.shape == (0, 2)
    assert pm.vertex_dist.shape == (0, 0) and pm.vertex_succ.shape == (0, 0)
    assert pm.cell_vertex_visible.shape == (50, 0)
    assert pm.segments_clear(np.zeros((2, 2)), np.ones((2, 2))).tolist() == [True, True]
    assert pm.hull_index(np.array([1.0]), np.array([1.0])).tolist() == [-1]


def test_segments_clear_blocks_only_the_hull_interior():
    pm = _walls_map()
    a = np.array([[20.0, 60.0], [35.0, 0.0], [20.0, 30.0], [0.0, 10.0], [80, 60]])
    b = np.array([[80.0, 60.0], [35.0, 120.0], [50.0, 0.0], [60.0, 10.0], [90, 60]])
    # through; along the edge x = 35; touching the corner (35, 15); below; between the walls
    assert pm.segments_clear(a, b).tolist() == [False, True, True, True, True]
    assert pm.segments_clear(np.zeros((0, 2)), np.zeros((0, 2))).tolist() == []


def test_shadow_of_a_hull_by_hand():
    """From (20, 60) wall 1's hull [35, 65] x [15, 105] spans the tangents (35, 15), (35, 105)."""
    pm = _walls_map()
    hull = pm.hulls[0]
    xs = np.array([80.0, 80.0, 30.0, 36.0, 40.0, 41.0, 40.0, 39.0, 50.0])
    ys = np.array([60.0, 120.0, 60.0, 0.0, 0.0, 0.0, 120.0, 120.0, 60.0])
    # behind; behind (top); in front; below; on the tangent ray through (35, 15) (grazing);
    # just inside that ray; on the ray through (35, 105); just outside it; inside, behind the chord
    hidden = shadow_mask(np.array([20.0, 60.0]), hull, xs, ys)
    assert hidden.tolist() == [True, True, False, False, False, True, False, False, True]
    expect = [not _clear((20.0, 60.0), p, [hull.polygon]) for p in zip(xs[:-1], ys[:-1])]
    assert hidden[:-1].tolist() == expect
    # From the other side (the chord is x = 65 there).
    xs, ys = np.array([10.0, 70.0]), np.array([60.0, 60.0])
    hidden = shadow_mask(np.array([90.0, 60.0]), hull, xs, ys)
    assert hidden.tolist() == [True, False]


def test_shadow_tangents_by_hand_and_kept_ones_change_nothing():
    """From (20, 60) the hull [35, 65] x [15, 105] is spanned clockwise-most by (35, 15) and
    counter-clockwise-most by (35, 105); from (90, 60) by (65, 105) and (65, 15). Passing the
    tangents gives the mask computed without them, and wrong ones give another mask."""
    pm = _walls_map()
    hull = pm.hulls[0]
    t1, t2 = shadow_tangents(np.array([20.0, 60.0]), hull)
    assert t1.tolist() == [35.0, 15.0] and t2.tolist() == [35.0, 105.0]
    t1, t2 = shadow_tangents(np.array([90.0, 60.0]), hull)
    assert t1.tolist() == [65.0, 105.0] and t2.tolist() == [65.0, 15.0]
    xs, ys = np.meshgrid(np.linspace(0, 100, 41), np.linspace(0, 120, 49))
    xs, ys = xs.ravel(), ys.ravel()
    view = np.array([20.0, 60.0])
    fresh = shadow_mask(view, hull, xs, ys)
    kept = shadow_mask(view, hull, xs, ys, shadow_tangents(view, hull))
    assert fresh.any() and np.array_equal(fresh, kept)
    swapped = shadow_mask(view, hull, xs, ys, shadow_tangents(view, hull)[::-1])
    assert not np.array_equal(fresh, swapped)


def test_vertex_visibility_with_kept_tangents_equals_looking_afresh(monkeypatch):
    """The planning map keeps each hull vertex's tangents of every other hull and of every core;
    its vertex visibility equals visible_from computed from scratch at every vertex, less the
    points outside the vertex's own hull in the interior cone at the vertex (computed here one
    point at a time), with one vertex (and one hull) per block, three, and all at once."""
    import planner.partition.planning_map as planning_map

    pm = _walls_map()
    xs, ys = np.meshgrid(np.linspace(1, 119, 30), np.linspace(1, 119, 30))
    xs, ys = xs.ravel(), ys.ravel()
    hull_of = pm.hull_index(xs, ys)
    vis = pm.vertex_visibility(xs, ys, hull_of)
    in_core = pm.in_own_core(xs, ys, hull_of)
    assert len(pm.vertices_m) >= 8
    coned = 0
    for i, v in enumerate(pm.vertices_m):
        own = int(pm.vertex_hull[i])
        fresh = pm.visible_from(v, xs, ys, hull_of, own, in_core)
        kept = pm.visible_from(v, xs, ys, hull_of, own, in_core, pm.vertex_view_tangents(i))
        assert np.array_equal(fresh, kept)
        a, b = pm._vertex_prev[i] - v, pm._vertex_next[i] - v
        cone = np.array([
            (b[0] * (y - v[1]) - b[1] * (x - v[0]) > 1e-9)
            and ((x - v[0]) * a[1] - (y - v[1]) * a[0] > 1e-9)
            and h != own
            for x, y, h in zip(xs, ys, hull_of, strict=True)
        ])  # fmt: skip
        coned += int((cone & fresh).sum())
        assert np.array_equal(vis[i], fresh & ~cone)
        t = pm.vertex_view_tangents(i)
        assert all(a.shape == (len(pm.hulls), 2) for a in t)
        # The own hull's rows hold the vertex itself (a viewer on a hull: never used).
        assert t[0][own].tolist() == v.tolist() and t[1][own].tolist() == v.tolist()
        for h in range(len(pm.hulls)):
            if h != own:
                fresh_hull = shadow_tangents(v, pm.hulls[h])
                assert t[0][h].tolist() == fresh_hull[0].tolist()
                assert t[1][h].tolist() == fresh_hull[1].tolist()
            fresh_core = shadow_tangents(v, pm.cores[h])
            assert t[2][h].tolist() == fresh_core[0].tolist()
            assert t[3][h].tolist() == fresh_core[1].tolist()
    assert coned > 0  # the cone hides points that visible_from alone would see
    v = pm.vertices_m[0]
    for block in (1, len(xs) * 3, len(xs) * len(pm.vertices_m)):
        monkeypatch.setattr(planning_map, "VISIBILITY_BLOCK", block)
        assert np.array_equal(pm.vertex_visibility(xs, ys, hull_of), vis)
        own = int(pm.vertex_hull[0])
        alone = pm.visible_from(v, xs, ys, hull_of, own, in_core)
        kept = pm.visible_from(v, xs, ys, hull_of, own, in_core, pm.vertex_view_tangents(0))
        assert np.array_equal(alone, kept)


def test_shadow_of_a_slanted_hull_agrees_with_segments_through_it():
    """A hull turned 30°, seen from 40 random view points outside it: a point outside the hull
    is hidden exactly when the segment from the view point to it crosses the hull's interior
    (shapely, independent). The chord between the tangents is slanted here, so both terms of
    the view point's side of it count."""
    rng = np.random.default_rng(7)
    c, s_ = math.cos(math.radians(30)), math.sin(math.radians(30))
    square = np.array([[-15.0, -30.0], [15.0, -30.0], [15.0, 30.0], [-15.0, 30.0]])
    corners = square @ np.array([[c, s_], [-s_, c]]) + [100.0, 100.0]
    pm = PlanningMap(WorldMap(200, 200, [corners.tolist()]), 1.0, 10.0, hull_tolerance_m=0.0)
    hull = pm.hulls[0]
    xs, ys = rng.uniform(0, 200, 400), rng.uniform(0, 200, 400)
    outside = ~shapely.contains_xy(hull.polygon, xs, ys)
    checked = hidden_seen = 0
    while checked < 40:
        view = rng.uniform(0, 200, 2)
        if hull.polygon.buffer(2.0).contains(shapely.Point(view)):
            continue
        checked += 1
        hidden = shadow_mask(view, hull, xs, ys)
        expect = [not _clear(view, (x, y), [hull.polygon]) for x, y in zip(xs, ys, strict=True)]
        assert hidden[outside].tolist() == np.array(expect)[outside].tolist()
        hidden_seen += int(hidden[outside].sum())
    assert hidden_seen > 100


def test_vertex_visibility_where_one_hull_hides_the_band_of_another():
    """Three walls, listed middle, left, right: from the right wall's vertices the middle wall
    hides points in the left wall's d_min band that the left wall's own core does not hide.
    The batched vertex visibility keeps both (the per-vertex reference, visible_from and the
    cone, as above)."""
    walls = [
        [(90, 40), (110, 40), (110, 160), (90, 160)],
        [(30, 40), (50, 40), (50, 160), (30, 160)],
        [(150, 40), (170, 40), (170, 160), (150, 160)],
    ]
    pm = PlanningMap(WorldMap(200, 200, walls), 5.0, 10.0, hull_tolerance_m=0.0)
    xs, ys = np.meshgrid(np.linspace(1, 199, 45), np.linspace(1, 199, 45))
    xs, ys = xs.ravel(), ys.ravel()
    hull_of = pm.hull_index(xs, ys)
    in_core = pm.in_own_core(xs, ys, hull_of)
    vis = pm.vertex_visibility(xs, ys, hull_of)
    left_band = (hull_of == 1) & ~in_core
    hidden_by_middle = 0
    for i, v in enumerate(pm.vertices_m):
        own = int(pm.vertex_hull[i])
        fresh = pm.visible_from(v, xs, ys, hull_of, own, in_core)
        a, b = pm._vertex_prev[i] - v, pm._vertex_next[i] - v
        dx, dy = xs - v[0], ys - v[1]
        cone = (b[0] * dy - b[1] * dx > 1e-9) & (dx * a[1] - dy * a[0] > 1e-9) & (hull_of != own)
        assert np.array_equal(vis[i], fresh & ~cone)
        if own == 2:
            by_middle = shadow_mask(v, pm.hulls[0], xs, ys) & left_band
            by_core = shadow_mask(v, pm.cores[1], xs, ys) & left_band
            hidden_by_middle += int((by_middle & ~by_core).sum())
            assert not np.any(vis[i] & by_middle)
    assert hidden_by_middle > 0


def test_shadow_masks_of_many_views_equal_each_view_alone():
    """shadow_masks over several view points and their own tangents gives, row by row, the
    mask of each view point alone (:func:`shadow_mask`)."""
    pm = _walls_map()
    hull = pm.hulls[0]
    views = np.array([[20.0, 60.0], [90.0, 60.0], [50.0, 118.0], [10.0, 5.0]])
    xs, ys = np.meshgrid(np.linspace(0, 100, 41), np.linspace(0, 120, 49))
    xs, ys = xs.ravel(), ys.ravel()
    tangents = [shadow_tangents(v, hull) for v in views]
    t1 = np.array([a for a, _ in tangents])
    t2 = np.array([b for _, b in tangents])
    many = shadow_masks(views, t1, t2, xs, ys)
    assert many.shape == (4, len(xs))
    for k, v in enumerate(views):
        alone = shadow_mask(v, hull, xs, ys)
        assert alone.any() and np.array_equal(many[k], alone)
    assert not np.array_equal(many[0], many[1])


def test_vertex_visibility_uses_the_kept_tangents_and_one_core_test(monkeypatch):
    """Looking from the hull vertices computes no tangents (they were kept when the map was
    built) and tests the points against the cores once for all the vertices."""
    import planner.partition.planning_map as planning_map

    pm = _walls_map()
    calls = {"tangents": 0, "cores": 0}
    real_tangents, real_cores = planning_map.shadow_tangents, PlanningMap.in_own_core

    def tangents(*args):
        calls["tangents"] += 1
        return real_tangents(*args)

    def cores(self, *args):
        calls["cores"] += 1
        return real_cores(self, *args)

    monkeypatch.setattr(planning_map, "shadow_tangents", tangents)
    monkeypatch.setattr(PlanningMap, "in_own_core", cores)
    xs, ys = np.linspace(1, 119, 50), np.linspace(119, 1, 50)
    pm.vertex_visibility(xs, ys, pm.hull_index(xs, ys))
    assert calls == {"tangents": 0, "cores": 1}
    pm.visible_from(np.array([20.0, 60.0]), xs, ys, pm.hull_index(xs, ys))  # a new view point
    # Each hull's and each core's once (view_tangents), whichever points are asked.
    assert calls["tangents"] == 2 * len(pm.hulls)


def test_visible_from_blocks_band_points_by_the_obstacle_and_leaves_the_viewers_hull():
    pm = _walls_map()
    xs = np.array([37.0, 80.0, 130.0, 63.0])
    ys = np.array([60.0, 60.0, 60.0, 60.0])
    ph = pm.hull_index(xs, ys)
    assert ph.tolist() == [0, -1, -1, 0]
    # (37, 60) lies in hull 0's band in front of wall 1: seen. (80, 60) is behind hull 0,
    # (130, 60) behind both; (63, 60) is in hull 0's band but behind the wall itself.
    seen = pm.visible_from(np.array([20.0, 60.0]), xs, ys, ph)
    assert seen.tolist() == [True, False, False, False]
    # A viewer on hull 0 (its vertex (35, 105)) leaves the points outside hull 0 to the caller:
    # (80, 60) is seen, (130, 60) is still behind hull 1; of the band points, (37, 60) is seen
    # and (63, 60) hidden by the wall (the line crosses it at x = 40, y = 97).
    seen = pm.visible_from(np.array([35.0, 105.0]), xs, ys, ph, view_hull=0)
    assert seen.tolist() == [True, True, False, False]
    seen = pm.visible_from(np.array([35.0, 105.0]), xs, ys, ph)
    assert seen.tolist() == [True, False, False, False]


def test_a_point_in_a_notch_of_a_non_convex_obstacle_ignores_its_hull():
    """An L-shaped obstacle: (30, 30) is in its notch (inside the obstacle's convex hull, outside
    the obstacle): it ignores that hull and stays reachable; a band point behind the L is not."""
    world = WorldMap(100, 100, [[(20, 20), (60, 20), (60, 25), (25, 25), (25, 60), (20, 60)]])
    pm = PlanningMap(world, 5.0, 10.0, hull_tolerance_m=0.0)
    xs, ys = np.array([30.0, 17.0]), np.array([30.0, 40.0])
    ph = pm.hull_index(xs, ys)
    assert ph.tolist() == [0, 0]
    seen = pm.visible_from(np.array([90.0, 90.0]), xs, ys, ph)
    assert seen.tolist() == [True, False]


def test_vertex_visibility_against_shapely_and_the_own_cone():
    pm = _walls_map()
    hulls = [h.polygon for h in pm.hulls]
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 200, (300, 2))
    ph = pm.hull_index(pts[:, 0], pts[:, 1])
    pts, ph = pts[ph < 0], ph[ph < 0]
    vis = pm.vertex_visibility(pts[:, 0], pts[:, 1], ph)
    expect = np.array([[_clear(v, p, hulls) for p in pts] for v in pm.vertices_m])
    assert np.array_equal(vis, expect)
    # The vertex (35, 15) of hull 0: the own interior cone (north-east) is blocked except for
    # points in hull 0 itself; along its edges (east, north) and outside it is seen.
    i = pm.vertices_m.tolist().index([35.0, 15.0])
    xs = np.array([80.0, 37.0, 100.0, 35.0, 80.0, 20.0])
    ys = np.array([60.0, 60.0, 15.0, 30.0, 10.0, 60.0])
    seen = pm.vertex_visibility(xs, ys, pm.hull_index(xs, ys))[i]
    assert seen.tolist() == [False, True, True, True, True, True]
    j = pm.vertices_m.tolist().index([65.0, 105.0])  # the opposite corner: cone south-west
    seen = pm.vertex_visibility(xs, ys, pm.hull_index(xs, ys))[j]
    # (37, 60) is in hull 0's band, but the line to it crosses the wall itself (at x = 60,
    # y = 97): the wall hides it.
    assert seen.tolist() == [True, False, True, False, True, False]
    assert np.array_equal(
        pm.cell_vertex_visible, pm.vertex_visibility(pm.cell_x, pm.cell_y, pm.cell_hull).T
    )


def test_planning_grid_cells_on_a_non_square_arena():
    """Cell centres at (i + 1/2) W / nx, nx = round(W / resolution): 100 x 50 m at 30 m is 3 x 2."""
    world = WorldMap(100, 50, [[(40, 0), (60, 0), (60, 20), (40, 20)]])
    pm = PlanningMap(world, 5.0, 30.0)
    assert (pm.nx, pm.ny) == (3, 2) and pm.resolution_m == 30.0
    w, h = 100 / 3, 25.0
    assert pm.cell_x.tolist() == pytest.approx([w / 2, 1.5 * w, 2.5 * w] * 2)
    assert pm.cell_y.tolist() == pytest.approx([12.5] * 3 + [37.5] * 3)
    assert pm.cell_area_m2 == pytest.approx(w * h)
    assert pm.cell_in_obstacle.tolist() == [False, True, False, False, False, False]
    assert pm.cell_hull.tolist() == [-1, 0, -1, -1, -1, -1]
    tiny = PlanningMap(WorldMap(10, 4, []), 5.0, 30.0)
    assert (tiny.nx, tiny.ny) == (1, 1) and tiny.cell_x.tolist() == [5.0]
    assert tiny.cell_y.tolist() == [2.0] and tiny.cell_area_m2 == 40.0
    assert tiny.world is not None and tiny.cell_vertex_visible.shape == (1, 0)


@pytest.mark.parametrize(
    "view", [(20.0, 60.0), (90.0, 60.0), (50.0, 150.0), (50.0, 5.0), (90.0, 130.0), (10.0, 5.0),
             (80.0, 2.0), (20.0, 130.0)]
)  # fmt: skip
def test_shadow_mask_against_shapely_from_all_sides(view):
    """From each side and corner (the hull due west of the view crosses the ±180° cut): hidden
    exactly where the segment to the point enters the hull's interior (points outside it)."""
    pm = _walls_map()
    hull = pm.hulls[0]
    gx, gy = np.meshgrid(np.arange(1.0, 200.0, 6.0), np.arange(2.0, 200.0, 6.0))
    xs, ys = gx.ravel(), gy.ravel()
    out = ~shapely.contains_xy(hull.polygon, xs, ys) & ~shapely.touches(
        hull.polygon, shapely.points(xs, ys)
    )
    xs, ys = xs[out], ys[out]
    hidden = shadow_mask(np.array(view), hull, xs, ys)
    expect = np.array([not _clear(view, p, [hull.polygon]) for p in zip(xs, ys, strict=True)])
    assert np.array_equal(hidden, expect)
    assert hidden.sum() > 20


def test_shadow_mask_a_hair_inside_the_tangent_ray():
    """(40.01, 0) is 0.45 m² (cross product) inside the ray (20, 60) -> (35, 15): hidden (the
    segment passes x = 35 at y = 15.02, inside the hull)."""
    pm = _walls_map()
    hidden = shadow_mask(np.array([20.0, 60.0]), pm.hulls[0], np.array([40.01, 39.99]),
                         np.array([0.0, 0.0]))  # fmt: skip
    assert hidden.tolist() == [True, False]


def test_inflated_hull_of_a_round_obstacle_is_simplified_within_the_tolerance():
    """A 32-gon of radius 20 grown by 6 m (d_min 5 + tol 1): its edges bulge by only
    26 (1 - cos(π/32)) = 0.13 m < tol, so simplification keeps far fewer than 32 vertices, and
    the hull still contains the d_min neighbourhood; without a tolerance all 32 remain."""
    a = np.arange(32) * 2 * math.pi / 32
    poly = list(zip(100 + 20 * np.cos(a), 100 + 20 * np.sin(a), strict=True))
    pm = PlanningMap(WorldMap(200, 200, [poly]), 5.0, 20.0)
    hull = pm.hulls[0]
    assert len(hull.vertices_m) < 20
    assert hull.polygon.contains(shapely.Polygon(poly).buffer(5.0))
    exact = PlanningMap(WorldMap(200, 200, [poly]), 5.0, 20.0, hull_tolerance_m=0.0)
    assert len(exact.hulls[0].vertices_m) == 32
    assert pm.segments_clear(np.zeros((1, 2)), np.ones((1, 2))).dtype == bool
    free = PlanningMap(WorldMap(100, 50, []), 5.0, 10.0)
    assert free.segments_clear(np.zeros((2, 2)), np.ones((2, 2))).dtype == bool


NEAR = [(62, 50), (80, 50), (80, 70), (62, 70)]


def test_in_own_core_only_the_open_core_of_the_hull_the_point_lies_in():
    """Cores are the obstacles' convex outlines (open: the edge is not inside). Hulls (tol 0):
    0 = [35, 65] x [15, 105], 1 = [57, 85] x [45, 75]; the overlap goes to hull 0, so (63, 60),
    inside obstacle 1 but in hull 0, is not in *its own* core."""
    pm = PlanningMap(WorldMap(200, 200, [WALL, NEAR]), 5.0, 10.0, hull_tolerance_m=0.0)
    assert [c.vertices_m.tolist() for c in pm.cores] == [
        [[40, 20], [60, 20], [60, 100], [40, 100]], [[62, 50], [80, 50], [80, 70], [62, 70]]
    ]  # fmt: skip
    xs = np.array([50.0, 63.0, 60.0, 40.0, 37.0, 70.0, 70.0, 150.0, 40.0 + 5e-6])
    ys = np.array([60.0, 60.0, 60.0, 60.0, 60.0, 60.0, 47.0, 150.0, 60.0])
    ph = pm.hull_index(xs, ys)
    assert ph.tolist() == [0, 0, 0, 0, 0, 1, 1, -1, 0]
    # in wall 1; in obstacle 2 (hull 0); on wall 1's east / west edge; band; in obstacle 2;
    # band of hull 1; free; a hair inside wall 1's west edge.
    assert pm.in_own_core(xs, ys, ph).tolist() == [
        True, False, False, False, False, True, False, False, True
    ]  # fmt: skip
    assert pm.in_own_core(xs[:0], ys[:0], ph[:0]).tolist() == []
    # Band points (outside their own core) are hidden by the core only: from (20, 60) the
    # edge point (60, 60) lies behind wall 1, the edge point (40, 60) on its near side.
    seen = pm.visible_from(np.array([20.0, 60.0]), xs, ys, ph)
    assert seen.tolist() == [True, False, False, True, True, False, False, False, True]
    assert pm.cell_in_core.tolist() == pm.in_own_core(pm.cell_x, pm.cell_y, pm.cell_hull).tolist()
    # Cell centres in the cores: x in {45, 55}, y in {25, ..., 95} (2 x 8) in wall 1, and
    # x in {65, 75}, y in {55, 65} in obstacle 2 (x = 65 is on hull 0's edge: hull 1's cells).
    assert pm.cell_in_core.sum() == 16 + 4


def test_vertex_own_cone_a_hair_inside_its_edges():
    """From the corner (35, 15) of hull 0 = [35, 65] x [15, 105] (cone between east and north):
    (80, 15.01) and (35.01, 120) are a hair inside the cone (cross products 30 * 0.01 = 0.3 and
    0.01 * 90 = 0.9): the segments run just inside the hull, hidden; their mirror images just
    outside the edges are seen (the segment runs along the edge's outside)."""
    pm = _walls_map(tol=0.0)
    i = pm.vertices_m.tolist().index([35.0, 15.0])
    xs = np.array([80.0, 80.0, 35.01, 34.99])
    ys = np.array([15.01, 14.99, 120.0, 120.0])
    seen = pm.vertex_visibility(xs, ys, pm.hull_index(xs, ys))[i]
    assert seen.tolist() == [False, True, False, True]
    assert seen.tolist() == [_clear((35.0, 15.0), p, [pm.hulls[0].interior]) for p in zip(xs, ys)]
