"""The run figures carry a legend entry for every mark they draw, and a run without loss draws
its cumulative line on the axis."""

from __future__ import annotations

import pytest

from planner.config import scenario_from_mapping
from planner.sim.baselines import PassivePolicy
from planner.sim.simulator import Simulator
from uavtrack import plots


@pytest.fixture
def kept(monkeypatch):
    """The figures the plot functions close, kept open to be looked at."""
    close = plots.plt.close
    figures = []
    monkeypatch.setattr(plots.plt, "close", figures.append)
    yield figures
    for fig in figures:
        close(fig)


def _legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


@pytest.fixture
def record(small_mapping):
    small_mapping["time"]["steps"] = 12
    return Simulator(scenario_from_mapping(small_mapping, "small")).run(PassivePolicy(), 0)


def test_every_mark_of_the_map_figures_is_in_a_legend(record, kept, tmp_path):
    plots.plot_targets(record, tmp_path / "t.png")
    plots.plot_trajectories(record, tmp_path / "j.png")
    targets, paths = kept
    assert {"ground station", "true path", "station estimates", "fused estimate", "start",
            "end", "T1: station estimates", "T1: fused estimate"} <= set(_legend_texts(targets))  # fmt: skip
    err = targets.axes[1]
    assert err.get_ylabel() == "position error (m)" and err.get_xlabel() == "time (s)"
    texts = set(_legend_texts(paths))
    assert {"U1 path", "U2 path", "T1 path (target)", "start", "end"} <= texts
    assert any(t.startswith("sensing disc at t = 0, ") for t in texts)


def test_the_tracking_loss_figure_has_a_legend_and_starts_its_axis_at_zero(record, kept,
                                                                          tmp_path):  # fmt: skip
    plots.plot_tracking_loss(record, tmp_path / "l.png")
    (fig,) = kept
    assert _legend_texts(fig) == ["lost at this step", "tracking loss so far"]
    from planner.sim.metrics import tracking_loss

    total = int(tracking_loss(record.sensing)[0])
    low, high = fig.axes[1].get_ylim()
    # From 0 to just above the run's loss (at least 1: a run without loss draws its line on
    # the axis, not in the middle of an empty range).
    assert low == 0.0 and max(1, total) <= high <= 1.06 * max(1, total)
