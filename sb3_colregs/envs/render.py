"""Matplotlib rendering of a ColregsNav episode (only ever called from ``env.render()``).

``rgb_array`` draws into an off-screen Agg canvas and returns an (H, W, 3) uint8 frame; ``human`` shows the
same figure in an interactive matplotlib window. The figure is created lazily on the first call, so an env
that is never rendered never imports pyplot or touches a canvas.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_COLORS = ("tab:blue", "tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def _hull(position: np.ndarray, heading: float, length: float) -> np.ndarray:
    """A ship-shaped triangle in (east, north) plot coordinates, bow along the heading."""
    c, s = np.cos(heading), np.sin(heading)
    fwd, stb = np.array([c, s]), np.array([-s, c])
    pts = np.stack([position + 0.6 * length * fwd, position - 0.4 * length * fwd + 0.25 * length * stb,
                    position - 0.4 * length * fwd - 0.25 * length * stb])
    return pts[:, ::-1]


class Renderer:
    """Draws islands, the global route, vessel tracks and hulls with headings.

    :param mode: ``"rgb_array"`` or ``"human"``.
    :param size_px: frame width and height in pixels.
    """

    def __init__(self, mode: str, size_px: int = 600) -> None:
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"render_mode must be 'rgb_array' or 'human', got {mode!r}")
        self.mode = mode
        self.size_px = size_px
        self._fig: Any = None
        self._ax: Any = None

    def _setup(self) -> None:
        if self.mode == "human":
            import matplotlib.pyplot as plt

            self._fig, self._ax = plt.subplots(figsize=(self.size_px / 100, self.size_px / 100), dpi=100)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._fig = Figure(figsize=(self.size_px / 100, self.size_px / 100), dpi=100)
            FigureCanvasAgg(self._fig)
            self._ax = self._fig.add_subplot(1, 1, 1)

    def draw(
        self,
        *,
        area: tuple[float, float, float, float],
        islands: list[Any],
        route: np.ndarray | None,
        goal: np.ndarray,
        tracks: np.ndarray,
        heading: np.ndarray,
        length: np.ndarray,
        title: str,
    ) -> np.ndarray | None:
        """Draw one frame.

        :param area: (north_min, north_max, east_min, east_max), m.
        :param islands: shapely polygons in (north, east).
        :param route: (k, 2) global route or None.
        :param goal: (2,) goal.
        :param tracks: (T, N, 2) positions so far (vessel 0 = own ship).
        :param heading: (N,) current headings.
        :param length: (N,) vessel lengths (hulls are drawn at least 1.5 % of the area wide to stay visible).
        :param title: figure title.
        :return: (H, W, 3) uint8 for ``rgb_array``, None for ``human``.
        """
        if self._fig is None:
            self._setup()
        ax = self._ax
        ax.clear()
        n0, n1, e0, e1 = area
        for poly in islands:
            north, east = poly.exterior.xy
            ax.fill(np.asarray(east), np.asarray(north), color="#c2b280", edgecolor="#7a6a40", linewidth=0.8)
        if route is not None and len(route):
            ax.plot(route[:, 1], route[:, 0], "--", color="0.4", linewidth=1.0, label="global route")
        ax.plot(goal[1], goal[0], marker="*", color="gold", markersize=14, markeredgecolor="k")
        min_len = 0.015 * max(n1 - n0, e1 - e0)
        for i in range(tracks.shape[1]):
            color = _COLORS[i % len(_COLORS)]
            ax.plot(tracks[:, i, 1], tracks[:, i, 0], color=color, linewidth=1.2)
            ax.fill(*_hull(tracks[-1, i], float(heading[i]), max(float(length[i]), min_len)).T, color=color)
        ax.set_xlim(e0, e1)
        ax.set_ylim(n0, n1)
        ax.set_aspect("equal")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.set_title(title, fontsize=9)
        if self.mode == "human":
            import matplotlib.pyplot as plt

            plt.pause(0.001)
            return None
        self._fig.canvas.draw()
        return np.asarray(self._fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Release the figure."""
        if self._fig is not None and self.mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None
        self._ax = None
