"""The map (planner/world/geometry.py): distances, containment and line of sight, by hand.

Line of sight is Sect. 2.2's "behind the obstacle, there is no sensing"; obstacle distances feed
eq. (5) and the collision constraint of Sect. 2.4.
"""

import math

import numpy as np
import pytest
import shapely

from planner.config import scenario_from_mapping
from planner.sim.metrics import unreachable_steps
from planner.world.geometry import WorldMap

BOX = [(40, 40), (60, 40), (60, 60), (40, 60)]  # 20 m x 20 m, centre (50, 50)
TRIANGLE = [(100, 10), (130, 10), (100, 40)]  # right angle at (100, 10), centroid (110, 20)


def _world():
    return WorldMap(200, 80, [BOX, TRIANGLE])


def test_sizes_and_centroids():
    w = _world()
    assert (w.width_m, w.height_m) == (200.0, 80.0)
    assert isinstance(w.width_m, float) and isinstance(w.height_m, float)
    assert len(w.polygons) == 2
    assert w.centroids_m == pytest.approx(np.array([[50.0, 50.0], [110.0, 20.0]]), abs=1e-12)
    assert WorldMap(10, 10, []).centroids_m.shape == (0, 2)


def test_obstacle_distance_to_the_nearest_surface():
    w = _world()
    pts = np.array(
        [
            [30.0, 50.0],  # 10 m left of the box
            [50.0, 50.0],  # inside the box
            [63.0, 64.0],  # off the box corner (60, 60): 5 m
            [90.0, 10.0],  # 10 m left of the triangle's corner (100, 10)
            [60.0, 40.0],  # on the box corner
        ]
    )
    assert w.obstacle_distance_m(pts) == pytest.approx([10.0, 0.0, 5.0, 10.0, 0.0], abs=1e-12)
    # Distances to each, in obstacle order: (130, 30) is hypot(70, 10) from the box's corner
    # (60, 40) and |130 + 30 - 140| / sqrt(2) from the triangle's hypotenuse x + y = 140.
    each = w.distances_to_each_obstacle_m(np.array([[130.0, 30.0], [50.0, 65.0]]))
    assert each.shape == (2, 2)
    assert each[0] == pytest.approx([math.hypot(70, 10), 20 / math.sqrt(2)], abs=1e-12)
    assert each[1] == pytest.approx([5.0, math.hypot(50, 25)], abs=1e-12)


def test_no_obstacles():
    w = WorldMap(100, 50, [])
    pts = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    assert w.obstacle_distance_m(pts).tolist() == [math.inf] * 3
    assert w.distances_to_each_obstacle_m(pts).shape == (3, 0)
    assert w.inside_obstacle(pts).tolist() == [False] * 3
    assert w.inside_obstacle(pts).dtype == np.bool_  # usable as a mask (~)
    assert w.line_of_sight(pts, pts[::-1]).tolist() == [True] * 3
    assert w.polygons == ()


def test_inside_obstacle_includes_the_boundary():
    w = _world()
    pts = np.array(
        [[50.0, 50.0], [40.0, 45.0], [39.99, 45.0], [110.0, 20.0], [120.0, 20.01], [120.0, 19.99]]
    )
    # (120, 20) is on the hypotenuse x + y = 140: just above is outside, just below inside.
    assert w.inside_obstacle(pts).tolist() == [True, True, False, True, False, True]


def test_inside_arena_edges_count_as_inside():
    w = WorldMap(200, 80, [])
    pts = np.array(
        [
            [0.0, 0.0],
            [200.0, 80.0],
            [-0.001, 40.0],
            [200.001, 40.0],
            [100.0, -0.001],
            [100.0, 80.001],
            [100.0, 40.0],
            [-1.0, -1.0],
            [201.0, 81.0],
        ]
    )
    expected = [True, True, False, False, False, False, True, False, False]
    assert w.inside_arena(pts).tolist() == expected
    # Width and height are not swapped: (150, 70) is inside 200 x 80, (70, 150) is not.
    assert w.inside_arena(np.array([[150.0, 70.0], [70.0, 150.0]])).tolist() == [True, False]


def test_line_of_sight_blocked_by_interior_and_by_a_touch():
    w = _world()
    a = np.array([[30.0, 50.0], [30.0, 60.0], [30.0, 60.001], [30.0, 70.0], [0.0, 0.0]])
    b = np.array([[70.0, 50.0], [70.0, 60.0], [70.0, 60.001], [120.0, 30.0], [10.0, 70.0]])
    # Through the box; along its top edge y = 60 (touching the boundary blocks); a hair above
    # it (clear); (30, 70) -> (120, 30) has y = 56.7 at x = 60, inside the box (blocked);
    # (0, 0) -> (10, 70) is far from both obstacles (clear).
    assert w.line_of_sight(a, b).tolist() == [False, False, True, False, True]


def test_line_of_sight_to_a_point_behind_the_triangle():
    w = _world()
    # (90, 25) -> (125, 25) crosses the triangle (inside for 100 <= x <= 115 at y = 25).
    # (90, 45) -> (125, 45) passes above it (the triangle's top is y = 40 at x = 100).
    a = np.array([[90.0, 25.0], [90.0, 45.0]])
    b = np.array([[125.0, 25.0], [125.0, 45.0]])
    assert w.line_of_sight(a, b).tolist() == [False, True]
    assert w.line_of_sight(b, a).tolist() == [False, True]  # symmetric


def test_line_of_sight_and_inside_are_the_polygons_own_answers_box_filter_or_not():
    # Only segments and points in an obstacle's bounding box are asked of the polygons; the
    # answers must be shapely's own for every one. Random segments and points over the map,
    # with segments that touch a box's edge or corner from outside, end on it, or are points.
    w = _world()
    rng = np.random.default_rng(11)
    a = rng.uniform(-10.0, 160.0, (4000, 2))
    b = a + rng.normal(0.0, 25.0, (4000, 2))
    x0, y0 = 40.0, 40.0  # the box's lower left corner
    # Along the top edge y = 60; through the corner (60, 60); a point on the corner (40, 40);
    # onto the corner (60, 40); a point outside every box.
    a = np.concatenate([a, [[35.0, 60.0], [55.0, 65.0], [40.0, 40.0], [63.0, 37.0], [31.0, 31.0]]])
    b = np.concatenate([b, [[45.0, 60.0], [65.0, 55.0], [40.0, 40.0], [60.0, 40.0], [31.0, 31.0]]])
    segs = shapely.linestrings(np.stack([a, b], axis=1))
    union = shapely.union_all(w.polygons)
    want = ~shapely.intersects(union, segs)
    assert np.array_equal(w.line_of_sight(a, b), want)
    assert 0 < want.sum() < len(a)
    # The edge cases by hand: touching the top edge, touching a corner, a point on a corner,
    # the line onto a corner: all blocked; a point outside every box: clear.
    assert w.line_of_sight(a[-5:], b[-5:]).tolist() == [False, False, False, False, True]
    inside = w.inside_obstacle(a)
    assert np.array_equal(inside, shapely.intersects(union, shapely.points(a)))
    assert 0 < inside.sum() < len(a)
    assert w.inside_obstacle(np.array([[x0, y0], [x0 - 1e-9, y0]])).tolist() == [True, False]


def test_the_bounding_box_filter_keeps_what_may_meet_an_obstacle_and_drops_the_rest():
    # The box's bounding box is itself (40..60)^2, the triangle's (100..130) x (10..40).
    # Kept: boxes overlapping, touching an edge, touching a corner, containing one. Dropped:
    # boxes beside one on x only (their y ranges overlap), beside one on y only, or between.
    w = _world()
    lo = np.array([[45.0, 45.0], [60.0, 50.0], [30.0, 30.0], [0.0, 0.0], [61.0, 45.0],
                   [45.0, 61.0], [70.0, 0.0], [61.0, 61.0], [35.0, 0.0]])  # fmt: skip
    hi = np.array([[50.0, 50.0], [70.0, 55.0], [40.0, 40.0], [200.0, 80.0], [99.0, 55.0],
                   [55.0, 70.0], [90.0, 80.0], [99.0, 80.0], [65.0, 9.0]])  # fmt: skip
    assert w._box_overlaps(lo, hi).tolist() == [0, 1, 2, 3]
    assert w._near_boxes(np.array([[65.0, 50.0], [66.0, 50.0], [50.0, 65.0]]), 5.0).tolist() == [
        0, 2
    ]


def test_one_box_is_tested_as_the_same_box_among_others():
    # One box takes the scalar path, two or more the array path: box i alone is kept exactly
    # when the array test of all of them keeps it. The hand-made boxes above (edges and
    # corners touching, beside on one axis only) and 400 random ones, some of whose sides
    # are an obstacle's box's own coordinates (40, 60, 100, 130, 10).
    w = _world()
    rng = np.random.default_rng(7)
    lo = np.array([[45.0, 45.0], [60.0, 50.0], [30.0, 30.0], [0.0, 0.0], [61.0, 45.0],
                   [45.0, 61.0], [70.0, 0.0], [61.0, 61.0], [35.0, 0.0]])  # fmt: skip
    hi = np.array([[50.0, 50.0], [70.0, 55.0], [40.0, 40.0], [200.0, 80.0], [99.0, 55.0],
                   [55.0, 70.0], [90.0, 80.0], [99.0, 80.0], [65.0, 9.0]])  # fmt: skip
    corners = rng.choice([10.0, 40.0, 60.0, 100.0, 130.0, 0.0, 70.0, 150.0], size=(200, 4))
    drawn = rng.uniform(0.0, 160.0, size=(200, 4))
    more = np.concatenate([corners, drawn])
    lo = np.concatenate([lo, np.minimum(more[:, :2], more[:, 2:])])
    hi = np.concatenate([hi, np.maximum(more[:, :2], more[:, 2:])])
    together = set(w._box_overlaps(lo, hi).tolist())
    alone = {i for i in range(len(lo)) if w._box_overlaps(lo[i : i + 1], hi[i : i + 1]).tolist()}
    assert alone == together
    assert 0 < len(together) < len(lo)
    assert w._box_overlaps(lo[3:4], hi[3:4]).tolist() == [0]  # one box: index 0, of the one
    assert w._box_overlaps(lo[4:5], hi[4:5]).tolist() == []
    assert w._box_overlaps(lo[4:5], hi[4:5]).dtype == np.intp  # indices, even when none
    assert w._box_overlaps(lo[3:4], hi[3:4]).dtype == np.intp
    # A point on an obstacle's box's edge touches it; a hair outside does not.
    edge = np.array([[60.0, 45.0]])
    assert w._box_overlaps(edge, edge).tolist() == [0]
    assert w._box_overlaps(edge + [1e-9, 0.0], edge + [1e-9, 0.0]).tolist() == []
    assert WorldMap(100.0, 100.0, [])._box_overlaps(edge, edge).tolist() == []
    # Which path a call takes: one box never reads the arrays, two never the floats.
    w._bounds = None
    assert w._box_overlaps(lo[:1], hi[:1]).tolist() == [0]
    w = _world()
    w._bound_rows = None
    assert w._box_overlaps(lo[:2], hi[:2]).tolist() == [0, 1]


def test_from_scenario_reads_arena_and_obstacles(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    w = WorldMap.from_scenario(sc)
    assert (w.width_m, w.height_m) == (300.0, 120.0)
    # The 20 m box centred on (150, 60).
    assert len(w.polygons) == 1
    assert w.polygons[0].bounds == pytest.approx((140.0, 50.0, 160.0, 70.0))
    assert w.obstacle_distance_m(np.array([[130.0, 60.0]])) == pytest.approx([10.0])


def test_obstacles_and_their_union_are_prepared_for_repeated_queries():
    """Every query runs many points against the same polygons: each obstacle and the union are
    shapely-prepared once, at construction (prepare(None) or a skipped union would not be)."""
    w = _world()
    assert all(shapely.is_prepared(p) for p in w.polygons)
    assert shapely.is_prepared(w._union)
    assert w._union.equals(shapely.union_all([shapely.Polygon(BOX), shapely.Polygon(TRIANGLE)]))
    assert WorldMap(10, 10, [])._union is None


# ---------------------------------------------------------------- the visible part of a disc

WALL = [(55.0, 0.0), (60.0, 0.0), (60.0, 100.0), (55.0, 100.0)]  # a wall across the whole arena
POST = [(55.0, 45.0), (60.0, 45.0), (60.0, 55.0), (55.0, 55.0)]  # 10 m of it only


def _distance(world, point, radius, frm):
    return world.visible_region(np.array(point), radius).distance(shapely.Point(frm))


def test_visible_region_behind_a_wall_across_the_disc():
    # Target at (50, 50), r = 10, the wall from x = 55: all of the disc east of x = 55 is
    # behind it, so from (80, 50) the nearest place that sees the target is (55, 50), 25 m.
    w = WorldMap(100.0, 100.0, [WALL])
    assert _distance(w, (50, 50), 10.0, (80, 50)) == pytest.approx(25.0, abs=1e-9)
    # From the west nothing is in the way: 30 - 10 = 20 m as without the wall (up to the
    # polygon round the circle, r / cos(pi / 64) = 10.012 m).
    assert _distance(w, (50, 50), 10.0, (20, 50)) == pytest.approx(20.0, abs=0.013)
    assert _distance(w, (50, 50), 10.0, (20, 50)) <= 20.0
    # Standing in the part that sees it: 0.
    assert _distance(w, (50, 50), 10.0, (45, 52)) == 0.0


def test_visible_region_round_a_post():
    # The post's near face x = 55, y 45..55 hides the wedge within 45 degrees of east beyond
    # it. From (80, 50) the nearest place is where the wedge's edge meets the circle, at 45
    # degrees: |(30, 0) - 10 (cos 45, sin 45)| = sqrt(1000 - 600 cos 45) = 23.995 m. The
    # polygon round the circle has a vertex there, 10.012 m out: 23.988 m.
    w = WorldMap(100.0, 100.0, [POST])
    d = _distance(w, (50, 50), 10.0, (80, 50))
    exact = math.sqrt(1000.0 - 600.0 * math.cos(math.pi / 4))
    assert d <= exact and d == pytest.approx(exact, abs=0.01)
    # The post casts no shadow westward, and a disc that does not reach it is the plain disc.
    assert _distance(w, (50, 50), 10.0, (20, 50)) == pytest.approx(20.0, abs=0.013)
    assert _distance(w, (40, 50), 10.0, (80, 50)) == pytest.approx(30.0, abs=0.013)


def test_visible_region_without_obstacles_holds_the_whole_circle():
    # From every direction the distance to the region is at most the distance to the circle,
    # 50 - r, and less by no more than the polygon round it (r / cos(pi / 64) - r = 0.012 m):
    # no point of the true disc is left out between the polygon's corners.
    w = WorldMap(200.0, 200.0, [[(180.0, 180.0), (190.0, 180.0), (190.0, 190.0)]])  # far off
    region = w.visible_region(np.array([100.0, 100.0]), 10.0)
    for deg in np.arange(0.0, 360.0, 0.7):
        frm = 100.0 + 50.0 * np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
        assert 40.0 - 0.013 <= region.distance(shapely.Point(frm)) <= 40.0


def test_visible_region_with_an_edge_in_line_with_the_point():
    # The block's lower edge (y = 50) lies on the line through the target at (50, 50): it
    # hides no area itself. The block hides what is north-east of the target beyond x = 55.
    w = WorldMap(100.0, 100.0, [[(55.0, 50.0), (60.0, 50.0), (60.0, 100.0), (55.0, 100.0)]])
    region = w.visible_region(np.array([50.0, 50.0]), 10.0)
    assert region.is_valid
    axis = np.linspace(40.0, 60.0, 81)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    grid = grid[np.linalg.norm(grid - 50.0, axis=1) <= 10.0]
    sees = w.line_of_sight(grid, np.tile([50.0, 50.0], (len(grid), 1)))
    assert 0 < sees.sum() < len(grid)
    assert (shapely.distance(region, shapely.points(grid[sees])) == 0.0).all()
    assert (~shapely.contains_xy(region, grid[~sees, 0], grid[~sees, 1])).all()
    # South of the line nothing is hidden: from (50, 20) the disc is 20 m away.
    assert _distance(w, (50, 50), 10.0, (50, 20)) == pytest.approx(20.0, abs=0.013)


def test_visible_region_of_a_point_a_hair_off_an_edge():
    # 1e-15 m below the square's lower edge: the edge's shadow spans almost a half-plane, and
    # an angle computed the plain way rounds to the wrong side and hides the target's own side
    # too. The UAV at (5, -15) sees the target and is inside the disc (r = 20): distance 0.
    w = WorldMap(100.0, 100.0, [[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]])
    p = np.array([5.0, -1e-15])
    assert not w.inside_obstacle(p[None])[0]
    assert w.line_of_sight(np.array([[5.0, -15.0]]), p[None])[0]
    assert _distance(w, p, 20.0, (5.0, -15.0)) == 0.0
    assert unreachable_steps(
        np.array([[5.0, -15.0]]), np.array([1.0]), np.array([20.0]), np.array([0.5, 1.5]),
        np.tile(p, (2, 1, 1)), w,
    ).tolist() == [0]  # fmt: skip
    # 0.01 m below it (no rounding in the way): the same, and the square's shadow is kept.
    q = np.array([5.0, -0.01])
    assert _distance(w, q, 20.0, (5.0, -15.0)) == 0.0
    assert _distance(w, q, 20.0, (5.0, 15.0)) > 5.0


def test_visible_region_of_a_point_on_an_obstacle_is_the_whole_disc():
    # No segment from a point on an obstacle is clear; the whole disc is returned (it contains
    # the exact, empty, set, so a distance to it is never too large).
    w = WorldMap(100.0, 100.0, [WALL])
    region = w.visible_region(np.array([55.0, 50.0]), 10.0)
    assert region.area == pytest.approx(math.pi * 100.0, rel=0.01)
    assert WorldMap(100.0, 100.0, []).visible_region(np.array([5.0, 5.0]), 3.0).area == (
        pytest.approx(math.pi * 9.0, rel=0.01)
    )


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_visible_region_agrees_with_line_of_sight_on_a_grid(seed):
    # An independent computation: a grid over the disc, each point tested with line_of_sight.
    # Every point that sees the target is in the region; every one that does not is outside it
    # (or on its edge); and the distance from an outside point to the region is at most its
    # distance to the nearest seeing grid point, and less by no more than a grid diagonal (the
    # region's edge lies within one of a seeing grid point) and the circle's polygon (0.03 m).
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(3):
        c = rng.uniform(25.0, 75.0, 2)
        ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, 6))
        rad = rng.uniform(3.0, 12.0, 6)
        corners = [(c[0] + q * math.cos(a), c[1] + q * math.sin(a)) for a, q in zip(ang, rad)]
        obstacles.append(corners)
    w = WorldMap(100.0, 100.0, obstacles)
    while True:
        p = rng.uniform(20.0, 80.0, 2)
        if not w.inside_obstacle(p[None])[0]:
            break
    r = 25.0
    axis = np.linspace(-r, r, 101)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    grid = grid[np.linalg.norm(grid, axis=1) <= r] + p
    sees = w.line_of_sight(grid, np.tile(p, (len(grid), 1)))
    assert 0 < sees.sum() < len(grid)  # the obstacles hide part of the disc
    region = w.visible_region(p, r)
    to_region = shapely.distance(region, shapely.points(grid))
    assert (to_region[sees] == 0.0).all()
    assert (~shapely.contains_xy(region, grid[~sees, 0], grid[~sees, 1])).all()
    for frm in rng.uniform(-100.0, 200.0, (10, 2)):
        nearest = np.linalg.norm(grid[sees] - frm, axis=1).min()
        d = region.distance(shapely.Point(frm))
        assert nearest - math.sqrt(2) * (axis[1] - axis[0]) - 0.03 <= d <= nearest


def test_within_obstacle_distance_is_the_distance_test_point_by_point():
    # A 10 m square at (100..110, 100..110): points inside (distance 0), exactly 5 m off an edge
    # (5 < 5 is False), just inside 5 m, far away, and random ones, against the distance itself.
    # A flat bar (20..120, 200..210) and a tall one (200..210, 20..120): a box's x extent is
    # not its y extent. 95 + 2e-9 is 2 nm inside the 5 m: a filter even that much too tight
    # would lose it.
    w = WorldMap(250.0, 400.0, [[(100, 100), (110, 100), (110, 110), (100, 110)],
                                [(200, 300), (220, 300), (210, 320)],
                                [(20, 200), (120, 200), (120, 210), (20, 210)],
                                [(200, 20), (210, 20), (210, 120), (200, 120)]])  # fmt: skip
    rng = np.random.default_rng(3)
    pts = np.concatenate([
        [[105.0, 105.0], [95.0, 105.0], [95.000001, 105.0], [94.999999, 105.0], [10.0, 10.0],
         [95.000000002, 105.0], [115.0 - 2e-9, 105.0], [105.0, 95.000000002],
         [105.0, 115.0 - 2e-9], [60.0, 213.0], [213.0, 60.0]],
        rng.uniform([0, 0], [250, 340], (6000, 2)),
    ])  # fmt: skip
    got = w.within_obstacle_distance(pts, 5.0)
    assert got[:11].tolist() == [True, False, True, False, False] + [True] * 6
    assert np.array_equal(got, w.obstacle_distance_m(pts) < 5.0)
    assert 0 < got.sum() < len(pts)
    # One point alone, near and far.
    assert w.within_obstacle_distance(np.array([[60.0, 213.0]]), 5.0).tolist() == [True]
    assert w.within_obstacle_distance(np.array([[60.0, 216.0]]), 5.0).tolist() == [False]


def test_obstacle_distance_below_a_limit_is_the_distance_where_it_may_be_below():
    # The 10 m square (100..110)^2 and a limit of 5 m: 3 m off an edge is 3; 30 m off is inf;
    # (114, 114) is 4 m from the box along each axis, so it is measured (5.657 m, its corner
    # distance, more than the limit: measured, not inf); a point 5 m + 2 nm off an edge is
    # still measured (the same hair as ``within_obstacle_distance``), one 5.001 m off is not.
    w = WorldMap(250.0, 400.0, [[(100, 100), (110, 100), (110, 110), (100, 110)]])
    pts = np.array([[113.0, 105.0], [140.0, 105.0], [114.0, 114.0], [105.0, 105.0],
                    [115.0 + 2e-9, 105.0], [115.001, 105.0]])  # fmt: skip
    got = w.obstacle_distance_below_m(pts, 5.0)
    assert got[0] == pytest.approx(3.0, abs=1e-12)
    assert got[1] == math.inf and got[5] == math.inf
    assert got[2] == pytest.approx(4.0 * math.sqrt(2.0), abs=1e-12)
    assert got[3] == 0.0
    assert got[4] == pytest.approx(5.0, abs=1e-8)
    # Where it is finite it is the distance itself; where inf the distance is above the limit.
    rng = np.random.default_rng(4)
    many = rng.uniform(0.0, 250.0, (3000, 2))
    d, full = w.obstacle_distance_below_m(many, 5.0), w.obstacle_distance_m(many)
    fin = np.isfinite(d)
    assert np.array_equal(d[fin], full[fin]) and np.all(full[~fin] > 5.0)
    assert 0 < fin.sum() < len(many)
    assert np.array_equal(np.minimum(d, 5.0), np.minimum(full, 5.0))
    # No obstacle: inf, as the distance itself is.
    assert WorldMap(9.0, 9.0, []).obstacle_distance_below_m(pts[:2], 5.0).tolist() == [
        math.inf, math.inf
    ]


def test_within_obstacle_distance_without_obstacles_or_points():
    empty = WorldMap(100.0, 100.0, [])
    assert empty.within_obstacle_distance(np.array([[1.0, 1.0]]), 5.0).tolist() == [False]
    w = WorldMap(100.0, 100.0, [[(10, 10), (20, 10), (20, 20)]])
    assert w.within_obstacle_distance(np.zeros((0, 2)), 5.0).shape == (0,)
