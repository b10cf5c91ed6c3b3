"""Ground-station observation model and Kalman fusion: eq. (3), second line, and the one after it.

Each station j observes target i as Z_ij(k) = H X_i(k) + ω_z(k), with H = diag(1, 1, 1, 1) and
ω_z Gaussian with standard deviations (σ_p, σ_p, σ_v, σ_v). One filterpy Kalman filter per station
and target estimates X̂_ij with the transition matrix Γ of eq. (3) and a white-noise-acceleration
process noise. Fusion (the equation after (3)) averages the stations' estimates,

    X̂_i(k) = (1/Z) Σ_j X̂_ij(k),

or, as an option, weights them by their inverse covariances (information fusion):

    P = (Σ_j P_ij^-1)^-1,   X̂_i = P Σ_j P_ij^-1 X̂_ij.

The averaged estimate's covariance is reported as (1/Z²) Σ_j P_ij (the stations' errors are
treated as independent; they are not quite, since all filters share the same process noise).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from planner.config import GroundStationSpec
from planner.world.target_motion import transition_matrix

if TYPE_CHECKING:  # filterpy (and the scipy.stats it pulls in) is imported by who fuses (below)
    from filterpy.kalman import KalmanFilter

FloatArray = NDArray[np.float64]

OBSERVATION_MATRIX = np.eye(4)  # H_ij of eq. (3)


def observation_noise_cov(station: GroundStationSpec) -> FloatArray:
    """R = cov(ω_z) for one station."""
    p = station.position_noise_m**2
    v = station.velocity_noise_mps**2
    return np.diag([p, p, v, v])


def observe(
    true_state: FloatArray, stations: Sequence[GroundStationSpec], rng: np.random.Generator
) -> FloatArray:
    """Eq. (3), second line, for every station: (Z, 4) noisy observations of one 4-state."""
    x = np.asarray(true_state, dtype=float)
    std = np.array(
        [
            [st.position_noise_m, st.position_noise_m, st.velocity_noise_mps, st.velocity_noise_mps]
            for st in stations
        ]
    ).reshape(-1, 4)
    # One draw of (Z, 4): the same numbers, in the same order, as four per station in turn.
    return OBSERVATION_MATRIX @ x + rng.standard_normal(std.shape) * std


def make_station_filter(
    station: GroundStationSpec,
    first_observation: FloatArray,
    dt_s: float,
    process_noise_mps2: float,
) -> KalmanFilter:
    """A filterpy filter for one station and target, initialised on its first observation."""
    from filterpy.common import Q_discrete_white_noise
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=4, dim_z=4)
    kf.F = transition_matrix(dt_s)
    kf.H = OBSERVATION_MATRIX.copy()
    kf.R = observation_noise_cov(station)
    # State order [x, y, vx, vy]: filterpy's order_by_dim=False gives [x, y, vx, vy] blocks.
    kf.Q = Q_discrete_white_noise(
        dim=2, dt=dt_s, var=process_noise_mps2**2, block_size=2, order_by_dim=False
    )
    kf.x = np.asarray(first_observation, dtype=float).reshape(4, 1).copy()
    kf.P = kf.R.copy()
    return kf


@dataclass(frozen=True)
class FusedTrack:
    """A fused estimate of one target at one time: state [x, y, vx, vy] and its 4x4 covariance."""

    target_id: str
    time_s: float
    state: FloatArray
    covariance: FloatArray

    @property
    def position_m(self) -> FloatArray:
        return self.state[:2]

    @property
    def velocity_mps(self) -> FloatArray:
        return self.state[2:]


def fuse(
    states: FloatArray, covariances: FloatArray, method: str = "average"
) -> tuple[FloatArray, FloatArray]:
    """Fuse Z station estimates, states (Z, 4) and covariances (Z, 4, 4), into one (4,), (4, 4).

    >>> import numpy as np
    >>> s, P = fuse(np.array([[0.0, 0, 0, 0], [2.0, 0, 0, 0]]), np.stack([np.eye(4)] * 2))
    >>> s.tolist(), float(P[0, 0])
    ([1.0, 0.0, 0.0, 0.0], 0.5)
    """
    xs = np.asarray(states, dtype=float)
    ps = np.asarray(covariances, dtype=float)
    z = len(xs)
    if method == "average":
        return xs.mean(axis=0), ps.sum(axis=0) / (z * z)
    if method == "inverse_covariance":
        infos = np.linalg.inv(ps)
        cov = np.linalg.inv(infos.sum(axis=0))
        state = cov @ np.einsum("zij,zj->i", infos, xs)
        return state, cov
    raise ValueError(f"unknown fusion method {method!r}")


class GainSchedule:
    """The covariance and the gain of one station's filter after each of its observations.

    Eq. (3) is linear with constant Γ, H, Q and R, so the filter's covariance P_k and gain K_k
    do not depend on the observations: they are the same for every target a station observes
    and for every run. They are computed once, by a filterpy filter (:func:`make_station_filter`)
    fed zeros, and shared. The sequence becomes stationary: the Riccati recursion reaches its
    fixed point to the last bit (P_{k+1} = P_k, after about 1000 observations at 10 Hz), and from
    there every gain is the same too, so the last entry serves every later observation and the
    schedule stops growing.
    """

    def __init__(
        self, station: GroundStationSpec, dt_s: float, process_noise_mps2: float
    ) -> None:
        self._filter = make_station_filter(station, np.zeros(4), dt_s, process_noise_mps2)
        self.transition = self._filter.F
        self.observation = self._filter.H
        #: covariances[k], gains[k]: after the (k+1)-th observation (gains[0] is None: the first
        #: observation starts the filter, P = R).
        self.covariances: list[FloatArray] = [self._filter.P.copy()]
        self.gains: list[FloatArray | None] = [None]
        self.stationary = False

    def __deepcopy__(self, memo: dict) -> GainSchedule:
        return self  # data that no run changes: a cloned run shares it

    def at(self, k: int) -> tuple[FloatArray | None, FloatArray]:
        """(K, P) after the (k+1)-th observation."""
        kf, gains, covs = self._filter, self.gains, self.covariances
        while k >= len(covs) and not self.stationary:
            kf.predict()
            kf.update(np.zeros((4, 1)))
            gains.append(kf.K.copy())
            covs.append(kf.P.copy())
            # P at its fixed point: every later P is this one, and so is every later gain
            # (made from it).
            self.stationary = bool((covs[-1] == covs[-2]).all())
        j = min(k, len(covs) - 1)
        return gains[j], covs[j]


@functools.lru_cache(maxsize=64)
def gain_schedule(
    position_noise_m: float, velocity_noise_mps: float, dt_s: float, process_noise_mps2: float
) -> GainSchedule:
    """The shared :class:`GainSchedule` of a station with these noises."""
    station = GroundStationSpec("", (0.0, 0.0), position_noise_m, velocity_noise_mps)
    return GainSchedule(station, dt_s, process_noise_mps2)


@dataclass
class StationTrack:
    """One station's filter of one target: the state x (4, 1) and how many observations made
    it (its covariance is its schedule's, :meth:`GainSchedule.at`)."""

    x: FloatArray
    observations: int
    schedule: GainSchedule

    @property
    def P(self) -> FloatArray:  # noqa: N802 (filterpy's name)
        return self.schedule.at(self.observations - 1)[1]


class FusionCenter:
    """One Kalman filter per (station, target); predict/update at each observation; fuse.

    This is the ground-station service's core; the in-process simulator and the MAVLink
    ``groundstation`` process both use it. Each filter is filterpy's
    (:func:`make_station_filter`); its covariance and gain, which do not depend on the data,
    come from the station's shared :class:`GainSchedule`, and only the state is updated per
    observation, with the same operations as filterpy's ``predict`` and ``update`` (the same
    numbers to the last bit).
    """

    def __init__(
        self,
        stations: Sequence[GroundStationSpec],
        target_ids: Sequence[str],
        dt_s: float,
        process_noise_mps2: float,
        method: str = "average",
    ) -> None:
        self.stations = tuple(stations)
        self.target_ids = tuple(target_ids)
        self.dt_s = dt_s
        self.process_noise_mps2 = process_noise_mps2
        self.method = method
        self.tracks: dict[tuple[int, str], StationTrack] = {}
        # filterpy is loaded here, with the fusion centre, and not at its first observation:
        # a MAVLink ground station must not stall its first step on seconds of imports.
        self.schedules = tuple(
            gain_schedule(
                st.position_noise_m, st.velocity_noise_mps, float(dt_s), float(process_noise_mps2)
            )
            for st in self.stations
        )

    def update(self, target_id: str, observations: FloatArray) -> None:
        """Feed one observation (Z, 4) of ``target_id`` from every station, in station order."""
        for j, z in enumerate(np.asarray(observations, dtype=float)):
            self.update_station(j, target_id, z)

    def update_station(self, station_index: int, target_id: str, observation: FloatArray) -> None:
        """Feed one station's observation (4,) of ``target_id``: predict, then update (the
        station's first observation starts its filter, x = z, P = R)."""
        z = np.asarray(observation, dtype=float).reshape(4, 1)
        key = (station_index, target_id)
        track = self.tracks.get(key)
        if track is None:
            self.tracks[key] = StationTrack(z.copy(), 1, self.schedules[station_index])
            return
        schedule = track.schedule
        gain, _ = schedule.at(track.observations)
        x = np.dot(schedule.transition, track.x)  # filterpy's predict
        y = z - np.dot(schedule.observation, x)  # and update
        track.x = x + np.dot(gain, y)
        track.observations += 1

    def station_estimates(self, target_id: str) -> tuple[FloatArray, FloatArray]:
        """(Z, 4) states and (Z, 4, 4) covariances of the stations that have a filter for it."""
        keys = [(j, target_id) for j in range(len(self.stations)) if (j, target_id) in self.tracks]
        if not keys:
            raise KeyError(target_id)
        xs = np.stack([self.tracks[k].x.reshape(4) for k in keys])
        ps = np.stack([self.tracks[k].P for k in keys])
        return xs, ps

    def fused(self, target_id: str, time_s: float) -> FusedTrack:
        xs, ps = self.station_estimates(target_id)
        state, cov = fuse(xs, ps, self.method)
        return FusedTrack(target_id, time_s, state, cov)
