"""A picture of one team episode (matplotlib, Agg, no pyplot), in the manner of the single-ship episode picture.

:func:`plot_team_episode` draws a finished (or running) :class:`~sb3_colregs.teams.env.ColregsTeamEnv` episode
north-up (east x, north y, km, equal aspect): islands filled; the defended zone, the escape circle or the escorted
ship's route and destination; every track with its start ○ — blue team in blues, red team in reds, the escorted
ship green, neutrals grey — and at each team ship's last position a mark of its status (● active, ✕ captured,
✖ collided or aground, ▲ escaped; ◆ at the escorted ship's end, ☆ at a neutral's); capture circles around the
blue ships' last positions. The title gives the task, the sizes, the outcome for the learning team and why, the
time, and the learning team's COLREGs compliance towards the neutrals.

Each track is a line with a gid, so that tests and scripts can find it: ``track_<agent>`` for a team ship (e.g.
``track_defender_0``), ``track_escorted`` and ``track_neutral_<k>`` for the k-th neutral.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_team_episode", "save_team_episode_plot"]

BLUES: tuple[str, ...] = ("#08519c", "#3182bd", "#6baed6", "#2171b5", "#4292c6", "#9ecae1")
REDS: tuple[str, ...] = ("#a50f15", "#de2d26", "#fb6a4a", "#cb181d", "#ef3b2c", "#fc9272")
_STATUS_MARK = {"active": "o", "captured": "x", "collided": "X", "grounded": "X", "out_of_area": "X",
                "escaped": "^"}


def plot_team_episode(env: Any, title: str | None = None, heading: str | None = None) -> Figure:
    """Draw the env's present episode (module docstring).

    :param env: a :class:`~sb3_colregs.teams.env.ColregsTeamEnv` after ``reset`` (usually at the episode's end).
    :param title: replaces the default title.
    :param heading: a first title line above the default title (e.g. who played whom, the seed and episode).
    :return: the figure (Agg canvas attached; ``fig.savefig`` works).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle
    from matplotlib.patches import Polygon as MplPolygon

    world, layout = env.world, env.layout
    if world is None or layout is None:
        raise RuntimeError("plot_team_episode: call env.reset() first")
    traj = world.trajectory()
    pos = traj.position / 1000.0  # (T, N, 2) km, (north, east)
    fig = Figure(figsize=(8.0, 8.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for poly in world.chart.islands:
        xy = np.asarray(poly.exterior.coords) / 1000.0
        ax.add_patch(MplPolygon(xy[:, ::-1], closed=True, facecolor="#d9c89e", edgecolor="#8c7a4b", zorder=1))
    if layout.zone_centre is not None:
        c = layout.zone_centre / 1000.0
        ax.add_patch(Circle((c[1], c[0]), float(layout.zone_radius) / 1000.0, facecolor="#fee0d2", edgecolor="#cb181d",
                            alpha=0.6, zorder=1, label="defended zone"))
    if layout.escape_centre is not None:
        c = layout.escape_centre / 1000.0
        ax.add_patch(Circle((c[1], c[0]), float(layout.escape_radius) / 1000.0, fill=False, edgecolor="#636363",
                            linestyle="--", zorder=1, label="escape circle"))
    if layout.escorted is not None:
        e = layout.escorted
        g = layout.escorted_goal / 1000.0
        ax.plot([pos[0, e, 1], g[1]], [pos[0, e, 0], g[0]], ls=":", color="#31a354", lw=1.0, zorder=2)
        ax.plot(g[1], g[0], marker="*", ms=14, color="#31a354", zorder=4, ls="none", label="destination")
    names = list(env.side_agents["blue"]) + list(env.side_agents["red"])
    status = env.status
    for k, r in enumerate(layout.neutrals):
        ax.plot(pos[:, r, 1], pos[:, r, 0], color="#969696", lw=1.0, zorder=2,
                label="neutral" if r == layout.neutrals[0] else None, gid=f"track_neutral_{k}")
        ax.plot(pos[0, r, 1], pos[0, r, 0], "o", mfc="none", color="#969696", zorder=3)
        ax.plot(pos[-1, r, 1], pos[-1, r, 0], "*", color="#969696", ms=8, zorder=3)
    if layout.escorted is not None:
        e = layout.escorted
        ax.plot(pos[:, e, 1], pos[:, e, 0], color="#31a354", lw=2.0, zorder=3, label="escorted", gid="track_escorted")
        ax.plot(pos[0, e, 1], pos[0, e, 0], "o", mfc="none", color="#31a354", zorder=3)
        ax.plot(pos[-1, e, 1], pos[-1, e, 0], "D", color="#31a354", ms=6, zorder=4)
    for r in layout.team_rows:
        blue = r < layout.n_blue
        colour = (BLUES if blue else REDS)[(r if blue else r - layout.n_blue) % 6]
        name = names[r]
        st = status[name]
        ax.plot(pos[:, r, 1], pos[:, r, 0], color=colour, lw=1.6, zorder=3, label=f"{name} ({st})",
                gid=f"track_{name}")
        ax.plot(pos[0, r, 1], pos[0, r, 0], "o", mfc="none", color=colour, zorder=4)
        ax.plot(pos[-1, r, 1], pos[-1, r, 0], _STATUS_MARK.get(st, "o"), color=colour, ms=9, zorder=5)
        if blue and st == "active":
            ax.add_patch(Circle((pos[-1, r, 1], pos[-1, r, 0]), env.config.capture_radius / 1000.0, fill=False,
                                edgecolor=colour, lw=0.8, alpha=0.7, zorder=2))
    if title is None:
        outcome = env.outcome() or "running"
        reason = f" ({env.reason})" if env.reason else ""
        m = env.episode_metrics()
        comp = (f"{m.n_compliant}/{m.n_encounters} compliant encounters with neutrals" if m.n_encounters
                else "no encounter with neutrals")
        title = (f"{env.task} {layout.n_blue} v {layout.n_red}, {env.learning_team} learning: {outcome}{reason}\n"
                 f"t = {world.time:.0f} s, {comp}")
        if heading:
            title = f"{heading}\n{title}"
    ax.set_title(title, fontsize=10)
    n0, n1, e0, e1 = (a / 1000.0 for a in world.chart.area)
    ax.set_xlim(e0, e1)
    ax.set_ylim(n0, n1)
    ax.set_aspect("equal")
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    return fig


def save_team_episode_plot(path: str | Path, env: Any, **kwargs: Any) -> Path:
    """Draw the episode (:func:`plot_team_episode`) and write it as a PNG; missing folders are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plot_team_episode(env, **kwargs)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path
