"""The planner's static map: obstacles inflated by d_min, their visibility graph, and a grid.

Sect. 2.4 asks every UAV to keep d_min from obstacles, so the planner plans around each obstacle
grown by d_min (a mitred offset, which contains the round d_min neighbourhood). Each grown obstacle
is replaced by its convex hull, simplified to a few vertices (it still contains the grown obstacle:
we grow by d_min + tol and simplify with tolerance tol). Non-convex obstacles are thus planned
round as their convex hulls (conservative).
Shortest paths around convex obstacles are taut polylines through hull vertices, so the hull
vertices with their mutual visibility form the (static) visibility graph; its all-pairs shortest
paths, the first and last hop of each, and the turning along each are computed once.

The planning grid holds cell centres at ``resolution_m`` spacing; for each hull vertex we cache
which cells it sees (a visibility raster), since obstacles do not move.

Visibility rule: a segment is blocked when it enters the interior of an inflated hull. A point that
lies inside an inflated hull (closer than d_min to an obstacle, in its d_min band) is blocked by
that hull's *core* only, the convex hull of the obstacle itself: it stays reachable (targets hug
obstacles), and no route reaches it through the obstacle. A point inside the core but outside the
obstacle (in a notch of a non-convex obstacle) ignores that hull, so that it stays reachable;
points inside the obstacle itself are marked as such and get an infinite MDA distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse.csgraph import shortest_path

from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
#: A hull's two tangent vertices as a view point sees them (:func:`shadow_tangents`).
Tangents = tuple[FloatArray, FloatArray]
#: Every hull's and core's tangent vertices from one view point (:meth:`PlanningMap.view_tangents`).
ViewTangents = tuple[FloatArray, FloatArray, FloatArray, FloatArray]

#: Simplification tolerance of the inflated hulls (m); hulls are grown by this much extra.
HULL_TOLERANCE_M = 1.0
#: View points (or hulls) x points per block of the batched shadows of
#: :meth:`PlanningMap.vertex_visibility` and :meth:`PlanningMap.visible_from`: bounds their
#: memory, and keeps a block's arrays small enough to stay in the cache (at 1 m a grid has one
#: view point per block, as one at a time did; a few query points take every one at once).
VISIBILITY_BLOCK = 1 << 16


def turn_between_rad(a: FloatArray, b: FloatArray) -> FloatArray:
    """Unsigned angle in [0, pi] between direction vectors a (..., 2) and b (..., 2)."""
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
    return np.abs(np.arctan2(cross, dot))


@dataclass(frozen=True)
class Hull:
    """One inflated obstacle: convex, counter-clockwise ``vertices_m`` (k, 2)."""

    vertices_m: FloatArray
    polygon: shapely.Polygon
    interior: shapely.Polygon  # shrunk by a hair: segments along an edge are not blocked


def shadow_tangents(view_m: FloatArray, hull: Hull) -> Tangents:
    """The two tangent vertices of a convex hull seen from ``view_m`` (outside it): the
    clockwise-most and the counter-clockwise-most, as the view point sees them."""
    v = hull.vertices_m
    px, py = float(view_m[0]), float(view_m[1])
    centre = v.mean(axis=0)
    base = math.atan2(centre[1] - py, centre[0] - px)
    ang = np.arctan2(v[:, 1] - py, v[:, 0] - px) - base
    ang = (ang + np.pi) % (2 * np.pi) - np.pi
    return v[int(np.argmin(ang))], v[int(np.argmax(ang))]


def shadow_mask(
    view_m: FloatArray,
    hull: Hull,
    xs: FloatArray,
    ys: FloatArray,
    tangents: Tangents | None = None,
) -> BoolArray:
    """True for points (xs, ys) hidden from ``view_m`` by a convex hull (the view point outside).

    A point is hidden when it lies in the angular wedge the hull spans as seen from the view point
    and beyond the chord between the two tangent vertices. Points inside the hull in front of the
    chord come out as not hidden; callers treat points inside hulls separately. ``tangents``:
    :func:`shadow_tangents` of this view point and hull, if the caller keeps them.
    """
    t1, t2 = shadow_tangents(view_m, hull) if tangents is None else tangents
    return shadow_masks(
        np.asarray(view_m, dtype=float)[None], np.asarray(t1)[None], np.asarray(t2)[None], xs, ys
    )[0]


def shadow_masks(
    views_m: FloatArray, t1_m: FloatArray, t2_m: FloatArray, xs: FloatArray, ys: FloatArray
) -> BoolArray:
    """(K, Q): :func:`shadow_mask` of K view points (K, 2) at once, each with its own tangent
    vertices ``t1_m``, ``t2_m`` (K, 2) of one hull; the same numbers, element by element. One
    view point (1, 2) serves K rows of tangents (its shadows of K hulls)."""
    px, py = views_m[:, 0:1], views_m[:, 1:2]
    t1x, t1y, t2x, t2y = t1_m[:, 0:1], t1_m[:, 1:2], t2_m[:, 0:1], t2_m[:, 1:2]
    dx, dy = xs[None, :] - px, ys[None, :] - py
    eps = 1e-9
    in_wedge = ((t1x - px) * dy - (t1y - py) * dx > eps) & (
        dx * (t2y - py) - dy * (t2x - px) > eps
    )
    cx, cy = t2x - t1x, t2y - t1y
    side_view = cx * (py - t1y) - cy * (px - t1x)
    side_pts = cx * (ys[None, :] - t1y) - cy * (xs[None, :] - t1x)
    beyond = side_pts * side_view < 0
    return in_wedge & beyond


def _rows_per_block(points: int) -> int:
    """How many view points (or hulls) one block of batched shadows of ``points`` points takes."""
    return max(1, VISIBILITY_BLOCK // max(1, points))


def _hull_of(convex: shapely.Polygon) -> Hull:
    hull = shapely.geometry.polygon.orient(convex, sign=1.0)
    verts = np.asarray(hull.exterior.coords, dtype=float)[:-1]
    return Hull(verts, hull, hull.buffer(-1e-6))


class PlanningMap:
    """Inflated hulls, their visibility graph, and the planning grid with cached rasters."""

    def __init__(
        self,
        world: WorldMap,
        d_min_m: float,
        resolution_m: float,
        hull_tolerance_m: float = HULL_TOLERANCE_M,
    ) -> None:
        self.world = world
        self.d_min_m = float(d_min_m)
        self.resolution_m = float(resolution_m)
        self.hull_tolerance_m = float(hull_tolerance_m)
        self.hulls = tuple(self._inflate(p) for p in world.polygons)
        self.cores = tuple(_hull_of(shapely.convex_hull(p)) for p in world.polygons)
        self.hull_regions = tuple(self.hull_region(h) for h in range(len(self.hulls)))
        # Grid of cell centres, flattened row-major (y rows, x columns).
        self.nx = max(1, int(round(world.width_m / resolution_m)))
        self.ny = max(1, int(round(world.height_m / resolution_m)))
        gx = (np.arange(self.nx) + 0.5) * (world.width_m / self.nx)
        gy = (np.arange(self.ny) + 0.5) * (world.height_m / self.ny)
        mx, my = np.meshgrid(gx, gy)
        self.cell_x = mx.ravel()
        self.cell_y = my.ravel()
        self.cell_area_m2 = (world.width_m / self.nx) * (world.height_m / self.ny)
        self.cell_hull = self.hull_index(self.cell_x, self.cell_y)
        self.cell_in_obstacle = world.inside_obstacle(np.stack([self.cell_x, self.cell_y], 1))
        self.cell_in_core = self.in_own_core(self.cell_x, self.cell_y, self.cell_hull)
        self._build_graph()
        # (C, K), row-major per cell: the routing kernel reads one cell's vertices at a time.
        self.cell_vertex_visible = np.ascontiguousarray(
            self.vertex_visibility(self.cell_x, self.cell_y, self.cell_hull).T
        )
        #: The routes' starts from recent UAV poses (planner.partition.mda keeps them here).
        self.source_memo: dict[tuple[float, float, float], object] = {}

    # ------------------------------------------------------------------ construction

    def _inflate(self, polygon: shapely.Polygon) -> Hull:
        # Mitred offsets contain the round d_min neighbourhood and keep a rectangle a rectangle.
        tol = self.hull_tolerance_m
        grown = polygon.buffer(self.d_min_m + tol, join_style="mitre", mitre_limit=10.0)
        return _hull_of(shapely.convex_hull(grown.simplify(tol) if tol > 0 else grown))

    def hull_region(self, h: int) -> shapely.Polygon:
        """Hull ``h`` together with every hull that overlaps it, directly or through others
        (their union; hull ``h`` itself when it overlaps none)."""
        group, grown = {h}, True
        while grown:
            grown = False
            for g, other in enumerate(self.hulls):
                if g not in group and any(
                    shapely.intersects(other.interior, self.hulls[i].interior) for i in group
                ):
                    group.add(g)
                    grown = True
        polys = [self.hulls[i].polygon for i in sorted(group)]
        return polys[0] if len(polys) == 1 else shapely.union_all(polys)

    def hull_index(self, xs: FloatArray, ys: FloatArray) -> IntArray:
        """Index of the inflated hull that contains each point, or -1."""
        out = np.full(len(xs), -1, dtype=np.int64)
        for h, hull in enumerate(self.hulls):
            inside = shapely.contains_xy(hull.interior, xs, ys)
            out[inside & (out < 0)] = h
        return out

    def _build_graph(self) -> None:
        verts, owner, prev, nxt = [], [], [], []
        for h, hull in enumerate(self.hulls):
            k = len(hull.vertices_m)
            for i, v in enumerate(hull.vertices_m):
                inside_other = any(
                    g != h and bool(shapely.contains_xy(o.interior, v[0], v[1]))
                    for g, o in enumerate(self.hulls)
                )
                if inside_other or not self.world.inside_arena(v[None])[0]:
                    continue
                verts.append(v)
                owner.append(h)
                prev.append(hull.vertices_m[(i - 1) % k])
                nxt.append(hull.vertices_m[(i + 1) % k])
        self.vertices_m = np.array(verts, dtype=float).reshape(-1, 2)
        self.vertex_hull = np.array(owner, dtype=np.int64)
        self._vertex_prev = np.array(prev, dtype=float).reshape(-1, 2)
        self._vertex_next = np.array(nxt, dtype=float).reshape(-1, 2)
        k = len(self.vertices_m)
        adj = np.zeros((k, k))
        for a in range(k):
            others = np.arange(a + 1, k)
            if not len(others):
                continue
            ok = self.segments_clear(
                np.repeat(self.vertices_m[a][None], len(others), 0), self.vertices_m[others]
            )
            for b, good in zip(others, ok, strict=True):
                if good:
                    adj[a, b] = adj[b, a] = float(
                        np.linalg.norm(self.vertices_m[a] - self.vertices_m[b])
                    )
        if k:
            dist, pred = shortest_path(adj, method="D", directed=False, return_predecessors=True)
        else:
            dist, pred = np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int64)
        self.vertex_dist = dist
        self.vertex_pred = pred.astype(np.int64)  # pred[u, v]: vertex before v on the path u->v
        # succ[u, v]: first vertex after u; inner_turn[u, v]: turning at vertices strictly inside.
        succ = np.full((k, k), -1, dtype=np.int64)
        inner = np.zeros((k, k))
        for u in range(k):
            for v in range(k):
                if u == v or not np.isfinite(dist[u, v]):
                    continue
                path = [v]
                while path[-1] != u:
                    path.append(int(pred[u, path[-1]]))
                path.reverse()
                succ[u, v] = path[1]
                pts = self.vertices_m[path]
                if len(path) > 2:
                    seg = np.diff(pts, axis=0)
                    inner[u, v] = float(turn_between_rad(seg[:-1], seg[1:]).sum())
        self.vertex_succ = succ
        self.vertex_inner_turn = inner
        # What every hull and core shadows from each vertex: the same for every point it looks
        # at. (H, K, 2) each of hull t1, hull t2, core t1, core t2 (view_tangents, per vertex
        # standing on its own hull).
        per_vertex = [
            self.view_tangents(v, int(self.vertex_hull[i])) for i, v in enumerate(self.vertices_m)
        ]
        self._vertex_tangent_stack: ViewTangents = tuple(  # type: ignore[assignment]
            np.stack([t[c] for t in per_vertex], axis=1)
            if per_vertex
            else np.zeros((len(self.hulls), 0, 2))
            for c in range(4)
        )

    def vertex_view_tangents(self, i: int) -> ViewTangents:
        """The kept tangents of every hull and core from hull vertex ``i``, as
        :meth:`view_tangents` gives them for a view point on that vertex's hull."""
        return tuple(a[:, i] for a in self._vertex_tangent_stack)  # type: ignore[return-value]

    def view_tangents(self, view_m: FloatArray, view_hull: int = -1) -> ViewTangents:
        """Hull t1, hull t2, core t1, core t2 (H, 2) each: :func:`shadow_tangents` of every hull
        and every core from a view point; ``view_hull``'s own hull rows hold the view point
        (a viewer on a hull leaves the points outside it to the caller)."""
        v = np.asarray(view_m, dtype=float)
        hull_t = [
            (v, v) if h == view_hull else shadow_tangents(v, hull)
            for h, hull in enumerate(self.hulls)
        ]
        core_t = [shadow_tangents(v, core) for core in self.cores]
        n = len(self.hulls)
        return (
            np.array([a for a, _ in hull_t], dtype=float).reshape(n, 2),
            np.array([b for _, b in hull_t], dtype=float).reshape(n, 2),
            np.array([a for a, _ in core_t], dtype=float).reshape(n, 2),
            np.array([b for _, b in core_t], dtype=float).reshape(n, 2),
        )

    # ------------------------------------------------------------------ visibility

    def segments_clear(self, a_m: FloatArray, b_m: FloatArray) -> BoolArray:
        """True where segment a->b enters no inflated hull's interior (a, b: (K, 2))."""
        if not self.hulls or not len(a_m):
            return np.ones(len(a_m), dtype=bool)
        segs = shapely.linestrings(np.stack([a_m, b_m], axis=1))
        blocked = np.zeros(len(a_m), dtype=bool)
        for hull in self.hulls:
            blocked |= shapely.intersects(hull.interior, segs)
        return ~blocked

    def visible_from(
        self,
        view_m: FloatArray,
        xs: FloatArray,
        ys: FloatArray,
        point_hull: IntArray,
        view_hull: int = -1,
        point_in_core: BoolArray | None = None,
        tangents: ViewTangents | None = None,
    ) -> BoolArray:
        """Which points a view point (outside every obstacle's core) sees.

        A hull hides the points outside it that lie in its shadow. A point inside a hull (its
        d_min band) is hidden by that hull's core only, and a point inside the core ignores the
        hull (module docstring; ``point_in_core`` from :meth:`in_own_core`, computed if None).
        ``view_hull`` is a hull the viewer stands on (a hull vertex): it leaves the points
        outside that hull to the caller and hides those inside by its core. ``tangents``:
        :meth:`view_tangents` of this view point and ``view_hull``, if the caller keeps them.
        """
        if point_in_core is None:
            point_in_core = self.in_own_core(xs, ys, point_hull)
        seen = np.ones(len(xs), dtype=bool)
        if not self.hulls:
            return seen
        if tangents is None:
            tangents = self.view_tangents(view_m, view_hull)
        ht1, ht2, ct1, ct2 = tangents
        view = np.asarray(view_m, dtype=float).reshape(1, 2)  # shared by every hull's row
        # Every hull's shadow, as many hulls at once as VISIBILITY_BLOCK entries allow.
        step = _rows_per_block(len(xs))
        hidden = np.concatenate(
            [
                shadow_masks(view, ht1[lo : lo + step], ht2[lo : lo + step], xs, ys)
                for lo in range(0, len(self.hulls), step)
            ]
        )  # (H, Q)
        for h in range(len(self.hulls)):
            in_band = point_hull == h
            if h != view_hull:
                seen &= ~(hidden[h] & ~in_band)
            band = np.flatnonzero(in_band & ~point_in_core)
            if len(band):
                core_hidden = shadow_masks(view, ct1[h : h + 1], ct2[h : h + 1], xs[band], ys[band])
                seen[band[core_hidden[0]]] = False
        return seen

    def in_own_core(self, xs: FloatArray, ys: FloatArray, point_hull: IntArray) -> BoolArray:
        """True for points inside the core (the obstacle's convex outline) of the hull they lie in."""
        out = np.zeros(len(xs), dtype=bool)
        for h, core in enumerate(self.cores):
            band = np.flatnonzero(point_hull == h)
            out[band] = shapely.contains_xy(core.interior, xs[band], ys[band])
        return out

    def vertex_visibility(self, xs: FloatArray, ys: FloatArray, point_hull: IntArray) -> BoolArray:
        """(K, Q): which points each hull vertex sees: :meth:`visible_from` from each vertex
        (standing on its own hull, with its kept tangents), less the points outside its own
        hull inside the interior cone at the vertex. All the vertices at once, in blocks of
        at most :data:`VISIBILITY_BLOCK` entries."""
        k = len(self.vertices_m)
        out = np.zeros((k, len(xs)), dtype=bool)
        if not k:
            return out
        in_core = self.in_own_core(xs, ys, point_hull)
        step = _rows_per_block(len(xs))
        for lo in range(0, k, step):
            rows = slice(lo, lo + step)
            out[rows] = self._vertices_see(rows, xs, ys, point_hull, in_core)
        return out

    def _vertices_see(
        self,
        rows: slice,
        xs: FloatArray,
        ys: FloatArray,
        point_hull: IntArray,
        in_core: BoolArray,
    ) -> BoolArray:
        views = self.vertices_m[rows]
        own = self.vertex_hull[rows]
        seen = np.ones((len(views), len(xs)), dtype=bool)
        for h in range(len(self.hulls)):
            in_band = point_hull == h
            ht1, ht2, ct1, ct2 = (a[h] for a in self._vertex_tangent_stack)
            hidden = shadow_masks(views, ht1[rows], ht2[rows], xs, ys)
            # A vertex on hull h leaves the points outside h to its own cone (below).
            seen &= ~(hidden & ~in_band[None, :] & (own != h)[:, None])
            band = np.flatnonzero(in_band & ~in_core)
            if len(band):
                seen[:, band] &= ~shadow_masks(views, ct1[rows], ct2[rows], xs[band], ys[band])
        # Own hull, for the points outside it: blocked inside the interior cone at the vertex
        # (ccw: from next to prev).
        a = self._vertex_prev[rows] - views
        b = self._vertex_next[rows] - views
        dx, dy = xs[None, :] - views[:, 0:1], ys[None, :] - views[:, 1:2]
        cone = (b[:, 0:1] * dy - b[:, 1:2] * dx > 1e-9) & (
            dx * a[:, 1:2] - dy * a[:, 0:1] > 1e-9
        )
        seen &= ~(cone & (point_hull[None, :] != own[:, None]))
        return seen
