"""The planner's static map (Sect. 2.4): shadows, visibility tolerances, hull regions and the
graph's arrays, checked against shapely and hand-computed values the other tests leave open."""

import numpy as np
import pytest
import shapely

from planner.partition.planning_map import PlanningMap, shadow_mask
from planner.world.geometry import WorldMap

#: A triangle far off the diagonal (its hull's centre (149.8, 37.8): x and y differ by 112 m).
TRIANGLE = [(130, 20), (175, 35), (145, 60)]
#: A slab whose hull (d_min 5, tol 0) is [0, 32] x [0, 128]: corners on the arena's own corner,
#: edges of power-of-two length, so cross products with the edges are exact in floating point.
CORNER_SLAB = [(5, 5), (27, 5), (27, 123), (5, 123)]
#: The grazing tolerance (m²) on cross products in shadow_mask and the vertex cones.
EPS_M2 = 1e-9


def _enters_interior(view, xs, ys, polygon):
    """Independent: the segment view -> (x, y) meets the polygon's interior (DE-9IM 'T********')."""
    segs = shapely.linestrings(
        np.stack([np.broadcast_to(np.asarray(view, float), (len(xs), 2)), np.c_[xs, ys]], axis=1)
    )
    return shapely.relate_pattern(segs, polygon, "T********")


@pytest.mark.parametrize(
    "view_m",
    [(100.0, 37.0), (100.0, 10.0), (110.0, 80.0), (150.0, 100.0), (190.0, 90.0), (195.0, 5.0),
     (150.0, 2.0), (100.0, 120.0), (60.0, 40.0), (199.0, 40.0)],
)  # fmt: skip
def test_shadow_mask_of_an_off_diagonal_triangle_against_shapely(view_m):
    """A point outside the hull is hidden exactly where the segment from the view enters the hull's
    interior (behind an obstacle there is no sensing, Sect. 2.2). The tangent vertices are found by
    angles measured from the direction to the hull's centre, so the ±180° cut lies behind the view;
    the centre (149.8, 37.8) lies far off the diagonal, and from (100, 37) it is due east. The
    triangle's chord between the tangents is slanted, so both terms of the side test count."""
    pm = PlanningMap(WorldMap(200, 200, [TRIANGLE]), 5.0, 10.0, hull_tolerance_m=0.0)
    hull = pm.hulls[0]
    gx, gy = np.meshgrid(np.arange(0.5, 200.0, 4.0), np.arange(1.5, 200.0, 4.0))
    xs, ys = gx.ravel(), gy.ravel()
    out = ~shapely.intersects_xy(hull.polygon, xs, ys)
    xs, ys = xs[out], ys[out]
    hidden = shadow_mask(np.array(view_m), hull, xs, ys)
    expect = _enters_interior(view_m, xs, ys, hull.polygon)
    assert np.array_equal(hidden, expect)
    assert expect.sum() > 10 and (~expect).sum() > 10


def test_shadow_wedge_edges_are_strict_at_the_grazing_tolerance():
    """The wedge test of shadow_mask is strict: a point whose cross product with a tangent ray is
    exactly the tolerance 1e-9 m² counts as on the ray (grazing: not hidden); twice that is hidden.
    Hull [0, 32] x [0, 128]. From (-1, 0) the clockwise tangent is (0, 0) (ray y = 0), so the cross
    product of (100, y) is 1 * y; from (0, -1) the counter-clockwise tangent is (0, 0) (ray x = 0),
    the cross product of (x, 100) is x * 1."""
    pm = PlanningMap(WorldMap(200, 200, [CORNER_SLAB]), 5.0, 10.0, hull_tolerance_m=0.0)
    hull = pm.hulls[0]
    assert hull.vertices_m.tolist() == [[0, 0], [32, 0], [32, 128], [0, 128]]
    ys = np.array([EPS_M2, 2 * EPS_M2, 0.0, -EPS_M2, 1.0])
    hidden = shadow_mask(np.array([-1.0, 0.0]), hull, np.full(5, 100.0), ys)
    assert hidden.tolist() == [False, True, False, False, True]
    xs = np.array([EPS_M2, 2 * EPS_M2, 0.0, -EPS_M2, 1.0])
    hidden = shadow_mask(np.array([0.0, -1.0]), hull, xs, np.full(5, 100.0))
    assert hidden.tolist() == [False, True, False, False, True]


def test_vertex_own_cone_is_strict_at_the_grazing_tolerance():
    """The corner (0, 0) of hull [0, 32] x [0, 128]: its interior cone lies between the next edge
    (32, 0) and the previous edge (0, 128). Cross products 32 * y with the bottom edge and 128 * x
    with the left edge equal to the tolerance 1e-9 m² are on the edge (seen); twice that is
    inside the cone (hidden)."""
    pm = PlanningMap(WorldMap(200, 200, [CORNER_SLAB]), 5.0, 10.0, hull_tolerance_m=0.0)
    i = pm.vertices_m.tolist().index([0.0, 0.0])
    xs = np.array([50.0, 50.0, 50.0, EPS_M2 / 128, 2 * EPS_M2 / 128, 0.0, 50.0])
    ys = np.array([EPS_M2 / 32, 2 * EPS_M2 / 32, 0.0, 150.0, 150.0, 150.0, 150.0])
    assert (32 * ys[0], 128 * xs[3]) == (EPS_M2, EPS_M2)  # exact in floating point
    ph = pm.hull_index(xs, ys)
    assert ph.tolist() == [-1] * 7
    seen = pm.vertex_visibility(xs, ys, ph)[i]
    assert seen.tolist() == [True, False, True, True, False, True, False]


def test_vertex_visibility_is_a_boolean_mask_and_notch_points_ignore_their_hull():
    """vertex_visibility gives a (K, Q) boolean mask. A point in the notch of an L-shaped obstacle
    (inside its convex outline, outside the obstacle) ignores that hull (module docstring), so with
    no other obstacle every hull vertex sees it, also those for which the core hides it."""
    world = WorldMap(100, 100, [[(20, 20), (60, 20), (60, 25), (25, 25), (25, 60), (20, 60)]])
    pm = PlanningMap(world, 5.0, 10.0, hull_tolerance_m=0.0)
    xs, ys = np.array([30.0, 45.0, 28.0]), np.array([30.0, 28.0, 50.0])
    ph = pm.hull_index(xs, ys)
    assert ph.tolist() == [0, 0, 0]
    assert pm.in_own_core(xs, ys, ph).tolist() == [True, True, True]
    assert not pm.world.inside_obstacle(np.c_[xs, ys]).any()
    vis = pm.vertex_visibility(xs, ys, ph)
    assert vis.dtype == np.bool_ and vis.shape == (len(pm.vertices_m), 3)
    assert vis.all()
    assert pm.cell_vertex_visible.dtype == np.bool_
    # The same points taken as band points (not in the core): the core hides some of them from
    # some vertices, so the all-True above is the notch rule at work.
    band = np.array(
        [pm.visible_from(v, xs, ys, ph, int(o), np.zeros(3, bool))
         for v, o in zip(pm.vertices_m, pm.vertex_hull, strict=True)]
    )  # fmt: skip
    assert not band.all()


def test_hull_region_is_the_transitive_closure_of_overlaps():
    """Hull boxes (tol 0): A = [5, 35] x [5, 35], B = [61, 91] x [5, 35], C = [33, 63] x [5, 35]
    (overlapping A and B, listed last), D = [125, 155] x [125, 155] alone. A and B do not overlap,
    so A's region reaches B only through C found after B in the scan: the union [5, 91] x [5, 35],
    area 86 * 30 = 2580 m², for A, B and C alike; D's region is D (900 m²)."""
    def box(x0, y0, x1, y1):
        return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]

    obstacles = [box(10, 10, 30, 30), box(66, 10, 86, 30), box(38, 10, 58, 30),
                 box(130, 130, 150, 150)]  # fmt: skip
    pm = PlanningMap(WorldMap(200, 200, obstacles), 5.0, 10.0, hull_tolerance_m=0.0)
    assert not shapely.intersects(pm.hulls[0].polygon, pm.hulls[1].polygon)
    whole = shapely.box(5, 5, 91, 35)
    for h in range(3):
        region = pm.hull_region(h)
        assert region.area == pytest.approx(2580.0)
        assert region.symmetric_difference(whole).area == pytest.approx(0.0, abs=1e-9)
        assert pm.hull_regions[h].area == pytest.approx(2580.0)
    assert pm.hull_region(3).area == pytest.approx(900.0)
    assert pm.hull_region(3).equals(pm.hulls[3].polygon)


def test_graph_index_arrays_are_integers_also_when_empty():
    """vertex_hull, vertex_pred and vertex_succ index vertices and hulls (the MDA code walks the
    predecessor chains with them): int64 arrays, (0,) and (0, 0) on a map without obstacles."""
    pm = PlanningMap(WorldMap(200, 200, [TRIANGLE]), 5.0, 10.0, hull_tolerance_m=0.0)
    k = len(pm.vertices_m)
    assert k == 3
    assert pm.vertex_pred.dtype == np.int64 and pm.vertex_pred.shape == (k, k)
    assert pm.vertex_succ.dtype == np.int64 and pm.vertex_hull.dtype == np.int64
    # Around a triangle every vertex sees the other two: the predecessor is the start itself.
    for u in range(k):
        for v in range(k):
            if u != v:
                assert pm.vertex_pred[u, v] == u and pm.vertex_succ[u, v] == v
    free = PlanningMap(WorldMap(100, 50, []), 5.0, 10.0)
    assert free.vertex_pred.shape == (0, 0) and free.vertex_pred.dtype == np.int64
    assert free.vertex_hull.shape == (0,) and free.vertex_hull.dtype == np.int64
    assert free.vertex_succ.dtype == np.int64 and free.vertex_inner_turn.shape == (0, 0)
