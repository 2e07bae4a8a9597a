"""Figures: the cell lattice and a strategic plan over it, in the style of the paper's Fig. 6;
flown trajectories as the paper's Fig. 5, still (PNG) or animated (GIF).

matplotlib with the non-interactive Agg backend, so figures render on a machine with no screen;
the GIF through matplotlib's animation with its Pillow writer.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.patches import Polygon  # noqa: E402

from aamverify.airspace import HexLattice  # noqa: E402
from aamverify.scenarios import Scenario  # noqa: E402
from aamverify.strategic.plan import Plan  # noqa: E402

__all__ = ["AIRCRAFT_COLOURS", "GIF_FPS", "GIF_FRAME_S", "GIF_PIXELS", "animate_trajectories",
           "draw_lattice", "gif_frame_steps", "plot_plan", "plot_trajectories"]

#: The paper's aircraft colours: V0 red, V1 green, V2 blue, V3 magenta, then more.
AIRCRAFT_COLOURS = ("tab:red", "tab:green", "tab:blue", "m", "tab:orange", "tab:cyan",
                    "tab:brown", "tab:olive")


def draw_lattice(ax, lattice: HexLattice, label_cells: bool = True) -> None:
    """Cell hexagons with their ids, and the excursion disc, on a matplotlib axis (metres)."""
    for c in range(lattice.n_cells):
        ax.add_patch(Polygon(lattice.polygon(c), closed=True, fill=False, lw=0.6,
                             ec="0.6", zorder=1))
        if label_cells:
            x, y = lattice.centroid(c)
            ax.text(x + 0.18 * lattice.spacing, y - 0.3 * lattice.spacing, str(c), fontsize=7,
                    color="0.45", ha="center", va="center", zorder=2)
    ax.add_patch(plt.Circle((0, 0), lattice.excursion_radius, fill=False, ls=":", lw=0.8,
                            ec="0.5", zorder=1))
    r = lattice.excursion_radius * 1.05
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.set_xlabel("x East (m)")
    ax.set_ylabel("y North (m)")


def plot_plan(lattice: HexLattice, scenario: Scenario, plan: Plan, out: str | Path,
              title: str = "", cell_time_s: float | None = None) -> Path:
    """Draw each aircraft's cell path through the centroids, origins as circles, destinations
    as crosses, and write a PNG."""
    fig, ax = plt.subplots(figsize=(7.5, 7.5), dpi=110)
    draw_lattice(ax, lattice)
    for i, (path, m) in enumerate(zip(plan.paths, scenario.missions, strict=True)):
        colour = AIRCRAFT_COLOURS[i % len(AIRCRAFT_COLOURS)]
        pts = lattice.centroids[list(path)]
        flight = f"{len(path) - 1} cells"
        if cell_time_s is not None:
            flight += f", {(len(path) - 1) * cell_time_s:.0f} s"
        ax.plot(pts[:, 0], pts[:, 1], "-", color=colour, lw=2, alpha=0.85, zorder=3,
                label=f"V{i} {m.origin}→{m.destination} ({flight})")
        ax.plot(*pts[0], "o", ms=9, mfc="none", mec=colour, mew=2, zorder=4)
        ax.plot(*pts[-1], "x", ms=10, color=colour, mew=2.5, zorder=4)
        # slot numbers beside the centroids, each aircraft on its own side so they never overlap
        dx, dy = np.sin(np.radians(90 * i + 45)), np.cos(np.radians(90 * i + 45))
        for t, (x, y) in enumerate(pts[1:-1], start=1):
            ax.text(x + 0.14 * lattice.spacing * dx, y + 0.14 * lattice.spacing * dy, f"{t}",
                    color=colour, fontsize=7, ha="center", va="center", zorder=5)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    ax.set_title(title or "strategic plan", fontsize=10)
    out = Path(out)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_trajectories(lattice: HexLattice, scenario: Scenario, traj, metrics, out: str | Path,
                      title: str = "", cell_paths=None, marks=None,
                      marks_label: str = "") -> Path:
    """The paper's Fig. 5: each aircraft's flown track in its colour over the cells, origins as
    circles, destinations as crosses, each aircraft's CPA as a dashed line between two stars.
    ``cell_paths`` (one cell sequence per aircraft) adds the centroid paths, dotted (Figs 6, 7);
    ``marks`` (a ``(K+1, n)`` bool array over the decision instants) dots the instants it
    flags, e.g. the recovery sets' obeyed DAA alerts (``marks_label`` in the legend)."""
    _, xy = traj.dense(4)
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    draw_lattice(ax, lattice)
    c = lattice.centroids
    for i, path in enumerate(cell_paths or ()):
        pts = c[list(path)]
        ax.plot(pts[:, 0], pts[:, 1], ":", color=AIRCRAFT_COLOURS[i % len(AIRCRAFT_COLOURS)],
                lw=1.0, alpha=0.6, zorder=2)
    for i, m in enumerate(scenario.missions):
        colour = AIRCRAFT_COLOURS[i % len(AIRCRAFT_COLOURS)]
        path = xy[:, i]
        path = path[np.isfinite(path[:, 0])]
        end = "arrived" if traj.arrived[i] else ("left" if traj.end_step[i] < traj.turn.shape[0]
                                                 else "timeout")
        ax.plot(path[:, 0], path[:, 1], "-", color=colour, lw=1.8, alpha=0.9, zorder=3,
                label=f"V{i} {m.origin}→{m.destination}: {traj.end_time_s[i]:.0f} s ({end}), "
                      f"extra {round(metrics.extra_m[i] / 1000, 1) + 0.0:.1f} km")
        ax.plot(*c[m.origin], "o", ms=10, mfc="none", mec=colour, mew=2, zorder=4)
        ax.plot(*c[m.destination], "x", ms=11, color=colour, mew=2.5, zorder=4)
        if marks is not None:
            k = np.flatnonzero(marks[:, i])
            ax.plot(traj.state[k, i, 0], traj.state[k, i, 1], ".", ms=3, color="k", alpha=0.5,
                    zorder=4)
    if marks is not None and marks.any():
        ax.plot([], [], ".", ms=5, color="k", alpha=0.5, label=marks_label or "marked")
    for i, cpa in enumerate(metrics.cpa):
        if cpa.other < 0:
            continue
        colour = AIRCRAFT_COLOURS[i % len(AIRCRAFT_COLOURS)]
        other = AIRCRAFT_COLOURS[cpa.other % len(AIRCRAFT_COLOURS)]
        (x0, y0), (x1, y1) = cpa.own_xy, cpa.other_xy
        ax.plot([x0, x1], [y0, y1], "--", color="k", lw=1.0, zorder=5)
        ax.plot(x0, y0, "*", ms=13, color=colour, mec="k", mew=0.5, zorder=6)
        ax.plot(x1, y1, "*", ms=13, color=other, mec="k", mew=0.5, zorder=6)
    ax.plot([], [], "--*", color="k", ms=9, lw=1.0, label="CPA of each aircraft (dashed)")
    ax.plot([], [], "o", ms=8, mfc="none", mec="0.3", label="origin")
    ax.plot([], [], "x", ms=8, color="0.3", label="destination")
    # fit the view to the cells and everything flown, whichever is larger
    finite = xy[np.isfinite(xy[..., 0])]
    r = max(lattice.excursion_radius * 1.05, float(np.abs(finite).max()) * 1.05)
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    hmd = metrics.hmd_m
    flags = [f for f, on in (("HMD VIOLATION", metrics.hmd_violation),
                             ("EXCURSION", metrics.excursion), ("TIMEOUT", metrics.timeout)) if on]
    sub = (f"actual HMD {hmd:.0f} m ({hmd / 1852:.2f} nmi), sampled {metrics.hmd_sampled_m:.0f} m"
           + (" — " + ", ".join(flags) if flags else ""))
    ax.set_title((title + "\n" if title else "") + sub, fontsize=10)
    out = Path(out)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


GIF_FRAME_S = 10.0
"""Simulated seconds between two frames of an animated GIF."""
GIF_FPS = 10
"""Frames per second of an animated GIF (so 100 s of flight play in one second)."""
GIF_PIXELS = 480
"""Width and height of an animated GIF's frames (px)."""


def gif_frame_steps(traj, frame_s: float = GIF_FRAME_S) -> np.ndarray:
    """The decision instants an animation draws: every ``frame_s`` of simulated time (at least
    every instant), and always the last one."""
    dt = traj.params.decision_period_s
    stride = max(1, int(round(frame_s / dt)))
    last = traj.state.shape[0] - 1
    steps = list(range(0, last + 1, stride))
    if steps[-1] != last:
        steps.append(last)
    return np.array(steps, dtype=np.int64)


def animate_trajectories(lattice: HexLattice, traj, out: str | Path, names=None,
                         title: str = "", cell_paths=None, frame_s: float = GIF_FRAME_S,
                         fps: int = GIF_FPS, pixels: int = GIF_PIXELS) -> Path:
    """An animated GIF of a flight over the cells: one frame per :func:`gif_frame_steps`
    instant, each aircraft in its colour as a dot at its position with its track flown so far
    behind it (absent before its departure or appearance and after its arrival), the simulated
    time and the least distance between two present aircraft in the title; ``cell_paths``
    dotted, as in the still picture. ``pixels`` square frames, ``fps`` frames per second."""
    n = traj.n_aircraft
    names = list(names) if names is not None else [f"V{i}" for i in range(n)]
    substeps = 4
    _, xy = traj.dense(substeps)
    steps = gif_frame_steps(traj, frame_s)
    dt = traj.params.decision_period_s
    dpi = 80
    fig, ax = plt.subplots(figsize=(pixels / dpi, pixels / dpi), dpi=dpi)
    draw_lattice(ax, lattice, label_cells=False)
    c = lattice.centroids
    for i, path in enumerate(cell_paths or ()):
        pts = c[list(path)]
        ax.plot(pts[:, 0], pts[:, 1], ":", color=AIRCRAFT_COLOURS[i % len(AIRCRAFT_COLOURS)],
                lw=0.8, alpha=0.6, zorder=2)
    trails, dots = [], []
    for i in range(n):
        colour = AIRCRAFT_COLOURS[i % len(AIRCRAFT_COLOURS)]
        (trail,) = ax.plot([], [], "-", color=colour, lw=1.4, alpha=0.85, zorder=3)
        (dot,) = ax.plot([], [], "o", ms=6, color=colour, mec="k", mew=0.5, zorder=4,
                         label=names[i])
        trails.append(trail)
        dots.append(dot)
    finite = xy[np.isfinite(xy[..., 0])]
    r = max(lattice.excursion_radius * 1.05, float(np.abs(finite).max()) * 1.05)
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
    ax.tick_params(labelsize=6)
    ax.xaxis.label.set_fontsize(7)
    ax.yaxis.label.set_fontsize(7)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.1, top=0.9)
    start, end = traj.start_step, traj.end_step

    def frame(q: int) -> list:
        k = int(steps[q])
        pos = []
        for i in range(n):
            trails[i].set_data(xy[: k * substeps + 1, i, 0], xy[: k * substeps + 1, i, 1])
            if start[i] <= k <= end[i]:
                x, y = traj.state[k, i, :2]
                dots[i].set_data([x], [y])
                pos.append((x, y))
            else:
                dots[i].set_data([], [])
        p = np.array(pos).reshape(-1, 2)
        d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        least = float(d[np.triu_indices(len(p), 1)].min()) if len(p) > 1 else math.inf
        sep = f", least separation {least:.0f} m" if math.isfinite(least) else ""
        ax.set_title(f"{title}\nt = {k * dt:.0f} s{sep}" if title else f"t = {k * dt:.0f} s{sep}",
                     fontsize=8)
        return trails + dots

    anim = FuncAnimation(fig, frame, frames=len(steps), blit=False)
    out = Path(out)
    anim.save(str(out), writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return out
