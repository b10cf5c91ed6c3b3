"""``uavtrack feed FILE.csv``: recorded sensor observations replayed into a ground station.

A real radar or camera station feeds the ground-station service the same message the simulated
world does: UAVTRACK_OBSERVATION (docs/sensor-input.md). This replays a recording of them in real
time (or ``--speed`` times faster), so that a field team can rehearse with recorded data.

The CSV has a header and one observation per row:

- ``time_s``: seconds on the recording's clock (rows in time order; equal times are one sample);
- ``station``, ``target``: ids from the scenario (``GS1``, ``T1``) or their 0-based indices;
- the position, either ``x_m``, ``y_m`` (arena frame: east, north of the datum) or ``lat_deg``,
  ``lon_deg`` (WGS 84, turned into the arena frame about the scenario's datum);
- ``vx_mps``, ``vy_mps``: the observed velocity, east and north.

Reading is pure (:func:`read_feed`); only :func:`replay` touches a socket and the clock.
"""

from __future__ import annotations

import asyncio
import csv
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from planner.config import Scenario
from uavtrack.link import ids
from uavtrack.link.datum import Datum
from uavtrack.link.endpoint import Endpoint, LinkUrl
from uavtrack.link.signing import Signing
from uavtrack.usage import UsageError

log = logging.getLogger("feed")

REQUIRED = ("time_s", "station", "target", "vx_mps", "vy_mps")


@dataclass(frozen=True)
class Observation:
    """One row: a station's observation of a target, in the arena frame."""

    time_s: float
    station_index: int
    target_index: int
    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float


def _index(value: str, ids_: list[str], what: str, where: str) -> int:
    text = value.strip()
    if text in ids_:
        return ids_.index(text)
    if text.isdigit() and int(text) < len(ids_):
        return int(text)
    raise UsageError(f"{where}: unknown {what} {text!r} (the scenario's: {', '.join(ids_)})")


def _number(row: dict[str, str], key: str, where: str) -> float:
    try:
        value = float(row[key])
    except (TypeError, ValueError):
        raise UsageError(f"{where}: {key} must be a number, got {row.get(key)!r}") from None
    if not math.isfinite(value):
        raise UsageError(f"{where}: {key} must be finite, got {row[key]!r}")
    return value


def read_feed(path: Path, scenario: Scenario) -> list[Observation]:
    """Every row of ``path``, checked: a bad row is refused with its line number and column."""
    stations = [g.station_id for g in scenario.ground_stations]
    targets = [t.target_id for t in scenario.targets]
    datum = Datum.of(scenario.link)
    try:
        handle = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"{path}: {exc.strerror or exc}") from None
    with handle:
        reader = csv.DictReader(handle)
        header = [h.strip() for h in reader.fieldnames or []]
        reader.fieldnames = header
        missing = [k for k in REQUIRED if k not in header]
        arena = "x_m" in header and "y_m" in header
        geodetic = "lat_deg" in header and "lon_deg" in header
        if missing or not (arena or geodetic):
            need = ", ".join(missing) if missing else "x_m, y_m (or lat_deg, lon_deg)"
            raise UsageError(f"{path}: the header lacks {need} (see docs/sensor-input.md)")
        out: list[Observation] = []
        for row in reader:
            where = f"{path}:{reader.line_num}"
            t = _number(row, "time_s", where)
            if out and t < out[-1].time_s:
                raise UsageError(
                    f"{where}: time_s {t:g} is before the row above ({out[-1].time_s:g})"
                )
            if arena:
                x, y = _number(row, "x_m", where), _number(row, "y_m", where)
            else:
                lat, lon = _number(row, "lat_deg", where), _number(row, "lon_deg", where)
                if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                    raise UsageError(f"{where}: lat_deg / lon_deg out of range")
                x, y, _ = datum.to_arena(lat, lon, datum.alt_m)
            out.append(Observation(
                t, _index(row["station"], stations, "station", where),
                _index(row["target"], targets, "target", where), x, y,
                _number(row, "vx_mps", where), _number(row, "vy_mps", where),
            ))  # fmt: skip
    if not out:
        raise UsageError(f"{path}: no observations")
    return out


async def replay(
    observations: list[Observation],
    url: LinkUrl,
    speed: float = 1.0,
    signing: Signing | None = None,
    say: Callable[[str], None] = log.info,
) -> int:
    """Send every observation to the ground station at ``url`` when its time comes (recording
    time / ``speed`` after the first); returns how many were sent. A progress line every ten
    seconds of the recording."""
    ep = await Endpoint.open("groundstation feed", url, lambda m, a: None, signing=signing)
    try:
        start_wall = time.monotonic()
        t0 = observations[0].time_s
        said = t0
        sent = 0
        for ob in observations:
            delay = start_wall + (ob.time_s - t0) / speed - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            msg = ep.mav.MAVLink_uavtrack_observation_message(
                int(round(ob.time_s * 1e6)), ob.station_index, ob.target_index,
                ob.x_m, ob.y_m, ob.vx_mps, ob.vy_mps,
            )  # fmt: skip
            ep.send(msg, ids.WORLD_SYSID, ids.WORLD_COMPID)
            sent += 1
            if ob.time_s - said >= 10.0:
                say(f"recording time {ob.time_s:.1f} s: {sent} of {len(observations)} sent")
                said = ob.time_s
        await asyncio.sleep(0.1)  # the last frames out
        return sent
    finally:
        ep.close()
