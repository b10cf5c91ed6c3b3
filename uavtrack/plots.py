"""PNG figures of one run, in the manner of the paper's Fig. 7 (and Fig. 8 for two targets).

- ``*_targets.png`` (Fig. 7a): true target paths, each station's Kalman estimate, the fused track,
  obstacles and ground stations;
- ``*_trajectories.png`` (Fig. 7b/7f): UAV paths with sensing circles at a few instants;
- ``*_sensing.png`` (Fig. 7d): sensing performance D_it of each UAV over the steps;
- ``*_tracking_loss.png`` (Fig. 7e/7g): lost steps and cumulative tracking loss per target.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch, Polygon  # noqa: E402

from planner.sim.metrics import lost_steps  # noqa: E402
from planner.sim.simulator import RunRecord  # noqa: E402

_UAV_COLOURS = [
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "tab:gray",
]


def _arena(ax: plt.Axes, record: RunRecord) -> None:
    sc = record.scenario
    for o in sc.obstacles:
        ax.add_patch(Polygon(o.vertices_m, closed=True, facecolor="0.75", edgecolor="k", lw=1.0))
    gs = np.array([g.position_m for g in sc.ground_stations])
    ax.plot(gs[:, 0], gs[:, 1], "ks", ms=7, label="ground station")
    ax.set_xlim(0, sc.arena.width_m)
    ax.set_ylim(0, sc.arena.height_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _start_end_handles() -> list[Line2D]:
    return [
        Line2D([], [], ls="", marker="o", mfc="none", mec="k", ms=7, label="start"),
        Line2D([], [], ls="", marker="^", color="k", ms=7, label="end"),
    ]


def plot_targets(record: RunRecord, path: Path) -> None:
    """Left: the map (true paths under the estimates, so both show). Right: each estimate's
    distance from the truth over time, where the station estimates and the fused one differ."""
    fig, (ax, err) = plt.subplots(
        1, 2, figsize=(10.5, 6.4), gridspec_kw={"width_ratios": [1.0, 1.25]}
    )
    _arena(ax, record)
    t = record.physics_time_s
    z = record.station_position_m.shape[1]
    for i, tid in enumerate(record.target_ids):
        truth = record.target_position_m[:, i]
        ax.plot(truth[:, 0], truth[:, 1], color="0.6", lw=3.0, zorder=1,
                label="true path" if i == 0 else None)  # fmt: skip
        for j in range(z):
            est = record.station_position_m[:, j, i]
            ax.plot(est[:, 0], est[:, 1], color="tab:blue", lw=0.6, alpha=0.7, zorder=2,
                    label="station estimates" if (i, j) == (0, 0) else None)  # fmt: skip
            err.plot(t, np.linalg.norm(est - truth, axis=1), color="tab:blue", lw=0.6,
                     alpha=0.6, ls="-" if i == 0 else ":",
                     label=f"{tid}: station estimates" if j == 0 else None)  # fmt: skip
        fused = record.fused_state[:, i, :2]
        ax.plot(fused[:, 0], fused[:, 1], "k--", lw=1.0, zorder=3,
                label="fused estimate" if i == 0 else None)  # fmt: skip
        err.plot(t, np.linalg.norm(fused - truth, axis=1), color="k", lw=1.3,
                 ls="-" if i == 0 else ":", label=f"{tid}: fused estimate")  # fmt: skip
        ax.plot(*truth[0], "ko", mfc="none", ms=8, zorder=4)
        ax.plot(*truth[-1], "k^", ms=8, zorder=4)
        ax.annotate(tid, truth[0], textcoords="offset points", xytext=(6, 6))
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _start_end_handles(), loc="upper right", fontsize=7)
    ax.set_title("paths: truth, station and fused estimates", fontsize=9)
    err.set_xlabel("time (s)")
    err.set_ylabel("position error (m)")
    err.set_ylim(bottom=0)
    err.set_title("distance of each estimate from the true position", fontsize=9)
    err.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{record.scenario.name}: target estimates, {record.policy} (seed {record.seed})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_trajectories(record: RunRecord, path: Path, instants: int = 3) -> None:
    """UAV paths and target paths; the sensing discs at ``instants`` times only (first, middle,
    last), faint, so that the paths stay readable."""
    fig, ax = plt.subplots(figsize=(6.4, 7.2))
    _arena(ax, record)
    total = len(record.physics_time_s)
    marks = np.linspace(0, total - 1, instants).astype(int)
    for j, uid in enumerate(record.uav_ids):
        c = _UAV_COLOURS[j % len(_UAV_COLOURS)]
        p = record.uav_position_m[:, j]
        ax.plot(p[:, 0], p[:, 1], color=c, lw=1.2, label=f"U{uid} path")
        ax.plot(*p[0], "o", color=c, mfc="none", ms=7)
        ax.plot(*p[-1], "^", color=c, ms=7)
        r = record.scenario.uavs[j].sensing_radius_m
        for k in marks:
            ax.add_patch(Circle(p[k], r, fill=False, color=c, lw=0.5, alpha=0.35, ls=":"))
    styles = ["-", "--", "-.", ":"]
    for i, tid in enumerate(record.target_ids):
        truth = record.target_position_m[:, i]
        ax.plot(truth[:, 0], truth[:, 1], color="k", ls=styles[i % len(styles)], lw=1.6,
                label=f"{tid} path (target)")  # fmt: skip
        ax.plot(*truth[0], "ko", mfc="none", ms=8)
        ax.plot(*truth[-1], "k^", ms=8)
        for k in marks:
            ax.plot(*truth[k], "k.", ms=6)
    when = ", ".join(f"{record.physics_time_s[k]:.0f}" for k in marks)
    handles, _ = ax.get_legend_handles_labels()
    handles += _start_end_handles() + [
        Line2D([], [], ls=":", color="0.3", lw=0.8, label=f"sensing disc at t = {when} s"),
        Line2D([], [], ls="", marker=".", color="k", ms=6, label=f"target at t = {when} s"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    ax.set_title(f"{record.scenario.name}: {record.policy} paths (seed {record.seed})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")  # the legend beside the map included
    plt.close(fig)


def plot_sensing(record: RunRecord, path: Path) -> None:
    m = len(record.target_ids)
    fig, axes = plt.subplots(m, 1, figsize=(7, 2.6 * m), squeeze=False, sharex=True)
    steps = np.arange(1, record.sensing.shape[0] + 1)
    for i, tid in enumerate(record.target_ids):
        ax = axes[i, 0]
        for j, uid in enumerate(record.uav_ids):
            ax.plot(
                steps, record.sensing[:, j, i], color=_UAV_COLOURS[j % 10], lw=1.0, label=f"U{uid}"
            )
        ax.set_ylabel(f"D_i,{tid}")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(loc="upper right", fontsize=7, ncol=len(record.uav_ids))
    axes[-1, 0].set_xlabel("step")
    axes[0, 0].set_title(f"{record.scenario.name}: sensing performance, {record.policy}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_tracking_loss(record: RunRecord, path: Path) -> None:
    """Per target: the steps at whose end no UAV senses it (shaded) and the loss so far."""
    lost = lost_steps(record.sensing)
    m = len(record.target_ids)
    fig, axes = plt.subplots(m, 1, figsize=(7, 2.6 * m), squeeze=False, sharex=True)
    steps = np.arange(1, lost.shape[0] + 1)
    for i, tid in enumerate(record.target_ids):
        ax = axes[i, 0]
        shade = ax.fill_between(steps, 0, lost[:, i].astype(float), step="mid",
                                color="tab:red", alpha=0.35, label="lost at this step")  # fmt: skip
        ax.set_ylim(0, 1.05)
        ax.set_yticks([0, 1], ["kept", "lost"])
        ax2 = ax.twinx()
        total = np.cumsum(lost[:, i])
        (line,) = ax2.plot(steps, total, "k-", lw=1.2, label="tracking loss so far")
        # A run without loss draws its line on the axis, not in the middle of an empty range.
        ax2.set_ylim(0, max(1.0, float(total[-1]) if len(total) else 1.0) * 1.05)
        ax2.set_ylabel("lost steps so far")
        ax.legend(handles=[shade, line], loc="upper left", fontsize=7)
        ax.set_title(
            f"{tid}: tracking loss {int(lost[:, i].sum())} of {len(steps)} steps", fontsize=9
        )
    axes[-1, 0].set_xlabel("decision step")
    fig.suptitle(f"{record.scenario.name}: tracking loss, {record.policy} (seed {record.seed})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_run_plots(record: RunRecord, directory: Path) -> list[Path]:
    """Write the four figures of one run; returns their paths."""
    directory.mkdir(parents=True, exist_ok=True)
    stem = f"{record.scenario.name}_{record.policy}_seed{record.seed}"
    paths = []
    for suffix, fn in (
        ("targets", plot_targets),
        ("trajectories", plot_trajectories),
        ("sensing", plot_sensing),
        ("tracking_loss", plot_tracking_loss),
    ):
        path = directory / f"{stem}_{suffix}.png"
        fn(record, path)
        paths.append(path)
    return paths


def plot_partition(
    scenario_name: str,
    time_s: float,
    pm: object,
    labels: np.ndarray,
    eco_mask: np.ndarray,
    positions_m: np.ndarray,
    headings_rad: np.ndarray,
    uav_ids: tuple[int, ...],
    sensing_radius_m: np.ndarray,
    reach_radius_m: np.ndarray,
    obstacles: list[np.ndarray],
    target_positions_m: np.ndarray,
    paths: list[tuple[np.ndarray, float]],
    plans: tuple[object, ...],
    path: Path,
) -> None:
    """The MDA-Voronoi diagram (eq. 16) with obstacles, inflated hulls, UAVs and headings, sensing
    and maximum reachable circles (eq. 17-18), extreme coverage holes (Def. 4), predicted paths
    and virtual tracking points (Def. 6)."""
    from matplotlib.colors import ListedColormap

    nx, ny = pm.nx, pm.ny  # type: ignore[attr-defined]
    width = pm.world.width_m  # type: ignore[attr-defined]
    height = pm.world.height_m  # type: ignore[attr-defined]
    n = len(positions_m)
    grid = labels.reshape(ny, nx).astype(float)
    grid[grid < 0] = np.nan
    fig, ax = plt.subplots(figsize=(5.6, 9.4))
    pastel = ListedColormap(
        [matplotlib.colors.to_rgba(_UAV_COLOURS[i % 10], 0.22) for i in range(n)]
    )
    ax.imshow(
        grid,
        origin="lower",
        extent=(0, width, 0, height),
        cmap=pastel,
        vmin=-0.5,
        vmax=n - 0.5,
        interpolation="nearest",
    )
    ax.contour(
        np.linspace(0, width, nx),
        np.linspace(0, height, ny),
        labels.reshape(ny, nx),
        levels=np.arange(-0.5, n),
        colors="k",
        linewidths=0.6,
    )
    eco = np.where(eco_mask.reshape(ny, nx), 1.0, np.nan)
    ax.imshow(
        eco,
        origin="lower",
        extent=(0, width, 0, height),
        cmap=ListedColormap(["0.35"]),
        alpha=0.25,
        interpolation="nearest",
    )
    for verts in obstacles:
        ax.add_patch(Polygon(verts, closed=True, facecolor="k", edgecolor="k"))
    for hull in pm.hulls:  # type: ignore[attr-defined]
        ax.add_patch(Polygon(hull.vertices_m, closed=True, fill=False, ec="k", ls="--", lw=0.7))
    state_colour = {"green": "tab:green", "red": "tab:red", "yellow": "gold"}
    for i in range(n):
        c = _UAV_COLOURS[i % 10]
        p = positions_m[i]
        plan = plans[i] if i < len(plans) else None
        face = state_colour.get(getattr(plan, "state", ""), c)
        ax.plot(*p, "o", ms=8, mfc=face, mec="k")
        ax.annotate(f"U{uav_ids[i]}", p, textcoords="offset points", xytext=(6, -12), fontsize=8)
        ax.arrow(
            p[0],
            p[1],
            14 * np.cos(headings_rad[i]),
            14 * np.sin(headings_rad[i]),
            head_width=4,
            color="k",
            length_includes_head=True,
        )
        ax.add_patch(Circle(p, sensing_radius_m[i], fill=False, color=c, lw=1.2))
        ax.add_patch(Circle(p, reach_radius_m[i], fill=False, color=c, lw=0.8, ls="--"))
        if plan is not None:
            vp = plan.virtual_point_m
            ax.plot(*vp, "x", color=c, ms=8, mew=2)
    for pts, prob in paths:
        ax.plot(pts[:, 0], pts[:, 1], "-", color="k", lw=0.6 + 2.0 * prob)
    if len(target_positions_m):
        ax.plot(target_positions_m[:, 0], target_positions_m[:, 1], "k*", ms=12)
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scenario_name}: MDA-Voronoi at t = {time_s:g} s", fontsize=10)
    marks = [
        Patch(facecolor=matplotlib.colors.to_rgba(_UAV_COLOURS[0], 0.22), edgecolor="k", lw=0.6,
              label="region of a UAV (its colour)"),
        Patch(facecolor="0.35", alpha=0.25, label="coverage hole (Def. 4)"),
        Patch(facecolor="k", label="obstacle"),
        Line2D([], [], color="k", ls="--", lw=0.7, label="obstacle + d_min (hull)"),
        Line2D([], [], color="0.3", lw=1.2, label="sensing radius r"),
        Line2D([], [], color="0.3", lw=0.8, ls="--", label="max. reachable radius (eq. 18)"),
        Line2D([], [], ls="", marker="o", mfc="tab:green", mec="k", ms=7,
               label="UAV sensing a target"),
        Line2D([], [], ls="", marker="o", mfc="tab:red", mec="k", ms=7,
               label="UAV tracking, not sensing"),
        Line2D([], [], ls="", marker="o", mfc="gold", mec="k", ms=7, label="UAV not involved"),
        Line2D([], [], ls="", marker="x", color="0.3", ms=7, mew=2,
               label="virtual tracking point (Def. 6)"),
        Line2D([], [], color="k", lw=1.5, label="predicted path (width: probability)"),
        Line2D([], [], ls="", marker="*", color="k", ms=10, label="target"),
    ]  # fmt: skip
    ax.legend(handles=marks, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2,
              fontsize=7, frameon=False)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def plot_q_curve(average_q: tuple[float, ...] | list[float], title: str, path: Path) -> None:
    """The average Q value per learning cycle (the paper's Fig. 7c / 8c)."""
    fig, ax = plt.subplots(figsize=(6, 3.2))
    cycles = np.arange(1, len(average_q) + 1)
    ax.plot(cycles, average_q, color="tab:blue", lw=1.0)
    ax.set_xlabel("learning cycle")
    ax.set_ylabel("average Q")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
