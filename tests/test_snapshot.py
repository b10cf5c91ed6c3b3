"""What a policy sees (planner/sim/snapshot.py): read-only arrays, track views built from the
fused history at the filter rate, and the history's length and ordering rules."""

import math

import numpy as np
import pytest

from planner.sim import snapshot as snapmod
from planner.sim.snapshot import Snapshot, TrackHistory, TrackView, UavPose, frozen_array
from planner.world.geometry import WorldMap


def test_frozen_array_is_a_read_only_float_copy():
    src = [1, 2, 3]
    arr = frozen_array(src)
    assert arr.dtype == float and arr.tolist() == [1.0, 2.0, 3.0]
    assert not arr.flags.writeable
    with pytest.raises(ValueError):
        arr[0] = 5.0
    base = np.array([1.0, 2.0])
    copy = frozen_array(base)
    base[0] = 9.0
    assert copy.tolist() == [1.0, 2.0]


def test_track_view_from_history_ends_with_the_latest_sample():
    t = np.array([0.0, 0.1, 0.2])
    p = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]])
    v = np.array([[10.0, 20.0], [10.0, 20.0], [11.0, 21.0]])
    tv = TrackView.from_history("T9", t, p, v)
    assert tv.target_id == "T9" and tv.time_s == 0.2
    assert tv.position_m.tolist() == [2.0, 4.0] and tv.velocity_mps.tolist() == [11.0, 21.0]
    assert tv.covariance.tolist() == np.eye(4).tolist()
    assert tv.history_time_s.tolist() == [0.0, 0.1, 0.2]
    assert tv.history_position_m.tolist() == p.tolist()
    assert tv.history_velocity_mps.tolist() == v.tolist()
    for a in (tv.position_m, tv.velocity_mps, tv.covariance, tv.history_time_s,
              tv.history_position_m, tv.history_velocity_mps):  # fmt: skip
        assert not a.flags.writeable
    cov = np.diag([1.0, 2.0, 3.0, 4.0])
    tv = TrackView.from_history("T9", [5.0], [3.0, 4.0], [0.5, 0.25], cov)  # flat pairs reshape
    assert tv.covariance.tolist() == cov.tolist() and tv.position_m.tolist() == [3.0, 4.0]
    assert tv.history_position_m.shape == (1, 2) and tv.history_velocity_mps.shape == (1, 2)


def test_snapshot_arrays_and_empty_shapes(small_mapping):
    from planner.config import scenario_from_mapping

    alg = scenario_from_mapping(small_mapping, "s").algorithm
    u = UavPose(4, frozen_array([1.0, 2.0]), 0.5, 1.5, 40.0, 1.0)
    assert u.turn_rate_rad_s == math.inf
    tv = TrackView.from_history("T1", [0.0], [[7.0, 8.0]], [[0.0, 0.0]])
    snap = Snapshot(3, 3.0, 1.0, (tv,), (u, u), WorldMap(10, 10, []), alg)
    assert snap.uav_positions_m().tolist() == [[1.0, 2.0], [1.0, 2.0]]
    assert snap.uav_headings_rad().tolist() == [0.5, 0.5]
    assert snap.track_positions_m().tolist() == [[7.0, 8.0]]
    empty = Snapshot(0, 0.0, 1.0, (), (), WorldMap(10, 10, []), alg)
    assert empty.uav_positions_m().shape == (0, 2)
    assert empty.track_positions_m().shape == (0, 2)
    assert empty.uav_headings_rad().shape == (0,)


def test_history_length_covers_the_trend_window_and_two_observation_windows():
    """length = ceil((max(2 Δt_o, 20 s) + 1 s) / sample dt) + 1, at least 2."""
    assert (snapmod.HISTORY_MARGIN_S, snapmod.TREND_WINDOW_S) == (1.0, 20.0)
    assert TrackHistory(("A",), 2.5, 0.5).length == 43  # (20 + 1) / 0.5 = 42, + 1
    assert TrackHistory(("A",), 10.0, 0.5).length == 43  # 2 x 10 = 20: the same
    assert TrackHistory(("A",), 15.0, 0.5).length == 63  # (30 + 1) / 0.5 = 62, + 1
    assert TrackHistory(("A",), 2.5, 0.4).length == 54  # ceil(21 / 0.4 = 52.5) = 53, + 1
    assert TrackHistory(("A",), 2.5, 1000.0).length == 2  # ceil(0.021) + 1


def test_history_keeps_newer_samples_only_and_drops_the_oldest():
    h = TrackHistory(("A", "B"), 2.5, 1000.0)  # length 2
    assert h.views() == () and h.latest_time_s("A") is None
    h.append("A", 1.0, np.array([1.0, 2.0, 3.0, 4.0]), 2 * np.eye(4))
    h.append("A", 1.0, np.array([9.0, 9.0, 9.0, 9.0]), 3 * np.eye(4))  # not newer: ignored
    h.append("A", 0.5, np.array([9.0, 9.0, 9.0, 9.0]), 3 * np.eye(4))  # older: ignored
    (va,) = h.views()
    assert va.target_id == "A" and va.position_m.tolist() == [1.0, 2.0]
    assert va.velocity_mps.tolist() == [3.0, 4.0] and va.covariance.tolist() == (2 * np.eye(4)).tolist()
    assert h.latest_time_s("A") == 1.0 and h.latest_time_s("B") is None
    h.append("A", 2.0, np.array([5.0, 6.0, 7.0, 8.0]), 4 * np.eye(4))
    h.append("A", 3.0, np.array([10.0, 11.0, 12.0, 13.0]), 5 * np.eye(4))  # drops t = 1
    h.append("B", 2.5, np.array([0.0, 1.0, 0.0, 0.0]), np.eye(4))
    va, vb = h.views()
    assert va.history_time_s.tolist() == [2.0, 3.0]
    assert va.history_position_m.tolist() == [[5.0, 6.0], [10.0, 11.0]]
    assert va.history_velocity_mps.tolist() == [[7.0, 8.0], [12.0, 13.0]]
    assert va.covariance.tolist() == (5 * np.eye(4)).tolist()
    assert vb.target_id == "B" and vb.time_s == 2.5 and vb.position_m.tolist() == [0.0, 1.0]
    assert h.latest_time_s("A") == 3.0
    # Views come in target order, whatever the order of the appends.
    h2 = TrackHistory(("A", "B"), 2.5, 0.5)
    h2.append("B", 1.0, np.zeros(4), np.eye(4))
    h2.append("A", 1.0, np.ones(4), np.eye(4))
    assert [v.target_id for v in h2.views()] == ["A", "B"]
    assert len(h2.views()[0].history_time_s) == 1


def test_history_of_exactly_its_length_keeps_every_sample():
    h = TrackHistory(("A",), 2.5, 0.5)  # length 43
    for k in range(43):
        h.append("A", 0.5 * k, np.array([k, 0.0, 0.0, 0.0]), np.eye(4))
    assert len(h.views()[0].history_time_s) == 43
    h.append("A", 0.5 * 43, np.array([43, 0.0, 0.0, 0.0]), np.eye(4))
    (v,) = h.views()
    assert len(v.history_time_s) == 43 and v.history_position_m[0, 0] == 1.0


def test_snapshot_arrays_are_float_whatever_the_poses_hold(small_mapping):
    from planner.config import scenario_from_mapping

    alg = scenario_from_mapping(small_mapping, "s").algorithm
    u = UavPose(1, np.array([1, 2]), 0, 1.5, 40.0, 1.0)  # integer position and heading
    tv = TrackView(
        "T1", 0.0, np.array([3, 4]), np.zeros(2), np.eye(4), np.zeros(1), np.zeros((1, 2)),
        np.zeros((1, 2)),
    )  # fmt: skip
    snap = Snapshot(0, 0.0, 1.0, (tv,), (u,), WorldMap(10, 10, []), alg)
    assert snap.uav_positions_m().dtype == np.float64
    assert snap.uav_headings_rad().dtype == np.float64
    assert snap.track_positions_m().dtype == np.float64


def test_a_target_without_samples_is_skipped_not_the_end():
    h = TrackHistory(("A", "B", "C"), 2.5, 0.5)
    h.append("B", 1.0, np.array([1.0, 2.0, 0.0, 0.0]), np.eye(4))
    h.append("C", 1.0, np.array([3.0, 4.0, 0.0, 0.0]), np.eye(4))
    assert [v.target_id for v in h.views()] == ["B", "C"]


def test_the_history_keeps_its_own_copy_of_the_covariance():
    """A caller that reuses its covariance array after appending (a filter updating in place)
    must not change what the history holds."""
    history = TrackHistory(("T1",), 2.5, 0.1)
    cov = np.diag([4.0, 4.0, 1.0, 1.0])
    history.append("T1", 0.0, np.array([1.0, 2.0, 0.5, 0.0]), cov)
    cov[0, 0] = 99.0
    (view,) = history.views()
    assert view.covariance[0, 0] == 4.0
