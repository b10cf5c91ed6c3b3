"""The map: arena and obstacles, with vectorised distance, containment and line-of-sight queries.

Obstacles are shapely 2 polygons; queries take arrays of points of shape (K, 2) and return arrays
of shape (K,). Line of sight (Sect. 2.2: "behind the obstacle, there is no sensing") is blocked
when the segment between two points meets an obstacle's interior or boundary.

>>> from planner.world.geometry import WorldMap
>>> import numpy as np
>>> w = WorldMap(250.0, 400.0, [[(100, 100), (150, 100), (150, 150), (100, 150)]])
>>> float(w.obstacle_distance_m(np.array([[90.0, 125.0]]))[0])
10.0
>>> bool(w.line_of_sight(np.array([[90.0, 125.0]]), np.array([[160.0, 125.0]]))[0])
False
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray

if TYPE_CHECKING:
    from planner.config import Scenario

FloatArray = NDArray[np.float64]


class WorldMap:
    """Arena [0, width_m] x [0, height_m] and a set of polygonal obstacles."""

    def __init__(
        self,
        width_m: float,
        height_m: float,
        obstacle_vertices_m: Sequence[Sequence[tuple[float, float]]],
    ) -> None:
        self.width_m = float(width_m)
        self.height_m = float(height_m)
        self.polygons = tuple(shapely.Polygon(v) for v in obstacle_vertices_m)
        self._union = shapely.union_all(self.polygons) if self.polygons else None
        for poly in self.polygons:
            shapely.prepare(poly)
        if self._union is not None:
            shapely.prepare(self._union)
        self.centroids_m = np.array(
            [[p.centroid.x, p.centroid.y] for p in self.polygons], dtype=float
        ).reshape(-1, 2)
        #: Each obstacle's bounding box (xmin, ymin, xmax, ymax), (O, 4).
        self._bounds = np.array([p.bounds for p in self.polygons], dtype=float).reshape(-1, 4)
        #: The same boxes as Python floats, for the one-box test of :meth:`_box_overlaps`.
        self._bound_rows = self._bounds.tolist()

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> WorldMap:
        return cls(
            scenario.arena.width_m,
            scenario.arena.height_m,
            [o.vertices_m for o in scenario.obstacles],
        )

    # ------------------------------------------------------------------ distances

    def obstacle_distance_m(self, points_m: FloatArray) -> FloatArray:
        """Distance from each point to the nearest obstacle (0 inside one; inf with none)."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
        if self._union is None:
            return np.full(len(pts), np.inf)
        return np.asarray(shapely.distance(shapely.points(pts), self._union), dtype=float)

    def _near_boxes(self, pts: FloatArray, distance_m: float) -> NDArray[np.intp]:
        """Indices of the points within a hair more than ``distance_m`` of some obstacle's
        bounding box: no other point is that near an obstacle."""
        hair = distance_m * (1.0 + 1e-9) + 1e-9
        return self._box_overlaps(pts - hair, pts + hair)

    def within_obstacle_distance(
        self, points_m: FloatArray, distance_m: float
    ) -> NDArray[np.bool_]:
        """``obstacle_distance_m(points) < distance_m``, the same booleans, with the distance
        computed only for the points within a hair more than ``distance_m`` of some obstacle's
        bounding box (no other point can be that near; on a map with open space most are not)."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
        out = np.zeros(len(pts), dtype=bool)
        if self._union is None or len(pts) == 0:
            return out
        maybe = self._near_boxes(pts, distance_m)
        if len(maybe):
            out[maybe] = self.obstacle_distance_m(pts[maybe]) < distance_m
        return out

    def obstacle_distance_below_m(self, points_m: FloatArray, limit_m: float) -> FloatArray:
        """``obstacle_distance_m(points)`` where it may be below ``limit_m``, and inf for the
        points farther than that from every obstacle's bounding box (whose distance is then more
        than ``limit_m``): for callers to whom every distance of ``limit_m`` or more is alike."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
        out = np.full(len(pts), np.inf)
        if self._union is None or len(pts) == 0:
            return out
        maybe = self._near_boxes(pts, limit_m)
        if len(maybe):
            out[maybe] = self.obstacle_distance_m(pts[maybe])
        return out

    def distances_to_each_obstacle_m(self, points_m: FloatArray) -> FloatArray:
        """Distance matrix of shape (K, n_obstacles)."""
        pts = shapely.points(np.asarray(points_m, dtype=float).reshape(-1, 2))
        if not self.polygons:
            return np.zeros((len(pts), 0))
        return np.asarray(
            shapely.distance(pts[:, None], np.asarray(self.polygons, dtype=object)[None, :]),
            dtype=float,
        )

    def _box_overlaps(self, lo: FloatArray, hi: FloatArray) -> NDArray[np.intp]:
        """Indices of the boxes [lo, hi] (K, 2) each that meet some obstacle's bounding box
        (touching counts): no other box can meet an obstacle.

        One box (a target's step asks of one point or one segment at a time) is tested in
        Python floats, the same comparisons without the arrays' overhead."""
        if len(lo) == 1:
            x0, y0, x1, y1 = float(lo[0, 0]), float(lo[0, 1]), float(hi[0, 0]), float(hi[0, 1])
            for bx0, by0, bx1, by1 in self._bound_rows:
                if x0 <= bx1 and x1 >= bx0 and y0 <= by1 and y1 >= by0:
                    return np.zeros(1, dtype=np.intp)
            return np.zeros(0, dtype=np.intp)
        b = self._bounds
        return np.flatnonzero(
            (
                (lo[:, 0, None] <= b[:, 2])
                & (hi[:, 0, None] >= b[:, 0])
                & (lo[:, 1, None] <= b[:, 3])
                & (hi[:, 1, None] >= b[:, 1])
            ).any(axis=1)
        )

    def inside_obstacle(self, points_m: FloatArray) -> NDArray[np.bool_]:
        """True for the points in (or on) an obstacle; only the points in some obstacle's
        bounding box are asked of the polygons."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
        out = np.zeros(len(pts), dtype=bool)
        if self._union is None:
            return out
        maybe = self._box_overlaps(pts, pts)
        if len(maybe):
            out[maybe] = shapely.intersects(self._union, shapely.points(pts[maybe]))
        return out

    def inside_arena(self, points_m: FloatArray) -> NDArray[np.bool_]:
        pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
        return (
            (pts[:, 0] >= 0)
            & (pts[:, 0] <= self.width_m)
            & (pts[:, 1] >= 0)
            & (pts[:, 1] <= self.height_m)
        )

    # ------------------------------------------------------------------ line of sight

    def line_of_sight(self, a_m: FloatArray, b_m: FloatArray) -> NDArray[np.bool_]:
        """True where the segment a->b meets no obstacle. a and b are (K, 2)."""
        a = np.asarray(a_m, dtype=float).reshape(-1, 2)
        b = np.asarray(b_m, dtype=float).reshape(-1, 2)
        out = np.ones(len(a), dtype=bool)
        if self._union is None:
            return out
        # A segment whose bounding box meets no obstacle's meets no obstacle: only the others
        # are asked of the polygons.
        maybe = self._box_overlaps(np.minimum(a, b), np.maximum(a, b))
        if len(maybe):
            segments = shapely.linestrings(np.stack([a[maybe], b[maybe]], axis=1))
            out[maybe] = ~shapely.intersects(self._union, segments)
        return out

    def visible_region(self, point_m: FloatArray, radius_m: float) -> shapely.Geometry:
        """The points within ``radius_m`` of ``point_m`` that have line of sight to it.

        Where a UAV must be to sense the point (eq. 2 with Sect. 2.2's "behind the obstacle,
        there is no sensing"): the disc less every obstacle and the shadow each edge casts from
        the point, i.e. the wedge between the rays through the edge's ends, beyond the edge.

        The region returned contains the exact one, so a distance to it is never more than the
        distance to the exact set: the disc is a polygon round the circle (not inside it), each
        shadow's far side is a set of chords inside its arc, and a point on, inside or within
        1e-9 m of an obstacle gets the whole disc.

        >>> w = WorldMap(100.0, 100.0, [[(55, 0), (60, 0), (60, 100), (55, 100)]])
        >>> seen = w.visible_region(np.array([50.0, 50.0]), 10.0)  # a wall 5 m east
        >>> round(seen.distance(shapely.Point(80.0, 50.0)), 3)  # it must come round to x = 55
        25.0
        """
        p = np.asarray(point_m, dtype=float).reshape(2)
        r = float(radius_m)
        quad_segs = 16
        centre = shapely.Point(p)
        disc = centre.buffer(r / math.cos(math.pi / (4 * quad_segs)), quad_segs=quad_segs)
        # On an obstacle (or closer than rounding can tell from one) no segment is clear.
        if self._union is None:
            return disc
        to_each_m = self.distances_to_each_obstacle_m(p)[0]
        if to_each_m.min() <= 1e-9:
            return disc
        near = [poly for poly, d in zip(self.polygons, to_each_m, strict=True) if d <= r]
        if not near:
            return disc
        rings = [np.asarray(poly.exterior.coords, dtype=float) for poly in near]
        a = np.concatenate([c[:-1] for c in rings]) - p
        b = np.concatenate([c[1:] for c in rings]) - p
        # Every edge of a near obstacle casts a shadow: one farther than r casts it outside the
        # disc, and one in line with the point casts one of no area; neither changes the result.
        far_m = 2.0 * max(r, float(np.linalg.norm(np.concatenate([a, b]), axis=1).max()))
        ang_b = np.arctan2(b[:, 1], b[:, 0])
        # The signed angle from b to a, |turn| < pi (from the cross and dot products, so that a
        # point next to an edge, turn near pi, does not round to the other side).
        turn = np.arctan2(b[:, 0] * a[:, 1] - b[:, 1] * a[:, 0], (a * b).sum(axis=1))
        # Six chords of at most 30 degrees each: their nearest point is >= far_m cos 15 deg > r.
        arc = ang_b[:, None] + turn[:, None] * np.linspace(0.0, 1.0, 7)[None, :]
        far = far_m * np.stack([np.cos(arc), np.sin(arc)], axis=2)
        coords = np.concatenate([a[:, None], b[:, None], far], axis=1) + p
        shadows = shapely.polygons(coords)
        return shapely.difference(disc, shapely.union_all([*shadows, *near]))
