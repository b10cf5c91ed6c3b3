"""The team's one map: geodetic positions to and from the arena frame, about one datum.

Every vehicle has its own local origin (its EKF origin, usually where it was switched on), so
the LOCAL_POSITION_NED of two vehicles cannot be compared. The team agrees through the global
frame instead: each GLOBAL_POSITION_INT (WGS 84 latitude, longitude, altitude) is turned into
the arena's frame, east-north-up about the scenario's datum (``mavlink.home_*``: the arena's
origin (0, 0) on the ground), with pymap3d. Velocity setpoints in NED need no conversion: a
velocity means the same on every vehicle whatever its origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymap3d

from planner.config import LinkSpec


@dataclass(frozen=True)
class Datum:
    """The arena's origin: latitude, longitude (degrees, WGS 84) and altitude (m, AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    @classmethod
    def of(cls, link: LinkSpec) -> Datum:
        return cls(link.home_lat_deg, link.home_lon_deg, link.home_alt_m)

    def to_arena(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        """(x east, y north, up) metres in the arena frame of a geodetic point."""
        e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, alt_m, self.lat_deg, self.lon_deg,
                                       self.alt_m)  # fmt: skip
        return float(e), float(n), float(u)

    def to_geodetic(
        self, x_m: float, y_m: float, up_m: float = 0.0
    ) -> tuple[float, float, float]:
        """(latitude, longitude, altitude AMSL) of an arena point ``up_m`` above the datum."""
        lat, lon, alt = pymap3d.enu2geodetic(x_m, y_m, up_m, self.lat_deg, self.lon_deg,
                                             self.alt_m)  # fmt: skip
        return float(lat), float(lon), float(alt)
