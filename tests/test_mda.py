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
    mda_each_to_point,
    mda_partition,
    mda_to_grid,
    mda_to_points,
    nearest_uav_by_mda,
    route_polyline,
)
from planner.partition.planning_map import PlanningMap
from uavtrack.config_io import load_scenario

ROOT = Path(__file__).resolve().parents[1]

SQUARE = [[(80, 80), (120, 80), (120, 120), (80, 120)]]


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
