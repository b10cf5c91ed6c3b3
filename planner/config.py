"""Scenario configuration: frozen dataclasses, validated once from a plain mapping.

A scenario names the arena, the obstacles, the UAVs, the targets, the ground stations, the time
base and the algorithm parameters of the paper's Table 1 (read as ``docs/paper-notes.md`` says).

This module does no file I/O: :func:`scenario_from_mapping` takes the mapping that a YAML loader
produced and a ``source`` name used in error messages. Every problem raises :class:`ConfigError`
with one line naming the source and the field path, e.g.
``configs/x.yaml: uavs[1].sensing_radius_m: must be > 0, got -3``.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from planner.world.geometry import WorldMap


class ConfigError(ValueError):
    """A scenario could not be loaded; the message is one line naming the file and the field."""


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class Arena:
    """Rectangular mission area [0, width_m] x [0, height_m]; x to the east, y to the north."""

    width_m: float
    height_m: float


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle, as a closed polygon of ``vertices_m`` (counter-clockwise, metres).

    ``shape`` records how it was given (``ellipse``, ``rectangle`` or ``polygon``); an ellipse
    is stored as a 64-vertex polygon inscribed in it.
    """

    obstacle_id: str
    shape: str
    center_m: tuple[float, float]
    vertices_m: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class UavSpec:
    """A UAV of eq. (1): fixed speed ``speed_mps``, heading change per decision step bounded to
    [-turn_limit_deg, +turn_limit_deg], heading rate bounded by ``turn_rate_deg_s`` inside a
    step (``None``: the turn is taken at once, exactly as eq. (1) reads), sensor radius r (eq. 2).
    """

    uav_id: int
    position_m: tuple[float, float]
    heading_deg: float
    speed_mps: float
    turn_limit_deg: float
    turn_rate_deg_s: float | None
    sensing_radius_m: float


@dataclass(frozen=True)
class SpeedModel:
    """Target speed of eq. (4)-(5), normalised (docs/paper-notes.md, eq. 4-5):

    v = base_mps + R(boost_min_mps, boost_max_mps)
                   * exp(-(d_uav / uav_scale_m) * min(d_obs / cover_scale_m, 1))
    """

    base_mps: float
    boost_min_mps: float
    boost_max_mps: float
    uav_scale_m: float
    cover_scale_m: float


@dataclass(frozen=True)
class Behaviour:
    """How a target chooses its direction.

    ``waypoints``: follows ``points_m`` in order (then holds its last course if ``loop`` is false,
    or starts again). ``evasive``: heads for the ``points_m`` destinations in turn, hides behind the
    obstacle nearest to it when the nearest UAV is within ``cover_range_m`` (for at most
    ``cover_max_s``, then not again for ``cover_cooldown_s``), and makes decoy turns
    (a Poisson process of rate ``decoy_rate_hz``; each turn is ``decoy_turn_deg`` [min, max] to a
    random side for ``decoy_duration_s``).
    """

    kind: str
    points_m: tuple[tuple[float, float], ...]
    loop: bool
    cover_range_m: float
    decoy_rate_hz: float
    decoy_turn_deg: tuple[float, float]
    decoy_duration_s: float
    max_turn_rate_deg_s: float
    cover_max_s: float
    cover_cooldown_s: float


@dataclass(frozen=True)
class TargetSpec:
    """A ground target of eq. (3)-(5): start position, initial heading, speed model, behaviour,
    and the standard deviation of the process noise omega_X of eq. (3) (acceleration, m/s^2)."""

    target_id: str
    start_m: tuple[float, float]
    heading_deg: float
    speed: SpeedModel
    behaviour: Behaviour
    process_noise_mps2: float


@dataclass(frozen=True)
class GroundStationSpec:
    """A ground station of eq. (3), second line: it observes every target's state with H = I4
    and Gaussian noise omega_z of standard deviations ``position_noise_m`` (x, y) and
    ``velocity_noise_mps`` (vx, vy)."""

    station_id: str
    position_m: tuple[float, float]
    position_noise_m: float
    velocity_noise_mps: float


@dataclass(frozen=True)
class TimeSpec:
    """Decision step Δt (``dt_s``), physics and filter rate, and run length in decision steps."""

    dt_s: float
    physics_rate_hz: float
    steps: int

    @property
    def substeps(self) -> int:
        """Physics sub-steps per decision step."""
        return max(1, round(self.dt_s * self.physics_rate_hz))

    @property
    def physics_dt_s(self) -> float:
        return self.dt_s / self.substeps


@dataclass(frozen=True)
class FusionSpec:
    """How the stations' estimates are fused: ``average`` (the paper's eq. after (3)) or
    ``inverse_covariance`` (information-weighted); the filter's white-noise acceleration
    spectral density ``process_noise_mps2``."""

    method: str
    process_noise_mps2: float


@dataclass(frozen=True)
class AlgorithmParams:
    """The algorithm parameters of Table 1 (names follow the paper's symbols)."""

    sensing_threshold: float  # D̄
    xi: float  # ξ, half-width of the Φ band
    d_bar_m: float  # d̄, state-section width, eq. (25)
    d_min_m: float  # minimum safe distance, Sect. 2.4
    alpha: float  # eq. (9)
    beta: float  # eq. (9)
    alpha_tilde: float  # eq. (15)
    beta_tilde: float  # eq. (15)
    h_bar: int  # eq. (12)
    delta_m: float  # δ, neighbourhood radius, eq. (10)
    sigma: float  # learning rate, eq. (22)-(23)
    gamma: float  # discount, eq. (22)-(23)
    initial_exploration: float  # "probability of the initial action selection"
    dt_o_s: float  # observation window Δt_o
    dt_p_bar_s: float  # preset prediction window Δt̄_p, eq. (13)
    learning_cycles: int
    learning_steps: int
    grid_resolution_m: float


#: Links a fault can name, and the largest latency a fault may add (ms).
FAULT_LINKS = r"all|gcs|groundstation|vehicle\d+"
MAX_LATENCY_MS = 10_000.0


@dataclass(frozen=True)
class FaultSpec:
    """A fault sitl-mock injects on one of its links (``link``: ``all``, ``gcs``,
    ``groundstation`` or ``vehicleN``): each frame, either way, is lost with probability
    ``loss``; frames sent are delayed by ``latency_ms``; from world time ``cut_at_s`` for
    ``cut_for_s`` seconds nothing passes at all."""

    link: str = "all"
    loss: float = 0.0
    latency_ms: float = 0.0
    cut_at_s: float | None = None
    cut_for_s: float = float("inf")


@dataclass(frozen=True)
class LinkSpec:
    """How the MAVLink stack is laid out (section ``mavlink``, all optional).

    Vehicle s (system id = UAV id) binds ``vehicle_port_base + s`` and streams to its companion
    at ``companion_port_base + s`` (PX4's multi-vehicle layout: 14540 + instance), and to a GCS
    at ``gcs_port``. The mock feeds the ground-station service (sensor observations and every
    vehicle's telemetry) at ``groundstation_port``; companions reach the service at
    ``groundstation_companion_port``. ``autopilot`` decides the HEARTBEAT identity, the mode
    numbers and how heading setpoints are sent (PX4: offboard velocity + yaw; ArduPilot:
    guided MAV_CMD_GUIDED_CHANGE_HEADING). ``home_*`` is the geodetic origin of the arena's
    south-west corner, so that maps show the vehicles.
    """

    autopilot: str = "px4"
    #: ``plane`` (a fixed wing: ArduPlane GUIDED 15 with MAV_CMD_GUIDED_CHANGE_HEADING) or
    #: ``copter`` (a multicopter flown at the fixed speed V by velocity + yaw setpoints:
    #: ArduCopter GUIDED 4, PX4 OFFBOARD). The companion takes it from the vehicle's HEARTBEAT;
    #: the mock flies it.
    airframe: str = "plane"
    home_lat_deg: float = 47.397742
    home_lon_deg: float = 8.545594
    home_alt_m: float = 488.0
    flight_alt_m: float = 30.0
    host: str = "127.0.0.1"
    vehicle_port_base: int = 14579
    companion_port_base: int = 14539
    gcs_port: int = 14550
    groundstation_port: int = 14560
    groundstation_companion_port: int = 14570
    lockstep_timeout_s: float = 5.0
    #: MAVLink 2 signing key file (relative to the config file), or None: unsigned links.
    signing_key: str | None = None
    #: Links of sitl-mock that take unsigned frames even with a key ("gcs", "vehicle1", ...):
    #: for peers that cannot sign, such as MAVSDK.
    unsigned_links: tuple[str, ...] = ()
    #: Faults sitl-mock injects on its links (reliability tests; none by default).
    faults: tuple[FaultSpec, ...] = ()


@dataclass(frozen=True)
class Scenario:
    """A whole validated scenario."""

    name: str
    source: str
    arena: Arena
    time: TimeSpec
    obstacles: tuple[ObstacleSpec, ...]
    uavs: tuple[UavSpec, ...]
    targets: tuple[TargetSpec, ...]
    ground_stations: tuple[GroundStationSpec, ...]
    fusion: FusionSpec
    algorithm: AlgorithmParams
    description: str = field(default="")
    link: LinkSpec = field(default_factory=LinkSpec)


# --------------------------------------------------------------------------- reading


def _fmt(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class _Fields:
    """Reads one mapping of the config, remembering which keys were used."""

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.path = path
        self.source = source
        if not isinstance(data, Mapping):
            self.fail(
                f"expected a mapping, got {type(data).__name__} {_fmt(data)}",
                path or "(top level)",
            )
        self.data: Mapping[str, Any] = data
        self.used: set[str] = set()

    def where(self, key: str | None = None) -> str:
        if key is None:
            return self.path or "(top level)"
        return f"{self.path}.{key}" if self.path else key

    def fail(self, message: str, where: str | None = None) -> None:
        raise ConfigError(f"{self.source}: {where if where is not None else self.path}: {message}")

    def raw(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                others = [str(k) for k in self.data if k not in self.used]
                close = difflib.get_close_matches(key, others, n=1)
                hint = f" (is {close[0]!r} a misspelling?)" if close else ""
                self.fail(f"missing required field{hint}", self.where(key))
            return default
        return self.data[key]

    def number(
        self,
        key: str,
        default: Any = ...,
        *,
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        lt: float | None = None,
    ) -> float:
        value = self.raw(key, default)
        return _check_number(value, self.where(key), self.source, gt=gt, ge=ge, le=le, lt=lt)

    def optional_number(self, key: str, *, gt: float | None = None) -> float | None:
        value = self.raw(key, None)
        if value is None:
            return None
        return _check_number(value, self.where(key), self.source, gt=gt)

    def integer(self, key: str, default: Any = ..., *, ge: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"expected an integer, got {_fmt(value)}", self.where(key))
        if ge is not None and value < ge:
            self.fail(f"must be >= {ge}, got {value}", self.where(key))
        return int(value)

    def string(self, key: str, default: Any = ..., *, choices: Sequence[str] | None = None) -> str:
        value = self.raw(key, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = str(value)
        if not isinstance(value, str) or not value:
            self.fail(f"expected a non-empty string, got {_fmt(value)}", self.where(key))
        if choices is not None and value not in choices:
            self.fail(f"must be one of {', '.join(choices)}, got {value!r}", self.where(key))
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(f"expected true or false, got {_fmt(value)}", self.where(key))
        return value

    def points(self, key: str, *, min_count: int = 0) -> tuple[tuple[float, float], ...]:
        value = self.raw(key, [])
        where = self.where(key)
        if not isinstance(value, list):
            self.fail(f"expected a list of [x, y] points, got {_fmt(value)}", where)
        if len(value) < min_count:
            self.fail(f"needs at least {min_count} points, got {len(value)}", where)
        return tuple(_check_point(p, f"{where}[{i}]", self.source) for i, p in enumerate(value))

    def pair(self, key: str, default: Any = ...) -> tuple[float, float]:
        """A point [x, y] or any other pair of numbers."""
        return _check_point(self.raw(key, default), self.where(key), self.source)

    def sub(self, key: str) -> _Fields:
        return _Fields(self.raw(key), self.where(key), self.source)

    def items(self, key: str, *, min_count: int = 0) -> list[_Fields]:
        value = self.raw(key, [])
        where = self.where(key)
        if not isinstance(value, list):
            self.fail(f"expected a list, got {_fmt(value)}", where)
        if len(value) < min_count:
            self.fail(f"needs at least {min_count} entries, got {len(value)}", where)
        return [_Fields(v, f"{where}[{i}]", self.source) for i, v in enumerate(value)]

    def finish(self) -> None:
        """Refuse keys that were never read: a misspelt field is an error, not a silent default."""
        for key in self.data:
            if key not in self.used and not str(key).startswith("x-"):
                close = difflib.get_close_matches(str(key), sorted(self.used), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(f"unknown field{hint}", self.where(str(key)))


def _check_number(
    value: Any,
    where: str,
    source: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{source}: {where}: expected a number, got {_fmt(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(f"{source}: {where}: must be finite, got {value}")
    for bound, ok, word in (
        (gt, lambda b: number > b, ">"),
        (ge, lambda b: number >= b, ">="),
        (le, lambda b: number <= b, "<="),
        (lt, lambda b: number < b, "<"),
    ):
        if bound is not None and not ok(bound):
            raise ConfigError(f"{source}: {where}: must be {word} {bound:g}, got {value}")
    return number


def _check_point(value: Any, where: str, source: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(f"{source}: {where}: expected a pair [x, y], got {_fmt(value)}")
    return (
        _check_number(value[0], f"{where}[0]", source),
        _check_number(value[1], f"{where}[1]", source),
    )


# --------------------------------------------------------------------------- sections


def _place(
    center: tuple[float, float], rotation_rad: float, local_m: np.ndarray
) -> tuple[tuple[float, float], ...]:
    """Rotate shape-local points (K, 2) by ``rotation_rad`` and move them to ``center``."""
    c, s = math.cos(rotation_rad), math.sin(rotation_rad)
    return tuple(
        (float(center[0] + x * c - y * s), float(center[1] + x * s + y * c)) for x, y in local_m
    )


def _read_obstacle(f: _Fields, index: int) -> ObstacleSpec:
    obstacle_id = f.string("id", f"O{index + 1}")
    shape = f.string("shape", choices=("ellipse", "rectangle", "polygon"))
    if shape == "ellipse":
        center = f.pair("center_m")
        a, b = f.pair("semi_axes_m")
        if a <= 0 or b <= 0:
            f.fail(f"semi-axes must be > 0, got [{a:g}, {b:g}]", f.where("semi_axes_m"))
        rot = math.radians(f.number("rotation_deg", 0.0))
        angles = np.linspace(0.0, 2.0 * math.pi, 64, endpoint=False)
        vertices = _place(center, rot, np.stack([a * np.cos(angles), b * np.sin(angles)], 1))
    elif shape == "rectangle":
        center = f.pair("center_m")
        w, h = f.pair("size_m")
        if w <= 0 or h <= 0:
            f.fail(f"sizes must be > 0, got [{w:g}, {h:g}]", f.where("size_m"))
        rot = math.radians(f.number("rotation_deg", 0.0))
        corners = np.array([(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)])
        vertices = _place(center, rot, corners)
    else:
        pts = f.points("vertices_m", min_count=3)
        arr = np.asarray(pts)
        signed = 0.5 * float(
            np.sum(arr[:, 0] * np.roll(arr[:, 1], -1) - np.roll(arr[:, 0], -1) * arr[:, 1])
        )
        if abs(signed) < 1e-9:
            f.fail("polygon has zero area", f.where("vertices_m"))
        polygon = shapely.Polygon(pts)
        if not polygon.is_valid:
            # e.g. "Self-intersection[35 31.4]": the edges cross, so the polygon has no one inside.
            f.fail(
                f"not a simple polygon ({shapely.is_valid_reason(polygon)}); list the vertices"
                " in order round the outline, without crossing edges",
                f.where("vertices_m"),
            )
        if signed < 0:
            pts = tuple(reversed(pts))
        vertices = pts
        center = (float(arr[:, 0].mean()), float(arr[:, 1].mean()))
    f.finish()
    return ObstacleSpec(obstacle_id, shape, center, vertices)


def _read_uav(f: _Fields) -> UavSpec:
    uav = UavSpec(
        uav_id=f.integer("id", ge=1),
        position_m=f.pair("position_m"),
        heading_deg=f.number("heading_deg"),
        speed_mps=f.number("speed_mps", gt=0),
        turn_limit_deg=f.number("turn_limit_deg", 90.0, gt=0, le=180),
        turn_rate_deg_s=f.optional_number("turn_rate_deg_s", gt=0),
        sensing_radius_m=f.number("sensing_radius_m", gt=0),
    )
    if uav.uav_id > 255:
        f.fail(f"must be a MAVLink system id in 1..255, got {uav.uav_id}", f.where("id"))
    f.finish()
    return uav


def _read_behaviour(f: _Fields) -> Behaviour:
    kind = f.string("kind", choices=("waypoints", "evasive"))
    points = f.points("points_m", min_count=1)
    lo, hi = f.pair("decoy_turn_deg", [30.0, 70.0])
    if not 0 <= lo <= hi <= 180:
        f.fail(f"needs 0 <= min <= max <= 180, got [{lo:g}, {hi:g}]", f.where("decoy_turn_deg"))
    behaviour = Behaviour(
        kind=kind,
        points_m=points,
        loop=f.boolean("loop", False),
        cover_range_m=f.number("cover_range_m", 80.0, ge=0),
        decoy_rate_hz=f.number("decoy_rate_hz", 0.0 if kind == "waypoints" else 0.05, ge=0),
        decoy_turn_deg=(lo, hi),
        decoy_duration_s=f.number("decoy_duration_s", 3.0, ge=0),
        max_turn_rate_deg_s=f.number("max_turn_rate_deg_s", 120.0, gt=0),
        cover_max_s=f.number("cover_max_s", 8.0, ge=0),
        cover_cooldown_s=f.number("cover_cooldown_s", 12.0, ge=0),
    )
    f.finish()
    return behaviour


def _read_target(f: _Fields, index: int) -> TargetSpec:
    target_id = f.string("id", f"T{index + 1}")
    start = f.pair("start_m")
    heading = f.number("heading_deg", 0.0)
    s = f.sub("speed")
    lo = s.number("boost_min_mps", gt=0)
    hi = s.number("boost_max_mps", ge=lo)
    speed = SpeedModel(
        base_mps=s.number("base_mps", gt=0),
        boost_min_mps=lo,
        boost_max_mps=hi,
        uav_scale_m=s.number("uav_scale_m", gt=0),
        cover_scale_m=s.number("cover_scale_m", gt=0),
    )
    s.finish()
    behaviour = _read_behaviour(f.sub("behaviour"))
    noise = f.number("process_noise_mps2", 0.05, ge=0)
    f.finish()
    return TargetSpec(target_id, start, heading, speed, behaviour, noise)


def _read_station(f: _Fields, index: int) -> GroundStationSpec:
    station = GroundStationSpec(
        station_id=f.string("id", f"GS{index + 1}"),
        position_m=f.pair("position_m"),
        position_noise_m=f.number("position_noise_m", gt=0),
        velocity_noise_mps=f.number("velocity_noise_mps", gt=0),
    )
    f.finish()
    return station


def _read_algorithm(f: _Fields) -> AlgorithmParams:
    params = AlgorithmParams(
        sensing_threshold=f.number("sensing_threshold", gt=0),
        xi=f.number("xi", ge=0),
        d_bar_m=f.number("d_bar_m", gt=0),
        d_min_m=f.number("d_min_m", ge=0),
        alpha=f.number("alpha"),
        beta=f.number("beta"),
        alpha_tilde=f.number("alpha_tilde", ge=0),
        beta_tilde=f.number("beta_tilde", ge=0),
        h_bar=f.integer("h_bar", ge=2),
        delta_m=f.number("delta_m", gt=0),
        sigma=f.number("sigma", ge=0, le=1),
        gamma=f.number("gamma", ge=0, le=1),
        initial_exploration=f.number("initial_exploration", ge=0, le=1),
        dt_o_s=f.number("dt_o_s", gt=0),
        dt_p_bar_s=f.number("dt_p_bar_s", gt=0),
        learning_cycles=f.integer("learning_cycles", ge=1),
        learning_steps=f.integer("learning_steps", ge=1),
        grid_resolution_m=f.number("grid_resolution_m", 1.0, gt=0),
    )
    f.finish()
    return params


def _read_link(f: _Fields) -> LinkSpec:
    d = LinkSpec()

    def port(key: str) -> int:
        value = f.integer(key, getattr(d, key), ge=1)
        if value > 65535:
            f.fail(f"must be a UDP port in 1..65535, got {value}", f.where(key))
        return value

    link = LinkSpec(
        autopilot=f.string("autopilot", d.autopilot, choices=("px4", "ardupilot")),
        airframe=f.string("airframe", d.airframe, choices=("plane", "copter")),
        home_lat_deg=f.number("home_lat_deg", d.home_lat_deg, ge=-89.0, le=89.0),
        home_lon_deg=f.number("home_lon_deg", d.home_lon_deg, ge=-180.0, le=180.0),
        home_alt_m=f.number("home_alt_m", d.home_alt_m),
        flight_alt_m=f.number("flight_alt_m", d.flight_alt_m, gt=0),
        host=f.string("host", d.host),
        vehicle_port_base=port("vehicle_port_base"),
        companion_port_base=port("companion_port_base"),
        gcs_port=port("gcs_port"),
        groundstation_port=port("groundstation_port"),
        groundstation_companion_port=port("groundstation_companion_port"),
        lockstep_timeout_s=f.number("lockstep_timeout_s", d.lockstep_timeout_s, gt=0),
        signing_key=None if f.raw("signing_key", None) is None else f.string("signing_key"),
        unsigned_links=_unsigned_links(f),
        faults=tuple(_read_fault(x) for x in f.items("faults")),
    )
    f.finish()
    return link


def _read_fault(f: _Fields) -> FaultSpec:
    link = f.string("link", "all")
    if not re.fullmatch(FAULT_LINKS, link):
        f.fail(f"unknown link {link!r}: use all, gcs, groundstation or vehicleN", f.where("link"))
    fault = FaultSpec(
        link=link,
        loss=f.number("loss", 0.0, ge=0.0, lt=1.0),
        latency_ms=f.number("latency_ms", 0.0, ge=0.0, le=MAX_LATENCY_MS),
        cut_at_s=f.optional_number("cut_at_s"),
        cut_for_s=f.optional_number("cut_for_s", gt=0.0) or float("inf"),
    )
    f.finish()
    return fault


def _unsigned_links(f: _Fields) -> tuple[str, ...]:
    value = f.raw("unsigned_links", [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        f.fail(f"expected a list of link names, got {_fmt(value)}", f.where("unsigned_links"))
    for v in value:
        if not re.fullmatch(r"gcs|vehicle\d+", v):
            f.fail(f"unknown link {v!r}: use gcs or vehicleN", f.where("unsigned_links"))
    return tuple(value)


def _unique(f: _Fields, key: str, ids: Sequence[object]) -> None:
    seen: set[object] = set()
    for i, value in enumerate(ids):
        if value in seen:
            f.fail(f"duplicate id {value!r}", f"{f.where(key)}[{i}].id")
        seen.add(value)


def scenario_from_mapping(data: Any, source: str) -> Scenario:
    """Validate a parsed config mapping and build a :class:`Scenario`.

    Raises :class:`ConfigError` with one line ``SOURCE: FIELD: problem`` on the first problem.
    """
    if data is None:
        raise ConfigError(f"{source}: (top level): the file is empty")
    top = _Fields(data, "", source)
    name = top.string("name")
    description = str(top.raw("description", ""))
    a = top.sub("arena")
    arena = Arena(width_m=a.number("width_m", gt=0), height_m=a.number("height_m", gt=0))
    a.finish()
    t = top.sub("time")
    time = TimeSpec(
        dt_s=t.number("dt_s", gt=0),
        physics_rate_hz=t.number("physics_rate_hz", 10.0, gt=0),
        steps=t.integer("steps", ge=1),
    )
    t.finish()
    obstacles = tuple(_read_obstacle(o, i) for i, o in enumerate(top.items("obstacles")))
    uavs = tuple(_read_uav(u) for u in top.items("uavs", min_count=1))
    targets = tuple(_read_target(x, i) for i, x in enumerate(top.items("targets", min_count=1)))
    stations = tuple(
        _read_station(g, i) for i, g in enumerate(top.items("ground_stations", min_count=1))
    )
    fu = top.sub("fusion")
    fusion = FusionSpec(
        method=fu.string("method", "average", choices=("average", "inverse_covariance")),
        process_noise_mps2=fu.number("process_noise_mps2", 0.5, gt=0),
    )
    fu.finish()
    algorithm = _read_algorithm(top.sub("algorithm"))
    link = _read_link(_Fields(top.raw("mavlink", {}), "mavlink", source))
    top.finish()

    _unique(top, "obstacles", [o.obstacle_id for o in obstacles])
    _unique(top, "uavs", [u.uav_id for u in uavs])
    _unique(top, "targets", [x.target_id for x in targets])
    _unique(top, "ground_stations", [g.station_id for g in stations])

    scenario = Scenario(
        name=name,
        source=source,
        arena=arena,
        time=time,
        obstacles=obstacles,
        uavs=uavs,
        targets=targets,
        ground_stations=stations,
        fusion=fusion,
        algorithm=algorithm,
        description=description,
        link=link,
    )
    _check_ports(scenario)
    _check_geometry(scenario, WorldMap.from_scenario(scenario))
    return scenario


def _check_ports(scenario: Scenario) -> None:
    """Every UDP port of the stack is used for one thing only (a vehicle's own port must not be
    another vehicle's companion port, as happens in PX4's layout beyond 40 vehicles)."""
    link = scenario.link
    uses: dict[int, str] = {}
    named = [
        (link.gcs_port, "gcs_port"),
        (link.groundstation_port, "groundstation_port"),
        (link.groundstation_companion_port, "groundstation_companion_port"),
    ]
    for u in scenario.uavs:
        named.append((link.vehicle_port_base + u.uav_id, f"vehicle {u.uav_id}'s port"))
        named.append((link.companion_port_base + u.uav_id, f"companion {u.uav_id}'s port"))
    for port, what in named:
        if port > 65535:
            raise ConfigError(f"{scenario.source}: mavlink: {what} would be {port} (> 65535)")
        if port in uses:
            raise ConfigError(
                f"{scenario.source}: mavlink: port {port} is both {uses[port]} and {what};"
                " move vehicle_port_base or companion_port_base"
            )
        uses[port] = what


def _check_geometry(scenario: Scenario, world: WorldMap) -> None:
    """Cross-field checks (docs/scenario-format.md, "Rules across fields"): obstacles inside the
    arena and apart from each other; UAVs inside, at least d_min from every obstacle and from
    each other (Sect. 2.4); target starts and destinations inside and off every obstacle; targets
    faster than the UAVs; ground stations inside the arena (on an obstacle is allowed: a station
    on a roof, whose observations of eq. 3 do not depend on line of sight)."""
    src = scenario.source
    d_min = scenario.algorithm.d_min_m

    def inside_arena(p: tuple[float, float]) -> bool:
        return 0 <= p[0] <= scenario.arena.width_m and 0 <= p[1] <= scenario.arena.height_m

    for i, o in enumerate(scenario.obstacles):
        for v in o.vertices_m:
            if not inside_arena(v):
                raise ConfigError(f"{src}: obstacles[{i}]: extends outside the arena")
    for i, poly in enumerate(world.polygons):
        for j in range(i):
            if poly.intersects(world.polygons[j]):
                raise ConfigError(
                    f"{src}: obstacles[{i}]: overlaps or touches obstacles[{j}]"
                    f" ({scenario.obstacles[j].obstacle_id}); give overlapping obstacles as one"
                    " polygon"
                )
    for i, u in enumerate(scenario.uavs):
        where = f"uavs[{i}].position_m"
        if not inside_arena(u.position_m):
            raise ConfigError(f"{src}: {where}: {list(u.position_m)} is outside the arena")
        clearance = float(world.obstacle_distance_m(np.asarray([u.position_m]))[0])
        if clearance <= 0:
            raise ConfigError(f"{src}: {where}: {list(u.position_m)} is inside an obstacle")
        if clearance < d_min:
            raise ConfigError(
                f"{src}: {where}: {list(u.position_m)} is {clearance:.2f} m from an obstacle,"
                f" closer than d_min_m = {d_min:g}"
            )
        for j, other in enumerate(scenario.uavs[:i]):
            gap = math.dist(u.position_m, other.position_m)
            if gap < d_min:
                raise ConfigError(
                    f"{src}: {where}: {list(u.position_m)} is {gap:.2f} m from uavs[{j}]"
                    f" (UAV {other.uav_id}), closer than d_min_m = {d_min:g}"
                )
    for i, x in enumerate(scenario.targets):
        where = f"targets[{i}].start_m"
        if not inside_arena(x.start_m):
            raise ConfigError(f"{src}: {where}: {list(x.start_m)} is outside the arena")
        if float(world.obstacle_distance_m(np.asarray([x.start_m]))[0]) <= 0:
            raise ConfigError(f"{src}: {where}: {list(x.start_m)} is inside an obstacle")
        fastest = max(u.speed_mps for u in scenario.uavs)
        if x.speed.base_mps < fastest:
            raise ConfigError(
                f"{src}: targets[{i}].speed.base_mps: {x.speed.base_mps:g} is slower than the"
                f" fastest UAV ({fastest:g} m/s); the paper's targets are always faster"
            )
        for j, p in enumerate(x.behaviour.points_m):
            where = f"targets[{i}].behaviour.points_m[{j}]"
            if not inside_arena(p):
                raise ConfigError(f"{src}: {where}: {list(p)} is outside the arena")
            if float(world.obstacle_distance_m(np.asarray([p]))[0]) <= 0:
                raise ConfigError(
                    f"{src}: {where}: {list(p)} is inside or on an obstacle, where the target"
                    " can never arrive"
                )
    for i, g in enumerate(scenario.ground_stations):
        if not inside_arena(g.position_m):
            raise ConfigError(
                f"{src}: ground_stations[{i}].position_m: {list(g.position_m)} is outside the arena"
            )
