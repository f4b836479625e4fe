"""Figures of scenarios, plans and convergence. Every function returns its Axes and never shows.

matplotlib is imported only here (and only when a function is called).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from .result import PlanResult
from .scenario import Scenario
from .geometry.occupancy import OccupancyGrid
from .world import Circle, Polygon

__all__ = ["plot_scenario", "plot_result", "plot_convergence", "new_axes"]


def new_axes(figsize=(6.0, 6.0)):
    """A fresh figure and axes (matplotlib falls back to Agg where there is no display)."""
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=figsize)


def plot_scenario(scenario: Scenario, ax=None, *, show_clearance: bool = True):
    """Draw bounds, obstacles (to scale, equal aspect), the clearance margin, start and goal, and
    arrows along the start and goal headings where they are set."""
    import matplotlib.patches as mpatches

    if ax is None:
        _, ax = new_axes()
    x0, y0, x1, y1 = scenario.world.bounds
    ax.add_patch(mpatches.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="black", lw=1.2))
    c = scenario.clearance
    for k, obs in enumerate(scenario.world.obstacles):
        label = "obstacle" if k == 0 else None
        if isinstance(obs, Circle):
            ax.add_patch(mpatches.Circle(obs.center, obs.radius, fc="0.55", ec="0.25", label=label))
        elif isinstance(obs, Polygon):
            ax.add_patch(mpatches.Polygon(np.asarray(obs.vertices), closed=True, fc="0.55", ec="0.25", label=label))
        elif isinstance(obs, OccupancyGrid):
            gx0, gy0, gx1, gy1 = obs.extent
            cells = np.ma.masked_where(~obs.occupied, np.ones(obs.occupied.shape))
            ax.imshow(cells, origin="lower", extent=(gx0, gx1, gy0, gy1), cmap="gray", vmin=0, vmax=1.8,
                      interpolation="nearest", zorder=1)
            if label:  # a legend entry for the cells (an empty rectangle carries it)
                ax.add_patch(mpatches.Rectangle((gx0, gy0), 0, 0, fc="0.55", label=label))
    if show_clearance and c > 0 and scenario.world.obstacles:
        _draw_clearance(ax, scenario)
    ax.plot(*scenario.start, "o", color="tab:green", ms=8, label="start", zorder=5)
    ax.plot(*scenario.goal, "*", color="tab:red", ms=13, label="goal", zorder=5)
    _draw_headings(ax, scenario)
    pad = 0.02 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(scenario.name)
    return ax


def _draw_headings(ax, scenario: Scenario) -> None:
    """Arrows along the start and goal headings (where set), 4 % of the world's size long."""
    x0, y0, x1, y1 = scenario.world.bounds
    length = 0.04 * max(x1 - x0, y1 - y0)
    for point, heading, color, name in ((scenario.start, scenario.start_heading, "tab:green", "start heading"),
                                        (scenario.goal, scenario.goal_heading, "tab:red", "goal heading")):
        if heading is None:
            continue
        ax.quiver([point[0]], [point[1]], [length * np.cos(heading)], [length * np.sin(heading)],
                  angles="xy", scale_units="xy", scale=1.0, color=color, width=0.004, headwidth=4, headlength=5,
                  headaxislength=4.5, zorder=6, label=name)


def _draw_clearance(ax, scenario: Scenario) -> None:
    """The clearance boundary: dashed grown circles, and the ``sd = clearance`` contour for polygons."""
    import matplotlib.patches as mpatches

    c = scenario.clearance
    first = True
    for obs in scenario.world.obstacles:
        if isinstance(obs, Circle):
            ax.add_patch(mpatches.Circle(obs.center, obs.radius + c, fill=False, ls="--", ec="0.4", lw=0.8,
                                         label="clearance" if first else None))
            first = False
    for poly in scenario.world.polygons:
        v = np.asarray(poly.vertices)
        lo, hi = v.min(axis=0) - 2 * c, v.max(axis=0) + 2 * c
        xs = np.linspace(lo[0], hi[0], 160)
        ys = np.linspace(lo[1], hi[1], 160)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1)
        ax.contour(xs, ys, poly.signed_distance(grid), levels=[c], colors="0.4", linestyles="--", linewidths=0.8)


def plot_result(result: PlanResult, scenario: Scenario | None = None, ax=None, *, show_control: bool = True,
                label: str | None = None, color=None):
    """Draw a plan's path (and its control polygon) over the scenario.

    Parameters
    ----------
    result : PlanResult
    scenario : Scenario, optional
        Drawn underneath when given.
    show_control : bool
        Draw the B-spline's control polygon.
    """
    if ax is None:
        _, ax = new_axes()
    if scenario is not None:
        plot_scenario(scenario, ax)
    path = np.asarray(result.path)
    text = label or f"{result.method}: {result.length:.3f} m ({'certified' if result.feasible else result.status.value})"
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-", lw=2.0, color=color, label=text, zorder=4)
    if show_control and result.curve is not None:
        cp = np.asarray(result.curve.control_points)
        ax.plot(cp[:, 0], cp[:, 1], "--o", lw=0.8, ms=3.5, color="tab:purple", alpha=0.8,
                label=f"control polygon ({len(cp)} points)", zorder=3)
    ax.legend(loc="best", fontsize=8)
    return ax


def plot_convergence(results: PlanResult | Sequence[PlanResult] | Iterable[float], ax=None, *, labels=None,
                     log: bool = True):
    """Best cost against iteration (the seed's Fig. 1.2) for one or more PSO runs."""
    if ax is None:
        _, ax = new_axes((6.4, 4.0))
    if isinstance(results, PlanResult):
        results = [results]
    results = list(results)
    if results and not isinstance(results[0], PlanResult):
        results = [np.asarray(results, dtype=float)]
    for k, r in enumerate(results):
        if isinstance(r, PlanResult):
            hist = r.history.get("best_cost") or r.stages.get("pso", r).history.get("best_cost", [])
            name = r.method if labels is None else labels[k]
        else:
            hist, name = r, (None if labels is None else labels[k])
        ax.plot(np.arange(1, len(hist) + 1), hist, label=name)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best cost [m]")
    ax.set_title("PSO convergence")
    ax.grid(True, alpha=0.3)
    if any(line.get_label() and not line.get_label().startswith("_") for line in ax.get_lines()):
        ax.legend(fontsize=8)
    return ax
