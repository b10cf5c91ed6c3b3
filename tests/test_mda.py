"""MDA distance and MDA-Voronoi partition, eq. (15)-(16)."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from planner.world.geometry import WorldMap
from planner.partition.mda import (
    SOURCE_MEMO_SIZE,
    mda_each_to_point,
    mda_partition,
    mda_to_grid,
    mda_to_points,
    nearest_uav_by_mda,
    route_polyline,
    route_polylines,
)
from planner.partition.planning_map import PlanningMap
from uavtrack.config_io import load_scenario

ROOT = Path(__file__).resolve().parents[1]

SQUARE = [[(80, 80), (120, 80), (120, 120), (80, 120)]]


def test_a_kept_source_routes_as_a_new_one_and_does_not_move_with_the_callers_array():
    """A planning map keeps the routes' start of each UAV pose it has routed from: routing again
    from the pose gives the same numbers as a fresh map, writing into the caller's position
    array afterwards moves nothing, and the memo stays within its size."""
    world = WorldMap(250, 250, SQUARE)
    pm = PlanningMap(world, 5.0, 1.0, hull_tolerance_m=0.0)
    pos = np.array([50.0, 100.0])
    pts = np.array([[150.0, 150.0], [60.0, 20.0]])
    first = mda_to_points(pm, pos, 0.0, pts)
    assert len(pm.source_memo) == 1
    pos[:] = [200.0, 200.0]  # the caller reuses its array for another UAV
    again = mda_to_points(pm, np.array([50.0, 100.0]), 0.0, pts)
    fresh = mda_to_points(PlanningMap(world, 5.0, 1.0, hull_tolerance_m=0.0),
                          np.array([50.0, 100.0]), 0.0, pts)
    assert len(pm.source_memo) == 1
    for f in (again, fresh):
        assert f.length_m.tolist() == first.length_m.tolist()
        assert f.turn_rad.tolist() == first.turn_rad.tolist()
        assert f.first_hop_m.tolist() == first.first_hop_m.tolist()
    assert first.length_m[0] == pytest.approx(math.hypot(25, 25) + math.hypot(75, 25))
    # Another heading is another source: heading west, the first turn is 135° instead of 45°.
    west = mda_to_points(pm, np.array([50.0, 100.0]), math.pi, pts)
    assert len(pm.source_memo) == 2
    assert west.turn_rad[0] == pytest.approx(first.turn_rad[0] + math.pi / 2)
    for k in range(3 * SOURCE_MEMO_SIZE):
        mda_to_points(pm, np.array([10.0 + 0.5 * k, 10.0]), 0.0, pts[:1])
        assert 1 <= len(pm.source_memo) <= SOURCE_MEMO_SIZE


def test_one_source_per_pose_for_the_partition_and_the_steering(monkeypatch):
    """A step routes from each UAV pose twice (the owners of the predicted points, eq. 16, then
    the route to the UAV's aim): the source of each pose is made once."""
    import planner.partition.mda as mda

    made = []
    real = mda._make_source
    monkeypatch.setattr(mda, "_make_source", lambda pm, p, h: made.append(1) or real(pm, p, h))
    pm = PlanningMap(WorldMap(250, 250, SQUARE), 5.0, 1.0, hull_tolerance_m=0.0)
    pos = np.array([[50.0, 100.0], [10.0, 10.0], [200.0, 60.0]])
    head = np.array([0.0, math.pi / 2, -2.0])
    nearest_uav_by_mda(pm, pos, head, np.array([[150.0, 150.0], [40.0, 50.0]]), 2 / 3, 1 / 3)
    assert len(made) == 3
    mda_each_to_point(pm, pos, head, np.array([[150.0, 150.0], [40.0, 50.0], [60.0, 110.0]]))
    assert len(made) == 3
    mda_each_to_point(pm, pos + 1.0, head, np.array([[150.0, 150.0], [40.0, 50.0], [60.0, 1.0]]))
    assert len(made) == 6  # the next step's poses


def test_fig4a_route_round_one_rectangle_by_hand():
    # Obstacle 80..120 square, d_min = 5 (exact hull 75..125). A = (50, 100) heading east (E),
    # Q = (150, 150): the route is A -> B = (75, 125) -> Q.
    pm = PlanningMap(WorldMap(250, 250, SQUARE), 5.0, 1.0, hull_tolerance_m=0.0)
    f = mda_to_points(pm, np.array([50.0, 100.0]), 0.0, np.array([[150.0, 150.0]]))
    ab = math.hypot(25, 25)
    bq = math.hypot(75, 25)
    eab = 45.0  # from east to the direction A->B
    fbq = 45.0 - math.degrees(math.atan2(25, 75))  # from A->B to B->Q: 26.565 deg
    assert f.length_m[0] == pytest.approx(ab + bq)
    assert math.degrees(f.turn_rad[0]) == pytest.approx(eab + fbq)
    assert f.mda(2 / 3, 1 / 3)[0] == pytest.approx(2 / 3 * (ab + bq) + 1 / 3 * (eab + fbq))
    route = route_polyline(pm, np.array([50.0, 100.0]), 0.0, np.array([150.0, 150.0]))
    assert route.tolist() == [[50.0, 100.0], [75.0, 125.0], [150.0, 150.0]]
    assert f.first_hop_m[0].tolist() == [75.0, 125.0]


def test_each_uav_to_its_own_point_matches_one_at_a_time():
    """The batched form (one visibility pass for all points) gives each UAV's own route exactly:
    round the square (the Fig. 4a route among them), direct, and from inside the inflated hull."""
    pm = PlanningMap(WorldMap(250, 250, SQUARE), 5.0, 1.0, hull_tolerance_m=0.0)
    pos = np.array([[50.0, 100.0], [10.0, 10.0], [123.0, 100.0], [200.0, 60.0]])
    head = np.array([0.0, math.pi / 2, math.pi, -2.0])
    pts = np.array([[150.0, 150.0], [40.0, 50.0], [60.0, 110.0], [40.0, 140.0]])
    both = mda_each_to_point(pm, pos, head, pts)
    assert both.length_m[0] == pytest.approx(math.hypot(25, 25) + math.hypot(75, 25))
    for i in range(len(pos)):
        one = mda_to_points(pm, pos[i], float(head[i]), pts[i][None])
        assert both.length_m[i] == one.length_m[0] and both.turn_rad[i] == one.turn_rad[0]
        assert both.first_hop_m[i].tolist() == one.first_hop_m[0].tolist()
        assert both.last_vertex[i] == one.last_vertex[0]
    assert both.last_vertex[1] == -1 and both.last_vertex[3] >= 0  # direct; round the square
    assert both.length_m[2] > math.hypot(63, 10)  # first out of the hull, 2 m away


def test_direct_line_of_sight_and_initial_turn():
    pm = PlanningMap(WorldMap(100, 100, []), 5.0, 10.0)
    f = mda_to_points(pm, np.array([10.0, 10.0]), math.pi / 2, np.array([[40.0, 50.0]]))
    assert f.length_m[0] == pytest.approx(50.0)
    assert math.degrees(f.turn_rad[0]) == pytest.approx(90 - math.degrees(math.atan2(40, 30)))


def test_euclidean_voronoi_when_beta_is_zero_and_no_obstacles():
    world = WorldMap(120, 70, [])  # non-square grid
    pm = PlanningMap(world, 5.0, 1.0)
    rng = np.random.default_rng(3)
    pos = rng.uniform([0, 0], [120, 70], size=(6, 2))
    head = rng.uniform(-math.pi, math.pi, 6)
    labels, _ = mda_partition(pm, pos, head, alpha_tilde=1.0, beta_tilde=0.0)
    _, expected = cKDTree(pos).query(np.stack([pm.cell_x, pm.cell_y], axis=1))
    assert (pm.nx, pm.ny) == (120, 70)
    assert np.mean(labels == expected) > 0.999  # ties on exact bisectors aside
    assert np.array_equal(labels, expected)


@pytest.mark.parametrize("config", ["scenario1.yaml", "scenario2.yaml"])
def test_each_uav_owns_its_own_position(config):
    sc = load_scenario(ROOT / "configs" / config)
    pm = PlanningMap(WorldMap.from_scenario(sc), sc.algorithm.d_min_m, 1.0)
    rng = np.random.default_rng(1)
    for _ in range(5):
        pos = np.array([u.position_m for u in sc.uavs]) + rng.normal(0, 20, (len(sc.uavs), 2))
        pos = np.clip(pos, 1, [249, 399])
        keep = pm.world.obstacle_distance_m(pos) > 0
        pos = pos[keep]
        head = rng.uniform(-math.pi, math.pi, len(pos))
        owner, _ = nearest_uav_by_mda(pm, pos, head, pos, 2 / 3, 1 / 3)
        assert owner.tolist() == list(range(len(pos)))


def _grid_geodesic(pm: PlanningMap, start_cell: int) -> np.ndarray:
    """8-connected grid shortest paths over cells outside every inflated hull."""
    free = pm.cell_hull < 0
    nx, ny = pm.nx, pm.ny
    idx = np.arange(nx * ny).reshape(ny, nx)
    rows, cols, w = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[max(0, -dy) : ny - max(0, dy), max(0, -dx) : nx - max(0, dx)]
        b = (
            idx[max(0, dy) :, max(0, dx) :][: a.shape[0], : a.shape[1]]
            if dx >= 0
            else idx[dy:, : nx + dx][: a.shape[0], : a.shape[1]]
        )
        ok = free[a] & free[b]
        rows.append(a[ok])
        cols.append(b[ok])
        w.append(np.full(ok.sum(), math.hypot(dx, dy) * pm.resolution_m))
    g = coo_matrix(
        (np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny,) * 2
    )
    return dijkstra(g, directed=False, indices=start_cell)


def test_exact_route_never_longer_than_grid_path_and_clear_of_hulls():
    sc = load_scenario(ROOT / "configs" / "scenario2.yaml")
    pm = PlanningMap(WorldMap.from_scenario(sc), 5.0, 2.0)
    start = np.array([120.0, 40.0])
    cell = int(np.argmin(np.hypot(pm.cell_x - start[0], pm.cell_y - start[1])))
    start = np.array([pm.cell_x[cell], pm.cell_y[cell]])
    grid = _grid_geodesic(pm, cell)
    exact = mda_to_grid(pm, start, 0.0)
    ok = np.isfinite(grid) & (pm.cell_hull < 0)
    assert ok.sum() > 0.8 * len(grid)
    assert np.all(exact.length_m[ok] <= grid[ok] + 1e-6)
    # ... and not shorter than a grid path can explain (8-connected paths overstate by <= 8.3 %):
    # a route cutting through an obstacle would show up here.
    assert np.all(grid[ok] <= exact.length_m[ok] * 1.0824 + 2 * pm.resolution_m)
    # Behind the obstacles the exact route is much shorter than the zig-zag grid path, and
    # every leg of it stays out of the inflated hulls.
    rng = np.random.default_rng(0)
    for c in rng.choice(np.nonzero(ok & (exact.last_vertex >= 0))[0], 40, replace=False):
        route = route_polyline(pm, start, 0.0, np.array([pm.cell_x[c], pm.cell_y[c]]))
        assert pm.segments_clear(route[:-1], route[1:]).all()
        assert np.linalg.norm(np.diff(route, axis=0), axis=1).sum() == pytest.approx(
            exact.length_m[c]
        )


def test_cells_inside_obstacles_are_unlabelled():
    sc = load_scenario(ROOT / "configs" / "scenario1.yaml")
    pm = PlanningMap(WorldMap.from_scenario(sc), 5.0, 2.0)
    pos = np.array([u.position_m for u in sc.uavs], dtype=float)
    labels, dist = mda_partition(
        pm, pos, np.radians([u.heading_deg for u in sc.uavs]), 2 / 3, 1 / 3
    )
    assert np.all(labels[pm.cell_in_obstacle] == -1)
    assert np.all(labels[~pm.cell_in_obstacle] >= 0)
    assert np.all(np.isfinite(dist[:, ~pm.cell_in_obstacle]))


# ----------------------------------------------------------------------------- exact routes

import shapely  # noqa: E402
from scipy.sparse.csgraph import shortest_path  # noqa: E402

from planner.partition.mda import MdaField  # noqa: E402

# Two walls; with d_min = 5 and no hull tolerance the inflated hulls are the boxes grown by 5:
# [35, 65] x [15, 105] and [95, 125] x [55, 185].
WALLS = [
    [(40, 20), (60, 20), (60, 100), (40, 100)],
    [(100, 60), (120, 60), (120, 180), (100, 180)],
]


def _walls_map(resolution_m=5.0):
    return PlanningMap(WorldMap(200, 200, WALLS), 5.0, resolution_m, hull_tolerance_m=0.0)


def test_route_through_three_hull_vertices_counts_every_turn_by_hand():
    """Fig. 4a generalised: A = (20, 60) heading east, Q = (140, 100); the shortest route is
    A -> (35, 15) -> (65, 15) -> (125, 55) -> Q (under wall 1, then round the corner of wall 2),
    and θ_min sums the initial turn and the turns at all three vertices (eq. 15)."""
    pm = _walls_map()
    a, q = np.array([20.0, 60.0]), np.array([140.0, 100.0])
    f = mda_to_points(pm, a, 0.0, q[None])
    legs = np.array([[15.0, -45.0], [30.0, 0.0], [60.0, 40.0], [15.0, 45.0]])
    length = math.hypot(15, 45) + 30 + math.hypot(60, 40) + math.hypot(15, 45)  # 196.979
    turn = 71.565051 + 71.565051 + 33.690068 + (71.565051 - 33.690068)  # 214.695 deg
    assert f.length_m[0] == pytest.approx(length)
    assert math.degrees(f.turn_rad[0]) == pytest.approx(turn, abs=1e-5)
    assert f.mda(2 / 3, 1 / 3)[0] == pytest.approx(2 / 3 * length + turn / 3, abs=1e-5)
    assert f.first_hop_m[0].tolist() == [35.0, 15.0]
    assert pm.vertices_m[f.last_vertex[0]].tolist() == [125.0, 55.0]
    route = route_polyline(pm, a, 0.0, q)
    assert route.tolist() == [[20, 60], [35, 15], [65, 15], [125, 55], [140, 100]]
    assert np.diff(route, axis=0).tolist() == legs.tolist()


def test_uav_inside_an_inflated_hull_first_leaves_it_by_the_nearest_boundary_point():
    """P = (37, 60) is 3 m from wall 1 (closer than d_min): the route first goes 2 m west to the
    hull's edge x = 35 (plus a 1 mm step out), turning 90° from north, and then plans as usual."""
    pm = _walls_map()
    p = np.array([37.0, 60.0])
    f = mda_to_points(pm, p, math.pi / 2, np.array([[10.0, 60.0], [140.0, 100.0]]))
    # To (10, 60): straight on west after the way out: 2 + 24.999 m, 90° in all.
    assert f.length_m[0] == pytest.approx(2.0 + 24.999, abs=1e-9)
    assert math.degrees(f.turn_rad[0]) == pytest.approx(90.0)
    assert f.last_vertex[0] == -1
    # To Q: out (2 m), down to (35, 15) (45 m), then as in the hand route above.
    out_leg = math.hypot(0.001, 45.0)
    rest = 30 + math.hypot(60, 40) + math.hypot(15, 45)
    assert f.length_m[1] == pytest.approx(2.0 + out_leg + rest)
    # 90 (north -> west) + 180 (west -> south -> east, at the edge and at (35, 15)) + 33.69 + 37.87
    assert math.degrees(f.turn_rad[1]) == pytest.approx(90 + 180 + 71.565051, abs=1e-5)
    assert f.first_hop_m.tolist() == [[34.999, 60.0], [34.999, 60.0]]  # the way out
    route = route_polyline(pm, p, math.pi / 2, np.array([140.0, 100.0]))
    assert route.tolist() == pytest.approx(
        np.array([[37, 60], [34.999, 60], [35, 15], [65, 15], [125, 55], [140, 100]])
    )
    grid = mda_to_grid(pm, p, math.pi / 2)
    assert (grid.first_hop_m == [34.999, 60.0]).all()
    assert np.all(grid.length_m[np.isfinite(grid.length_m)] >= 2.0)


def test_uav_on_a_hull_vertex_still_turns_from_its_heading():
    """A UAV exactly at the corner (65, 15), heading north, to Q = (140, 100): the route is
    (65, 15) -> (125, 55) -> Q, with the initial turn from north to the first leg."""
    pm = _walls_map()
    f = mda_to_points(pm, np.array([65.0, 15.0]), math.pi / 2, np.array([[140.0, 100.0]]))
    assert f.length_m[0] == pytest.approx(math.hypot(60, 40) + math.hypot(15, 45))
    first = 90.0 - 33.690068  # from north to (60, 40)
    assert math.degrees(f.turn_rad[0]) == pytest.approx(first + 71.565051 - 33.690068, abs=1e-5)


def _box_hull(poly, d):
    xs, ys = zip(*poly, strict=True)
    return shapely.box(min(xs) - d, min(ys) - d, max(xs) + d, max(ys) + d)


def _independent_routes(hulls, corners, start, heading, targets, obstacles=None):
    """Shortest routes by a visibility graph built here: nodes start, the hull corners and the
    targets; an edge where the open segment meets no hull's interior (DE-9IM 'T********');
    a target inside hull h (its d_min band) is reached by a last leg that may cross h's band but
    not its obstacle ``obstacles[h]``; Dijkstra by scipy's csgraph; then the length and the turns
    (from the heading) of each."""
    nodes = np.vstack([start[None], corners, targets])
    n, k = len(nodes), len(corners)

    def clear(a, b, blocking):
        seg = shapely.LineString([a, b])
        return not any(seg.relate_pattern(h, "T********") for h in blocking)

    def blocking_for(j):
        if j <= k or obstacles is None:
            return hulls
        own = [h for h, g in enumerate(hulls) if g.contains(shapely.Point(nodes[j]))]
        return [g for h, g in enumerate(hulls) if h not in own] + [obstacles[h] for h in own]

    adj = np.zeros((n, n))
    for j in range(1, n):
        blocking = blocking_for(j)
        for i in range(1 + k):  # edges leave the start and the corners only
            if i != j and clear(nodes[i], nodes[j], blocking):
                adj[i, j] = np.linalg.norm(nodes[i] - nodes[j])
    dist, pred = shortest_path(adj, directed=True, indices=0, return_predecessors=True)
    lengths, turns = [], []
    for t in range(1 + k, n):
        path = [t]
        while path[-1] != 0:
            path.append(int(pred[path[-1]]))
        pts = nodes[path[::-1]]
        dirs = np.vstack([[math.cos(heading), math.sin(heading)], np.diff(pts, axis=0)])
        ang = np.arctan2(dirs[:, 1], dirs[:, 0])
        turn = np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi).sum()
        lengths.append(dist[t])
        turns.append(turn)
    return np.array(lengths), np.array(turns)


@pytest.mark.parametrize(
    ("start", "heading"), [((20.0, 60.0), 0.0), ((180.0, 30.0), 2.5), ((80.0, 190.0), -1.2)]
)
def test_routes_match_an_independent_visibility_graph(start, heading):
    """Eq. (15) against shapely + scipy csgraph on 60 random points outside the hulls, on 40
    points within d_min of a wall (in a hull, outside the wall), and on every 5th free cell of a
    10 m grid."""
    pm = _walls_map(resolution_m=10.0)
    hulls = [_box_hull(w, 5.0) for w in WALLS]
    walls = [shapely.Polygon(w) for w in WALLS]
    corners = np.array([c for h in hulls for c in h.exterior.coords[:-1]])
    rng = np.random.default_rng(7)
    pts = rng.uniform(1, 199, (200, 2))
    pts = pts[~np.any([shapely.intersects_xy(h, pts[:, 0], pts[:, 1]) for h in hulls], axis=0)]
    pts = pts[:60]
    s = np.array(start)
    f = mda_to_points(pm, s, heading, pts)
    lengths, turns = _independent_routes(hulls, corners, s, heading, pts)
    assert f.length_m == pytest.approx(lengths, abs=1e-9)
    assert f.turn_rad == pytest.approx(turns, abs=1e-9)
    assert f.mda(0.6, 0.4) == pytest.approx(0.6 * lengths + 0.4 * np.degrees(turns), abs=1e-7)
    assert (f.last_vertex >= 0).sum() > 10  # many points need a route round the walls
    band = rng.uniform(1, 199, (4000, 2))
    in_hull = np.any([shapely.contains_xy(h, band[:, 0], band[:, 1]) for h in hulls], axis=0)
    on_wall = np.any([shapely.intersects_xy(w, band[:, 0], band[:, 1]) for w in walls], axis=0)
    band = band[in_hull & ~on_wall][:40]
    assert len(band) == 40
    f = mda_to_points(pm, s, heading, band)
    lengths, turns = _independent_routes(hulls, corners, s, heading, band, obstacles=walls)
    assert f.length_m == pytest.approx(lengths, abs=1e-9)
    assert f.turn_rad == pytest.approx(turns, abs=1e-9)
    assert 5 < (f.last_vertex >= 0).sum() < 35  # some seen directly, some round a wall
    grid = mda_to_grid(pm, s, heading)
    free = pm.cell_hull < 0
    cells = np.stack([pm.cell_x, pm.cell_y], axis=1)[free][::5]
    lg, tg = _independent_routes(hulls, corners, s, heading, cells)
    assert grid.length_m[free][::5] == pytest.approx(lg, abs=1e-9)
    assert grid.turn_rad[free][::5] == pytest.approx(tg, abs=1e-9)


def test_mda_field_weighs_degrees_eq15():
    f = MdaField(np.array([10.0, 0.0]), np.array([math.pi, math.pi / 2]), np.zeros((2, 2)),
                 np.array([-1, -1]))  # fmt: skip
    assert f.mda(2 / 3, 1 / 3).tolist() == pytest.approx([2 / 3 * 10 + 60.0, 30.0])


def test_points_inside_an_obstacle_are_unreachable_and_owned_by_no_one():
    pm = _walls_map()
    pts = np.array([[50.0, 50.0], [37.0, 50.0], [10.0, 10.0]])  # in wall 1, in its hull, free
    pos = np.array([[20.0, 60.0], [150.0, 30.0]])
    owner, fields = nearest_uav_by_mda(pm, pos, np.array([0.0, math.pi]), pts, 2 / 3, 1 / 3)
    assert owner.tolist() == [-1, 0, 0]
    assert np.isinf(fields[0].length_m[0]) and np.isinf(fields[1].turn_rad[0])
    # (37, 50) lies within d_min of wall 1 but is reachable: it ignores its own hull.
    assert fields[0].length_m[1] == pytest.approx(math.hypot(17, 10))
    assert fields[0].last_vertex[1] == -1


def test_partition_ties_go_to_the_lower_index():
    """Eq. (16): two UAVs at the same place with the same heading: UAV 0 owns every free cell."""
    pm = _walls_map(resolution_m=10.0)
    pos = np.array([[20.0, 60.0], [20.0, 60.0], [190.0, 190.0]])
    labels, dist = mda_partition(pm, pos, np.array([0.3, 0.3, 0.0]), 2 / 3, 1 / 3)
    assert 1 not in labels.tolist() and set(labels.tolist()) == {-1, 0, 2}
    assert np.array_equal(dist[0], dist[1])
    assert np.array_equal(labels == -1, pm.cell_in_obstacle)
    free = ~pm.cell_in_obstacle
    assert np.array_equal(labels[free], np.where(dist[2, free] < dist[0, free], 2, 0))


def test_uav_just_inside_a_hull_still_routes_out_first():
    """0.5 m inside hull 0's edge x = 35: the polyline starts with the 0.5 m way out."""
    pm = _walls_map()
    route = route_polyline(pm, np.array([35.5, 60.0]), 0.0, np.array([10.0, 60.0]))
    assert route == pytest.approx(np.array([[35.5, 60.0], [34.999, 60.0], [10.0, 60.0]]))
    f = mda_to_points(pm, np.array([35.5, 60.0]), 0.0, np.array([[10.0, 60.0]]))
    assert f.length_m[0] == pytest.approx(0.5 + 24.999) and f.turn_rad[0] == pytest.approx(math.pi)


def test_owners_are_indices_and_mismatched_inputs_are_refused():
    pm = _walls_map(resolution_m=20.0)
    pos, head = np.array([[20.0, 60.0], [150.0, 30.0]]), np.array([0.0, 1.0])
    owner, _ = nearest_uav_by_mda(pm, pos, head, np.array([[10.0, 10.0]]), 2 / 3, 1 / 3)
    assert owner.dtype == np.int64 and owner.tolist() == [0]
    labels, _ = mda_partition(pm, pos, head, 2 / 3, 1 / 3)
    assert labels.dtype == np.int64
    pts = np.array([[10.0, 10.0], [190.0, 10.0]])
    with pytest.raises(ValueError):
        nearest_uav_by_mda(pm, pos, head[:1], pts, 2 / 3, 1 / 3)
    with pytest.raises(ValueError):
        mda_each_to_point(pm, pos, head[:1], pts)
    with pytest.raises(ValueError):
        mda_partition(pm, pos, head[:1], 2 / 3, 1 / 3)


def test_a_point_within_d_min_of_an_obstacle_is_reached_round_another_hull():
    """(62, 50) lies in wall 1's hull (2 m from the wall): from (150, 100) it is hidden by wall 2's
    hull, and the vertex (125, 55) sees it past wall 1's hull (the point ignores its own hull):
    (150, 100) -> (125, 55) -> (62, 50), on the exact routes and on a 4 m grid alike."""
    expected = math.hypot(25, 45) + math.hypot(63, 5)  # 51.478 + 63.198
    pm = _walls_map()
    f = mda_to_points(pm, np.array([150.0, 100.0]), 0.0, np.array([[62.0, 50.0]]))
    assert f.length_m[0] == pytest.approx(expected)
    assert pm.vertices_m[f.last_vertex[0]].tolist() == [125.0, 55.0]
    pm4 = _walls_map(resolution_m=4.0)
    cell = int(np.argmin(np.hypot(pm4.cell_x - 62.0, pm4.cell_y - 50.0)))
    assert (pm4.cell_x[cell], pm4.cell_y[cell], pm4.cell_hull[cell]) == (62.0, 50.0, 0)
    grid = mda_to_grid(pm4, np.array([150.0, 100.0]), 0.0)
    assert grid.length_m[cell] == pytest.approx(expected)


def test_route_polyline_through_the_first_vertex_of_the_graph():
    """Round the corner (35, 15), vertex 0 of the graph: A -> (35, 15) -> (80, 10)."""
    pm = _walls_map()
    assert pm.vertices_m[0].tolist() == [35.0, 15.0]
    route = route_polyline(pm, np.array([20.0, 60.0]), 0.0, np.array([80.0, 10.0]))
    assert route.tolist() == [[20.0, 60.0], [35.0, 15.0], [80.0, 10.0]]


def test_a_vertex_half_a_metre_away_is_still_on_the_route():
    """From (35.5, 14.5), 0.71 m below-right of the corner (35, 15), to (20, 100) up the left
    side: the route turns at that corner."""
    pm = _walls_map()
    f = mda_to_points(pm, np.array([35.5, 14.5]), 0.0, np.array([[20.0, 100.0]]))
    assert f.length_m[0] == pytest.approx(math.hypot(0.5, 0.5) + math.hypot(15, 85))
    assert pm.vertices_m[f.last_vertex[0]].tolist() == [35.0, 15.0]


def test_a_point_walled_in_at_the_arena_corner_is_unreachable():
    """Two walls closing off the arena's corner [0, 43]^2 (their hulls overlap; the vertices
    outside the arena or inside the other hull are dropped): (20, 20) is seen by neither the UAV
    nor any vertex, so its route is infinite, with no last vertex and no owner."""
    world = WorldMap(200, 200, [[(0, 48), (50, 48), (50, 52), (0, 52)],
                                [(48, 0), (52, 0), (52, 50), (48, 50)]])  # fmt: skip
    pm = PlanningMap(world, 5.0, 10.0, hull_tolerance_m=0.0)
    assert pm.vertices_m.tolist() == [[55.0, 57.0], [57.0, 55.0]]
    pts = np.array([[20.0, 20.0], [150.0, 20.0]])
    f = mda_to_points(pm, np.array([150.0, 150.0]), 0.0, pts)
    assert np.isinf(f.length_m[0]) and np.isinf(f.turn_rad[0]) and f.last_vertex[0] == -1
    assert f.first_hop_m[0].tolist() == [20.0, 20.0]
    assert f.length_m[1] == pytest.approx(130.0)
    uav = np.array([[150.0, 150.0]])
    owner, _ = nearest_uav_by_mda(pm, uav, np.array([0.0]), pts, 2 / 3, 1 / 3)
    assert owner.tolist() == [-1, 0]


def test_first_hop_of_a_route_via_the_first_vertex():
    pm = _walls_map()
    f = mda_to_points(pm, np.array([20.0, 60.0]), 0.0, np.array([[80.0, 10.0]]))
    assert f.last_vertex[0] == 0 and f.first_hop_m[0].tolist() == [35.0, 15.0]


def _crosses_an_obstacle(pm: PlanningMap, route: np.ndarray) -> bool:
    """Some leg of the route meets an obstacle itself (not only its d_min band)."""
    return not bool(pm.world.line_of_sight(route[:-1], route[1:]).all())


def test_route_to_a_point_within_d_min_of_an_obstacle_goes_round_it():
    """Q = (63, 50) is 3 m east of wall 1 (x 40-60), within its d_min band; A = (20, 60) is west
    of it. The route goes round the wall's hull, A -> (35, 15) -> (65, 15) -> Q, never through
    the wall (it used to be the straight 43 m line through it)."""
    pm = _walls_map()
    q = np.array([63.0, 50.0])
    f = mda_to_points(pm, np.array([20.0, 60.0]), 0.0, q[None])
    assert f.length_m[0] == pytest.approx(math.hypot(15, 45) + 30 + math.hypot(2, 35))  # 112.49
    # 71.57 at the start, 71.57 at (35, 15), 90 + atan(2/35) at (65, 15).
    turn = 71.565051 * 2 + 90 + math.degrees(math.atan2(2, 35))
    assert math.degrees(f.turn_rad[0]) == pytest.approx(turn, abs=1e-5)
    route = route_polyline(pm, np.array([20.0, 60.0]), 0.0, q)
    assert route.tolist() == [[20, 60], [35, 15], [65, 15], [63, 50]]
    assert not _crosses_an_obstacle(pm, route)
    # Band points the start sees (in front of the wall, and past its corner (40, 20) below it)
    # are still reached directly.
    f = mda_to_points(pm, np.array([20.0, 60.0]), 0.0, np.array([[37.0, 60.0], [41.0, 16.0]]))
    assert f.last_vertex.tolist() == [-1, -1]
    assert f.length_m.tolist() == pytest.approx([17.0, math.hypot(21, 44)])


def test_uav_leaving_a_hull_does_not_go_back_through_the_obstacle():
    """P = (37, 60) is 3 m west of wall 1: it steps out to (34.999, 60) and must then go round the
    wall to Q = (70, 50), P -> (34.999, 60) -> (35, 15) -> (65, 15) -> Q, not straight through."""
    pm = _walls_map()
    p, q = np.array([37.0, 60.0]), np.array([70.0, 50.0])
    f = mda_to_points(pm, p, math.pi / 2, q[None])
    expected = 2.0 + math.hypot(0.001, 45) + 30 + math.hypot(5, 35)
    assert f.length_m[0] == pytest.approx(expected)
    route = route_polyline(pm, p, math.pi / 2, q)
    expect = [[37, 60], [34.999, 60], [35, 15], [65, 15], [70, 50]]
    assert route == pytest.approx(np.array(expect, dtype=float))
    assert not _crosses_an_obstacle(pm, route)
    grid = mda_to_grid(pm, p, math.pi / 2)
    east = (pm.cell_x > 60) & (pm.cell_x < 100) & (pm.cell_y > 20) & (pm.cell_y < 100)
    assert np.all(grid.last_vertex[east] >= 0)  # nothing east of the wall is seen through it


def test_vertices_walled_in_first_do_not_stop_the_routes_via_later_ones():
    """A box inside a walled-off arena corner: its hull's vertices (graph vertices 0-3) are
    unreachable from (100, 20) (infinite cost, first index -1), and the vertices after them
    still route: (100, 20) heading east -> (55, 57) -> (20, 70), length
    hypot(45, 37) + hypot(35, 13) = 95.594, turning 140.57° then 19.05°: 180 - atan(13/35)."""
    from planner.partition.mda import _source

    world = WorldMap(200, 200, [[(15, 15), (25, 15), (25, 25), (15, 25)],
                                [(0, 48), (50, 48), (50, 52), (0, 52)],
                                [(48, 0), (52, 0), (52, 50), (48, 50)]])  # fmt: skip
    pm = PlanningMap(world, 5.0, 10.0, hull_tolerance_m=0.0)
    assert pm.vertices_m.tolist() == [
        [10, 10], [30, 10], [30, 30], [10, 30], [55, 57], [57, 55]
    ]  # fmt: skip
    src = _source(pm, np.array([100.0, 20.0]), 0.0)
    assert np.isinf(src.vertex_cost_m[:4]).all() and np.isinf(src.vertex_turn_rad[:4]).all()
    assert src.vertex_first_index.tolist() == [-1, -1, -1, -1, 4, 5]
    assert src.vertex_cost_m[4:] == pytest.approx([math.hypot(45, 37), math.hypot(43, 35)])
    f = mda_to_points(pm, np.array([100.0, 20.0]), 0.0, np.array([[20.0, 70.0], [40.0, 40.0]]))
    assert f.length_m[0] == pytest.approx(math.hypot(45, 37) + math.hypot(35, 13))
    assert math.degrees(f.turn_rad[0]) == pytest.approx(180 - math.degrees(math.atan2(13, 35)))
    assert f.last_vertex.tolist() == [4, -1] and np.isinf(f.length_m[1])
    route = route_polyline(pm, np.array([100.0, 20.0]), 0.0, np.array([20.0, 70.0]))
    assert route.tolist() == [[100, 20], [55, 57], [20, 70]]


def test_a_point_in_the_notch_of_an_l_shaped_obstacle_is_reached_directly():
    """(30, 30) lies in the L's notch: inside the obstacle's convex outline, outside the
    obstacle. It ignores its hull (planning_map docstring) and is seen straight from (90, 90):
    length hypot(60, 60), turn 135° from east (eq. 15). (17, 40), in the band west of the L,
    is hidden by the L and goes round a hull vertex."""
    world = WorldMap(100, 100, [[(20, 20), (60, 20), (60, 25), (25, 25), (25, 60), (20, 60)]])
    pm = PlanningMap(world, 5.0, 10.0, hull_tolerance_m=0.0)
    f = mda_to_points(pm, np.array([90.0, 90.0]), 0.0, np.array([[30.0, 30.0], [17.0, 40.0]]))
    assert f.last_vertex[0] == -1 and f.length_m[0] == pytest.approx(math.hypot(60, 60))
    assert math.degrees(f.turn_rad[0]) == pytest.approx(135.0)
    assert f.last_vertex[1] >= 0


def test_uav_in_two_overlapping_hulls_leaves_both_at_once():
    """Wall 1 (hull x 35-65, y 15-105) and a block x 62-80, y 50-70 (hull x 57-85, y 45-75)
    overlap; P = (61, 47) lies in both. The way out is the nearest point of their union's
    outline, the inner corner (65, 45) (2·√5 m), and the map beyond stays reachable (stepping
    out of wall 1 alone into the block's hull used to leave most of the map unreachable)."""
    world = WorldMap(200, 200, [WALLS[0], [(62, 50), (80, 50), (80, 70), (62, 70)]])
    pm = PlanningMap(world, 5.0, 3.0, hull_tolerance_m=0.0)
    p = np.array([61.0, 47.0])
    f = mda_to_points(pm, p, 0.0, np.array([[30.0, 60.0], [150.0, 60.0]]))
    assert np.isfinite(f.length_m).all()
    assert f.first_hop_m[0] == pytest.approx([65.0 + 4e-3 / math.sqrt(20), 45.0 - 2e-3 / math.sqrt(20)])
    route = route_polyline(pm, p, 0.0, np.array([30.0, 60.0]))
    assert not _crosses_an_obstacle(pm, route)
    assert route[1] == pytest.approx([65.0, 45.0], abs=1e-2)
    grid = mda_to_grid(pm, p, 0.0)
    unreachable = ~np.isfinite(grid.length_m)
    # What stays unreachable: the obstacles, and the 2 m gap between them, within d_min of both
    # (inside both hulls), which a UAV keeping d_min cannot enter: 14 cells of the 3 m grid.
    in_both = np.all([shapely.contains_xy(h.polygon, pm.cell_x, pm.cell_y) for h in pm.hulls], 0)
    gap = in_both & ~pm.cell_in_obstacle
    assert np.array_equal(unreachable & ~pm.cell_in_obstacle, unreachable & gap)
    assert pm.cell_in_obstacle[~np.isfinite(grid.length_m)].sum() == pm.cell_in_obstacle.sum()
    assert (unreachable & ~pm.cell_in_obstacle).sum() == 14


def test_routes_to_many_points_are_the_routes_to_each_point():
    """One source and one visibility pass for all the points: each polyline is the one-point
    route, round the square, direct, and the straight line into the obstacle (no route)."""
    pm = PlanningMap(WorldMap(250, 250, SQUARE), 5.0, 1.0, hull_tolerance_m=0.0)
    start = np.array([50.0, 100.0])
    points = np.array([[150.0, 150.0], [60.0, 20.0], [100.0, 100.0], [150.0, 60.0]])
    got = route_polylines(pm, start, 0.0, points)
    assert len(got) == 4
    for q, route in enumerate(got):
        np.testing.assert_array_equal(route, route_polyline(pm, start, 0.0, points[q]))
    assert got[0].tolist() == [[50.0, 100.0], [75.0, 125.0], [150.0, 150.0]]
    assert got[1].tolist() == [[50.0, 100.0], [60.0, 20.0]]  # in view: direct
    assert got[2].tolist() == [[50.0, 100.0], [100.0, 100.0]]  # the square's centre: no route
    # (150, 60) is hidden by the square; from its hull's corner (75, 75) the line to it runs
    # below the hull's lower side (y falls from 75 to 60): one vertex.
    assert got[3].tolist() == [[50.0, 100.0], [75.0, 75.0], [150.0, 60.0]]
    assert route_polylines(pm, start, 0.0, np.zeros((0, 2))) == []
