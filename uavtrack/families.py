"""Scenario families: random scenario files drawn from ranges, for testing the planner on maps
nobody wrote by hand (``uavtrack scenarios generate``).

A family (``configs/families/NAME.yaml``, or any file of that form; docs/scenario-families.md)
gives a range for everything that makes a map: the arena's size; the obstacles' number, shapes,
sizes and the narrowest passage between them; the UAVs' number, speed, sensing radius and turn
rate; the targets' number, speed relative to the UAVs (eq. 4-5), behaviour and route; the ground
stations' number and noise; the run's length. :func:`generate` draws one scenario from a family
with the generator it is given, as the mapping a scenario file holds; the scenario loader
(``planner.config.scenario_from_mapping``) then checks it like any hand-written file, so a
generated file is valid by the same rules.

The paper's parameters (Table 1: D̄, ξ, d̄, d_min, α, β, α̃, β̃, h̄, δ, σ, γ, Δt_o, Δt̄_p) are the
same in every family: they are the method's, not the map's. As in the paper's own scenarios the
targets' speed model scales with the UAVs': u_d = r (the mean sensing radius), u_o = δ.

Scenario ``index`` of ``seed`` is drawn from ``numpy.random.default_rng([seed, index])``, so it
is the same file whatever ``--count`` was asked for.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon, box

from planner.config import ConfigError, Scenario, scenario_from_mapping

#: Table 1 of the paper as configs/scenario1.yaml reads it (docs/paper-notes.md, "Table 1").
TABLE1: dict[str, Any] = {
    "sensing_threshold": 200,
    "xi": 10,
    "d_bar_m": 100,
    "d_min_m": 5,
    "alpha": 1,
    "beta": 3,
    "alpha_tilde": 2 / 3,
    "beta_tilde": 1 / 3,
    "h_bar": 12,
    "delta_m": 20,
    "sigma": 0.6,
    "gamma": 0.9,
    "initial_exploration": 0.125,
    "dt_o_s": 2.5,
    "dt_p_bar_s": 1.5,
    "learning_cycles": 500,
    "learning_steps": 80,
    "grid_resolution_m": 1.0,
}
SHAPES = ("ellipse", "rectangle", "polygon")
#: Bounds that keep a family file's numbers in what can be drawn and flown.
MAX_SIDE_M = 100_000.0
MAX_COUNT = 1000
MAX_STEPS = 1_000_000
#: Names a sweep summary uses for itself (its overall table; scenarios of no family).
RESERVED = ("all", "given")
#: Draws of one scenario before the family is called impossible (each draw is a fresh layout).
ATTEMPTS = 40
#: Draws of one obstacle's or point's position before the layout is drawn afresh.
PLACEMENTS = 300
#: A target counts a destination reached within this distance (planner/world/target_motion.py).
REACHED_M = 6.0


class FamilyError(ValueError):
    """A family file that cannot be read, or a family no valid scenario can be drawn from."""


@dataclass(frozen=True)
class Range:
    """A closed interval [lo, hi] to draw from uniformly (integers for counts)."""

    lo: float
    hi: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.lo, self.hi)) if self.hi > self.lo else float(self.lo)

    def draw_int(self, rng: np.random.Generator) -> int:
        return int(rng.integers(int(self.lo), int(self.hi) + 1))


@dataclass(frozen=True)
class Family:
    """The ranges of one family; every field of docs/scenario-families.md."""

    name: str
    description: str
    width_m: Range
    height_m: Range
    obstacle_count: Range
    obstacle_shapes: tuple[str, ...]
    obstacle_radius_m: Range
    passage_m: float
    uav_count: Range
    uav_speed_mps: Range
    sensing_radius_m: Range
    turn_rate_deg_s: Range | None
    target_count: Range
    targets_at_least_uavs: bool
    target_speed_ratio: Range
    boost_min_ratio: Range
    boost_max_ratio: Range
    evasive_share: float
    route_points: Range
    loop_share: float
    station_count: Range
    position_noise_m: Range
    velocity_noise_mps: Range
    steps: Range
    dt_s: float

    @classmethod
    def from_mapping(cls, data: Any, source: str) -> Family:
        """Read a family file's mapping; a bad field raises :class:`FamilyError` naming it."""
        r = _Reader(data, source, "")
        arena, obst, uavs = r.sub("arena"), r.sub("obstacles"), r.sub("uavs")
        targets, stations, time = r.sub("targets"), r.sub("ground_stations"), r.sub("time")
        name = r.text("name")
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name) or name in RESERVED:
            raise FamilyError(
                f"{source}: name: {name!r} must be letters, digits, '_', '.' or '-' (it starts"
                f" the files' names), and not {' or '.join(RESERVED)}"
            )
        family = cls(
            name=name,
            description=r.text("description", ""),
            width_m=arena.range("width_m", gt=0, le=MAX_SIDE_M),
            height_m=arena.range("height_m", gt=0, le=MAX_SIDE_M),
            obstacle_count=obst.range("count", ge=0, le=MAX_COUNT, integer=True),
            obstacle_shapes=obst.choices("shapes", SHAPES),
            obstacle_radius_m=obst.range("radius_m", gt=0, default=(20.0, 40.0)),
            passage_m=obst.number("passage_m", gt=0, default=20.0),
            uav_count=uavs.range("count", ge=1, le=255, integer=True),
            uav_speed_mps=uavs.range("speed_mps", gt=0),
            sensing_radius_m=uavs.range("sensing_radius_m", gt=0),
            turn_rate_deg_s=uavs.range("turn_rate_deg_s", gt=0, default=(90.0, 90.0),
                                       nullable=True),  # fmt: skip
            target_count=targets.range("count", ge=1, le=MAX_COUNT, integer=True),
            targets_at_least_uavs=targets.flag("at_least_uavs", False),
            target_speed_ratio=targets.range("speed_ratio", ge=1, default=(1.0, 1.0)),
            boost_min_ratio=targets.range("boost_min_ratio", gt=0, default=(0.67, 0.67)),
            boost_max_ratio=targets.range("boost_max_ratio", gt=0, default=(1.33, 1.33)),
            evasive_share=targets.number("evasive_share", ge=0, le=1, default=1.0),
            route_points=targets.range("route_points", ge=1, le=MAX_COUNT, integer=True,
                                       default=(3, 4)),  # fmt: skip
            loop_share=targets.number("loop_share", ge=0, le=1, default=0.0),
            station_count=stations.range("count", ge=1, le=MAX_COUNT, integer=True,
                                         default=(4, 4)),  # fmt: skip
            position_noise_m=stations.range("position_noise_m", gt=0, default=(3.0, 3.0)),
            velocity_noise_mps=stations.range("velocity_noise_mps", gt=0, default=(0.5, 0.5)),
            steps=time.range("steps", ge=1, le=MAX_STEPS, integer=True, default=(160, 160)),
            dt_s=time.number("dt_s", gt=0, default=1.0),
        )
        for reader in (r, arena, obst, uavs, targets, stations, time):
            reader.finish()
        if family.boost_max_ratio.hi < family.boost_min_ratio.lo:
            raise FamilyError(f"{source}: targets.boost_max_ratio: below boost_min_ratio")
        if family.targets_at_least_uavs and family.target_count.hi < family.uav_count.lo:
            raise FamilyError(
                f"{source}: targets.count: at most {family.target_count.hi:g} targets, but"
                f" at_least_uavs asks for at least uavs.count = {family.uav_count.lo:g}"
            )
        return family


def generate(family: Family, rng: np.random.Generator, name: str) -> dict[str, Any]:
    """One scenario file's mapping drawn from ``family``, valid by the scenario loader's rules.

    Raises :class:`FamilyError` if :data:`ATTEMPTS` layouts in a row cannot be completed (e.g.
    more obstacles than the arena holds at the family's passage width)."""
    last = ""
    for _ in range(ATTEMPTS):
        try:
            mapping = _draw(family, rng, name)
        except _NoRoom as exc:
            last = str(exc)
            continue
        try:
            scenario_from_mapping(mapping, name)
        except ConfigError as exc:  # a draw on the edge of a rule: draw the layout again
            last = str(exc)
            continue
        return mapping
    raise FamilyError(
        f"family {family.name}: no valid scenario in {ATTEMPTS} draws (last: {last}); widen the"
        " arena or lower the counts"
    )


def features(scenario: Scenario) -> dict[str, float | int | str]:
    """What a scenario is like, in numbers that mean the same on any map (for sweep records):
    counts, the arena's area, how much of it the UAVs' sensing discs cover together, how much
    obstacles take, and how much faster the targets are than the UAVs."""
    area = scenario.arena.width_m * scenario.arena.height_m
    covered = sum(math.pi * u.sensing_radius_m**2 for u in scenario.uavs)
    blocked = sum(Polygon(o.vertices_m).area for o in scenario.obstacles)
    fastest = max(u.speed_mps for u in scenario.uavs)
    return {
        "uavs": len(scenario.uavs),
        "targets": len(scenario.targets),
        "obstacles": len(scenario.obstacles),
        "arena_m2": round(area, 1),
        "sensing_cover": round(covered / area, 4),
        "obstacle_cover": round(blocked / area, 4),
        "speed_ratio": round(min(t.speed.base_mps for t in scenario.targets) / fastest, 4),
        "evasive_targets": sum(t.behaviour.kind == "evasive" for t in scenario.targets),
    }


# ---------------------------------------------------------------------------- drawing


class _NoRoom(Exception):
    pass


def _draw(family: Family, rng: np.random.Generator, name: str) -> dict[str, Any]:
    d_min = float(TABLE1["d_min_m"])
    width, height = _r1(family.width_m.draw(rng)), _r1(family.height_m.draw(rng))
    arena = box(0.0, 0.0, width, height)
    obstacles, outlines = [], []
    for k in range(family.obstacle_count.draw_int(rng)):
        spec, outline = _place_obstacle(family, rng, arena, outlines, d_min)
        obstacles.append({"id": f"O{k + 1}", **spec})
        outlines.append(outline)
    blocked = shapely.union_all(outlines) if outlines else Polygon()

    n = family.uav_count.draw_int(rng)
    speed = _r2(family.uav_speed_mps.draw(rng))
    radius = _r1(family.sensing_radius_m.draw(rng))
    uav: dict[str, Any] = {"speed_mps": speed, "turn_limit_deg": 90, "sensing_radius_m": radius}
    if family.turn_rate_deg_s is not None:
        uav["turn_rate_deg_s"] = _r1(family.turn_rate_deg_s.draw(rng))
    starts: list[tuple[float, float]] = []
    uavs = []
    for i in range(n):
        # Apart by more than d_min (twice it): the loader accepts d_min, the planner needs room.
        p = _free_point(rng, width, height, blocked, d_min + 1.0, starts, 2.0 * d_min)
        starts.append(p)
        uavs.append({"id": i + 1, "position_m": list(p),
                     "heading_deg": _r1(rng.uniform(-180.0, 180.0)), **uav})  # fmt: skip

    lo = max(int(family.target_count.lo), n if family.targets_at_least_uavs else 1)
    m = int(rng.integers(lo, max(lo, int(family.target_count.hi)) + 1))
    targets = [_target(family, rng, j, width, height, blocked, speed, radius) for j in range(m)]

    stations = []
    for k in range(family.station_count.draw_int(rng)):
        p = (_r1(rng.uniform(0.0, width)), _r1(rng.uniform(0.0, height)))
        stations.append({"id": f"GS{k + 1}", "position_m": list(p),
                         "position_noise_m": _r2(family.position_noise_m.draw(rng)),
                         "velocity_noise_mps": _r2(family.velocity_noise_mps.draw(rng))})  # fmt: skip

    mapping: dict[str, Any] = {
        "name": name,
        "description": f"Drawn from family {family.name}: {family.description}".strip(),
        "arena": {"width_m": width, "height_m": height},
        "time": {"dt_s": family.dt_s, "physics_rate_hz": 10, "steps": family.steps.draw_int(rng)},
        "obstacles": obstacles,
        "uavs": uavs,
        "targets": targets,
        "ground_stations": stations,
        "fusion": {"method": "average", "process_noise_mps2": 0.5},
        "algorithm": dict(TABLE1),
    }
    if n > 10:  # the default ports collide beyond 10 UAVs (14539 + 11 is the GCS's 14550)
        mapping["mavlink"] = {"companion_port_base": 15000, "vehicle_port_base": 15300}
    return mapping


def _place_obstacle(
    family: Family,
    rng: np.random.Generator,
    arena: Polygon,
    placed: list[Polygon],
    d_min: float,
) -> tuple[dict[str, Any], Polygon]:
    """One obstacle wholly inside the arena with room to fly round it (a passage of
    ``passage_m`` to the arena's edge and to every other obstacle)."""
    gap = family.passage_m
    inner = arena.buffer(-gap)
    for _ in range(PLACEMENTS):
        shape = family.obstacle_shapes[int(rng.integers(len(family.obstacle_shapes)))]
        r = family.obstacle_radius_m.draw(rng)
        minx, miny, maxx, maxy = arena.bounds
        if maxx - minx <= 2 * (r + gap) or maxy - miny <= 2 * (r + gap):
            continue
        c = (_r1(rng.uniform(minx + r + gap, maxx - r - gap)),
             _r1(rng.uniform(miny + r + gap, maxy - r - gap)))  # fmt: skip
        spec, outline = _shape(shape, c, r, rng)
        if not inner.contains(outline):
            continue
        if any(outline.distance(other) < max(gap, 2 * d_min + 1.0) for other in placed):
            continue
        return spec, outline
    raise _NoRoom(f"family {family.name}: no room for obstacle {len(placed) + 1}")


def _shape(
    shape: str, c: tuple[float, float], r: float, rng: np.random.Generator
) -> tuple[dict[str, Any], Polygon]:
    """An obstacle of characteristic size ``r`` (its outline fits in the disc of radius ``r``
    about ``c``): its scenario fields and its outline."""
    if shape == "ellipse":
        a, b = _r1(r), _r1(r * rng.uniform(0.4, 1.0))
        rot = _r1(rng.uniform(0.0, 180.0))
        outline = affinity.rotate(affinity.scale(Point(c).buffer(1.0, 32), a, b), rot)
        return {"shape": "ellipse", "center_m": list(c), "semi_axes_m": [a, b],
                "rotation_deg": rot}, outline  # fmt: skip
    if shape == "rectangle":
        half_diag = r
        turn = rng.uniform(0.25, 0.75) * math.pi / 2  # the diagonal's angle: the aspect ratio
        w, h = _r1(2 * half_diag * math.cos(turn)), _r1(2 * half_diag * math.sin(turn))
        rot = _r1(rng.uniform(0.0, 90.0))
        outline = affinity.rotate(box(c[0] - w / 2, c[1] - h / 2, c[0] + w / 2, c[1] + h / 2), rot)
        return {"shape": "rectangle", "center_m": list(c), "size_m": [w, h],
                "rotation_deg": rot}, outline  # fmt: skip
    # A star-shaped polygon about c (angles in turn, so its edges never cross).
    k = int(rng.integers(5, 9))
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, k))
    radii = r * rng.uniform(0.55, 1.0, k)
    vertices = [[_r1(c[0] + q * math.cos(t)), _r1(c[1] + q * math.sin(t))]
                for q, t in zip(radii, angles, strict=True)]  # fmt: skip
    outline = Polygon(vertices)
    if not outline.is_valid or outline.area < 0.2 * math.pi * r * r:
        return _shape("ellipse", c, r, rng)  # a sliver: an ellipse instead
    return {"shape": "polygon", "vertices_m": vertices}, outline


def _free_point(
    rng: np.random.Generator,
    width: float,
    height: float,
    blocked: Any,
    clearance_m: float,
    others: list[tuple[float, float]] = (),  # type: ignore[assignment]
    apart_m: float = 0.0,
) -> tuple[float, float]:
    """A point in the arena at least ``clearance_m`` off every obstacle and ``apart_m`` from
    every point of ``others``."""
    for _ in range(PLACEMENTS):
        p = (_r1(rng.uniform(0.0, width)), _r1(rng.uniform(0.0, height)))
        if not blocked.is_empty and blocked.distance(Point(p)) < clearance_m:
            continue
        if any(math.dist(p, q) < apart_m for q in others):
            continue
        return p
    raise _NoRoom("no free point left in the arena")


def _target(
    family: Family,
    rng: np.random.Generator,
    index: int,
    width: float,
    height: float,
    blocked: Any,
    uav_speed_mps: float,
    radius_m: float,
) -> dict[str, Any]:
    """A target of eq. (3)-(5): faster than the UAVs by the family's ratio, boosted near them as
    in the paper's scenarios (u_d = r, u_o = δ), on a route of random destinations."""
    start = _free_point(rng, width, height, blocked, 3.0)
    route: list[tuple[float, float]] = []
    for _ in range(family.route_points.draw_int(rng)):
        route.append(_free_point(rng, width, height, blocked, REACHED_M + 1.0,
                                 [start, *route], 0.25 * min(width, height)))  # fmt: skip
    evasive = bool(rng.uniform() < family.evasive_share)
    lo = family.boost_min_ratio.draw(rng) * uav_speed_mps
    hi = max(lo, family.boost_max_ratio.draw(rng) * uav_speed_mps)
    first = route[0]
    behaviour: dict[str, Any] = {
        "kind": "evasive" if evasive else "waypoints",
        "points_m": [list(p) for p in route],
        "loop": bool(rng.uniform() < family.loop_share),
    }
    return {
        "id": f"T{index + 1}",
        "start_m": list(start),
        "heading_deg": _r1(math.degrees(math.atan2(first[1] - start[1], first[0] - start[0]))),
        "speed": {
            "base_mps": _r2(uav_speed_mps * family.target_speed_ratio.draw(rng)),
            "boost_min_mps": _r2(lo),
            "boost_max_mps": _r2(hi),
            "uav_scale_m": radius_m,
            "cover_scale_m": TABLE1["delta_m"],
        },
        "behaviour": behaviour,
    }


def _r1(x: float) -> float:
    return round(float(x), 1)


def _r2(x: float) -> float:
    return round(float(x), 2)


# ---------------------------------------------------------------------------- reading families


class _Reader:
    """One mapping of a family file: typed fields with defaults, and unknown keys refused."""

    def __init__(self, data: Any, source: str, where: str) -> None:
        if not isinstance(data, Mapping):
            raise FamilyError(f"{source}: {where or '(top level)'}: expected a mapping")
        self.data, self.source, self.where = data, source, where
        self.seen: set[str] = set()

    def _path(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def _get(self, key: str, default: Any) -> Any:
        self.seen.add(key)
        if key in self.data:
            return self.data[key]
        if default is _REQUIRED:
            raise FamilyError(f"{self.source}: {self._path(key)}: required")
        return default

    def _fail(self, key: str, problem: str) -> FamilyError:
        return FamilyError(f"{self.source}: {self._path(key)}: {problem}")

    def sub(self, key: str) -> _Reader:
        return _Reader(self._get(key, {}), self.source, self._path(key))

    def text(self, key: str, default: Any = None) -> str:
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, str) or (default is None and not value.strip()):
            raise self._fail(key, f"expected text, got {value!r}")
        return value.strip()

    def flag(self, key: str, default: bool) -> bool:
        value = self._get(key, default)
        if not isinstance(value, bool):
            raise self._fail(key, f"expected true or false, got {value!r}")
        return value

    def number(self, key: str, default: Any = None, **bounds: float) -> float:
        value = self._get(key, _REQUIRED if default is None else default)
        return self._check(key, value, bounds)

    def range(
        self,
        key: str,
        default: Any = None,
        integer: bool = False,
        nullable: bool = False,
        **bounds: float,
    ) -> Any:
        value = self._get(key, _REQUIRED if default is None else default)
        if value is None and nullable:
            return None
        pair = value if isinstance(value, (list, tuple)) else [value, value]
        if len(pair) != 2:
            raise self._fail(key, f"expected a number or [min, max], got {value!r}")
        lo, hi = (self._check(key, v, bounds, integer) for v in pair)
        if hi < lo:
            raise self._fail(key, f"[min, max] with max < min: {value!r}")
        return Range(lo, hi)

    def choices(self, key: str, allowed: tuple[str, ...]) -> tuple[str, ...]:
        value = self._get(key, list(allowed))
        if not isinstance(value, list) or not value or any(v not in allowed for v in value):
            raise self._fail(key, f"expected a non-empty list of {', '.join(allowed)}, got {value!r}")
        return tuple(value)

    def _check(self, key: str, value: Any, bounds: Mapping[str, float], integer: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self._fail(key, f"expected a number, got {value!r}")
        if integer and value != int(value):
            raise self._fail(key, f"expected a whole number, got {value!r}")
        for name, limit in bounds.items():
            ok = {"gt": value > limit, "ge": value >= limit, "le": value <= limit}[name]
            if not ok:
                sign = {"gt": ">", "ge": ">=", "le": "<="}[name]
                raise self._fail(key, f"must be {sign} {limit:g}, got {value!r}")
        return float(value)

    def finish(self) -> None:
        unknown = sorted(set(map(str, self.data)) - self.seen)
        if unknown:
            raise self._fail(unknown[0], "unknown field (see docs/scenario-families.md)")


_REQUIRED = object()
