"""A picture per episode that shows why an encounter failed (matplotlib, Agg).

:func:`plot_episode` draws one episode north-up (east x, north y, km, equal aspect): islands filled, the route
dashed, the goal ✕, every ship's track with start ○ and end ☆ (own ship black and thick, targets in the
:data:`TARGET_COLOURS`), a red ✕ on the own ship's last position after a collision or grounding, and for each
encounter that :func:`~sb3_colregs.colregs.scoring.score_episode` scored:

* the target's track from the latch to its release (``t_start`` … ``t_end``) highlighted in the verdict colour;
* the CPA points, own ship ● and target ◆ at ``t_cpa`` (the sample of minimum true range), joined by a line;
* a label with the target (``T<index> <name>``), the role, the verdict with the failed rules (``Rule 8, Rule
  14, safety``) and the realised CPA range in m (:func:`encounter_label`), placed near its CPA where it covers
  neither the legend nor another label.

Compliant encounters are green, failed ones red (:data:`VERDICT_COLOURS`). The view is fitted to the tracks, the
route and the goal rather than to the whole scenario area: an encounter is a few hundred metres across, the area
ten kilometres.

:class:`EpisodePlotter` is the evaluation loop's hook (``python -m sb3_colregs.evaluate --episode-plots N``): it
pictures the first N episodes (optionally only those with a failed encounter) of each controller and seed as
they finish, so no trajectory is kept for it.

The figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``: they are rendered
by the Agg canvas, never registered in pyplot's global figure list, and need no closing.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter
from sb3_colregs.colregs.scoring import EncounterResult, EpisodeCompliance, score_episode
from sb3_colregs.colregs.trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Annotation

__all__ = ["ROLE_LABELS", "TARGET_COLOURS", "VERDICT_COLOURS", "EpisodePlotter", "cpa_index", "encounter_label",
           "episode_plot_name", "plot_episode", "rule_label", "save_episode_plot"]

#: How each role reads in a label.
ROLE_LABELS: dict[Encounter, str] = {
    Encounter.NONE: "no role",
    Encounter.HEAD_ON: "head-on",
    Encounter.CROSSING_GIVE_WAY: "crossing give-way",
    Encounter.CROSSING_STAND_ON: "crossing stand-on",
    Encounter.OVERTAKING_GIVE_WAY: "overtaking (give-way)",
    Encounter.OVERTAKEN_STAND_ON: "overtaken (stand-on)",
}
#: Colour of an encounter's CPA marks, label and highlighted track, by verdict (True = compliant).
VERDICT_COLOURS: dict[bool, str] = {True: "#1a9850", False: "#d73027"}
#: Target track colours: ``tab10`` without its green and red, which would read as verdicts.
TARGET_COLOURS: tuple[str, ...] = ("#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
                                   "#17becf")
_LAND, _COAST = "#c8b98a", "#7a6a3a"
#: Candidate label positions, (east, north) directions from the CPA midpoint, tried at growing distances
#: (:data:`_DISTANCES`, points) until the label overlaps no label placed before it.
_DIRECTIONS: tuple[tuple[float, float], ...] = ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1))
_DISTANCES: tuple[float, ...] = (30.0, 60.0, 100.0, 150.0, 220.0)


def rule_label(rule: str) -> str:
    """How a rule key of :data:`~sb3_colregs.colregs.scoring.RULES` reads in a label.

    :param rule: ``"8"`` … ``"17"`` or ``"safety"``.
    :return: ``"Rule 8"`` for a rule number, the key itself otherwise.
    """
    return f"Rule {rule}" if rule.isdigit() else rule


def encounter_label(enc: EncounterResult, names: list[str] | None = None) -> str:
    """The three-line label of one scored encounter.

    :param enc: the encounter.
    :param names: vessel names of the trajectory (index 0 = own ship); the target's name follows its index.
    :return: ``"T1 head_on: head-on\\nFAILED: Rule 8, Rule 14, safety\\nCPA 60 m at t = 300 s"`` (or
        ``"compliant"`` on the second line; ``", collision"`` is appended to the verdict of a collision, and
        ``" (still open at the end)"`` to the CPA of an encounter the episode ended before its release).
    """
    name = names[enc.target] if names and enc.target < len(names) else ""
    role = ROLE_LABELS.get(enc.role, enc.role.name)
    if enc.role == Encounter.HEAD_ON and enc.head_on_doubt:
        role += " (in doubt, Rule 14(c))"
    if enc.compliant:
        verdict = "compliant"
    else:
        verdict = "FAILED: " + ", ".join(rule_label(r) for r in enc.failed_rules)
        if enc.collision:
            verdict += ", collision"
    head = f"T{enc.target} {name}".rstrip()
    # An encounter the episode cut short: its "CPA" is the closest range so far, not the passing distance.
    open_ = "" if enc.complete else " (still open at the end)"
    return f"{head}: {role}\n{verdict}\nCPA {enc.cpa_range:.0f} m at t = {enc.t_cpa:.0f} s{open_}"


def cpa_index(trajectory: Trajectory, enc: EncounterResult) -> int:
    """The sample of an encounter's CPA (``t_cpa`` is a sample time of the trajectory; nearest sample).

    :param trajectory: the scored trajectory.
    :param enc: one of its encounters.
    :return: the sample index.
    """
    return int(np.argmin(np.abs(trajectory.time - enc.t_cpa)))


def _vertices(island: Any) -> np.ndarray:
    """(K, 2) north/east vertices of an island given as a vertex array or as a shapely polygon."""
    exterior = getattr(island, "exterior", None)
    return np.asarray(island if exterior is None else exterior.coords, dtype=np.float64)


def _view(points: list[np.ndarray], aspect: float) -> tuple[float, float, float, float]:
    """(east_min, east_max, north_min, north_max) in km around the points, padded by 10 % (at least 0.2 km) and
    widened to the axes' height/width ``aspect``, so that equal scales fill the axes instead of shrinking them."""
    p = np.concatenate([np.reshape(x, (-1, 2)) for x in points]) / 1000.0
    if p.size == 0:
        p = np.zeros((1, 2))
    lo, hi = p.min(axis=0), p.max(axis=0)
    half = 0.5 * (hi - lo) + np.maximum(0.1 * (hi - lo), 0.2)
    half_n, half_e = max(half[0], aspect * half[1]), max(half[1], half[0] / aspect)
    mid = 0.5 * (lo + hi)
    return mid[1] - half_e, mid[1] + half_e, mid[0] - half_n, mid[0] + half_n


def _candidates() -> list[tuple[tuple[float, float], str, str]]:
    """Label (offset in points, horizontal alignment, vertical alignment), nearest first: the text grows away
    from its CPA."""
    out = []
    for dist in _DISTANCES:
        for de, dn in _DIRECTIONS:
            ha = "left" if de > 0 else "right" if de < 0 else "center"
            va = "bottom" if dn > 0 else "top" if dn < 0 else "center"
            out.append(((de * dist, dn * dist), ha, va))
    return out


def _place_labels(fig: Figure, ax: Axes, labels: list[Annotation]) -> None:
    """Move each label to the nearest candidate position (:func:`_candidates`) where it overlaps neither the
    legend nor an earlier label and stays inside the axes; failing that, the nearest free one outside them (the
    PNG is cropped to fit), failing that the nearest. Without a renderer (a canvas other than Agg) they stay."""
    from matplotlib.text import Text

    get_renderer = getattr(fig.canvas, "get_renderer", None)
    if get_renderer is None or not labels:
        return
    renderer = get_renderer()
    ax.apply_aspect()  # the axes box as it will be drawn
    frame = ax.get_window_extent(renderer)
    legend = ax.get_legend()
    placed = [] if legend is None else [legend.get_window_extent(renderer)]
    candidates = _candidates()

    def put(ann: Annotation, where: tuple[tuple[float, float], str, str]) -> Any:
        ann.set_position(where[0])
        ann.set_horizontalalignment(where[1])
        ann.set_verticalalignment(where[2])
        ann.update_positions(renderer)
        # The text box alone: the annotation's own extent includes its line to the CPA, and labels of CPAs close
        # together would then overlap wherever they went.
        return Text.get_window_extent(ann, renderer).expanded(1.05, 1.15)

    for ann in labels:
        outside = None
        for where in candidates:
            box = put(ann, where)
            if any(box.overlaps(b) for b in placed):
                continue
            if frame.contains(box.x0, box.y0) and frame.contains(box.x1, box.y1):
                break
            outside = outside or where
        else:
            box = put(ann, outside or candidates[0])
        placed.append(box)


def plot_episode(
    trajectory: Trajectory,
    score: EpisodeCompliance,
    *,
    islands: Iterable[Any] = (),
    route: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    outcome: str | None = None,
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Draw one episode and its scored encounters (module docstring).

    The artists an encounter adds carry gids, so that tests and scripts can find them: ``cpa_own_<i>``,
    ``cpa_target_<i>``, ``cpa_line_<i>``, ``encounter_track_<i>`` and ``label_<i>`` for encounter ``i`` of
    ``score.encounters``; the tracks are ``track_<v>`` for vessel ``v``.

    :param trajectory: the episode (vessel 0 = own ship), positions in m.
    :param score: its scoring, ``score_episode(trajectory, config)``.
    :param islands: land polygons in (north, east) m, as (K, 2) vertex arrays or shapely polygons.
    :param route: (P, 2) planned route waypoints (north, east) in m, or None.
    :param goal: (2,) goal (north, east) in m, or None.
    :param outcome: the episode's outcome (``"collision"``, ``"grounding"``, ``"success"`` …), shown in the
        default title; a collision or grounding also puts a red ✕ on the own ship's last position.
    :param title: first title line (default: the outcome); the compliance count is always the line below.
    :param ax: axes to draw on (their figure is returned); default a new 8 × 8 in figure.
    :return: the figure.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if ax is None:
        fig = Figure(figsize=(8.0, 8.0))
        FigureCanvasAgg(fig)  # Agg without pyplot: no global figure list, and a renderer for the label placement
        ax = fig.add_subplot()
    else:
        fig = cast("Figure", ax.figure)
    names = list(trajectory.names) or [f"v{v}" for v in range(trajectory.n_vessels)]
    km = trajectory.position / 1000.0
    for isl in islands:
        v = _vertices(isl) / 1000.0
        ax.fill(v[:, 1], v[:, 0], color=_LAND, edgecolor=_COAST, linewidth=0.8, zorder=1)
    extent = [trajectory.position.reshape(-1, 2)]
    if route is not None:
        r = np.asarray(route, dtype=np.float64).reshape(-1, 2)
        extent.append(r)
        ax.plot(r[:, 1] / 1000.0, r[:, 0] / 1000.0, "--", color="grey", linewidth=1.0, label="route", zorder=2)
    if goal is not None:
        g = np.asarray(goal, dtype=np.float64).reshape(2)
        extent.append(g)
        ax.plot(g[1] / 1000.0, g[0] / 1000.0, "X", color="green", ms=10, label="goal", zorder=6)
    scored = {e.target for e in score.encounters}
    for v in range(trajectory.n_vessels):
        c = "black" if v == 0 else TARGET_COLOURS[(v - 1) % len(TARGET_COLOURS)]
        # Scored targets full strength; a target without a scored encounter is context only.
        alpha = 1.0 if v == 0 or v in scored else 0.45
        p = km[:, v]
        ax.plot(p[:, 1], p[:, 0], color=c, linewidth=2.0 if v == 0 else 1.2, alpha=alpha, label=names[v],
                gid=f"track_{v}", zorder=4 if v == 0 else 3)
        ax.plot(p[0, 1], p[0, 0], "o", mfc="white", mec=c, ms=6, alpha=alpha, zorder=5)
        ax.plot(p[-1, 1], p[-1, 0], "*", color=c, ms=10, alpha=alpha, zorder=5)
    if outcome in ("collision", "grounding"):
        ax.plot(km[-1, 0, 1], km[-1, 0, 0], "x", color="red", ms=14, mew=3, zorder=7)
    labels: list[Annotation] = []
    for i, enc in enumerate(score.encounters):
        col = VERDICT_COLOURS[bool(enc.compliant)]
        # The part of the target's track the encounter covers, under the target's own line.
        seg = (trajectory.time >= enc.t_start) & (trajectory.time <= enc.t_end)
        p = km[seg, enc.target]
        ax.plot(p[:, 1], p[:, 0], color=col, linewidth=6.0, alpha=0.35, solid_capstyle="round",
                gid=f"encounter_track_{i}", zorder=2)
        k = cpa_index(trajectory, enc)
        own, tgt = km[k, 0], km[k, enc.target]
        ax.plot([own[1], tgt[1]], [own[0], tgt[0]], "-", color=col, linewidth=1.5, gid=f"cpa_line_{i}", zorder=6)
        ax.plot(own[1], own[0], "o", color=col, mec="black", ms=7, gid=f"cpa_own_{i}", zorder=7)
        ax.plot(tgt[1], tgt[0], "D", color=col, mec="black", ms=6, gid=f"cpa_target_{i}", zorder=7)
        mid = 0.5 * (own + tgt)
        labels.append(ax.annotate(
            encounter_label(enc, names), xy=(mid[1], mid[0]), xytext=(_DISTANCES[0], _DISTANCES[0]),
            textcoords="offset points", fontsize=8, color=col, gid=f"label_{i}", zorder=8, parse_math=False,
            bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": col, "alpha": 0.9},
            arrowprops={"arrowstyle": "-", "color": col, "linewidth": 0.8}))
    bbox = ax.get_position()
    fw, fh = fig.get_size_inches()
    e0, e1, n0, n1 = _view(extent, (bbox.height * fh) / (bbox.width * fw))
    ax.set_xlim(e0, e1)
    ax.set_ylim(n0, n1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    n, ok = score.n_encounters, score.n_compliant
    count = "no scored encounter" if n == 0 else f"{ok}/{n} encounters compliant"
    first = title if title is not None else (outcome or "episode")
    ax.set_title(f"{first}\n{count}", fontsize=10)
    ax.grid(True, alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color=VERDICT_COLOURS[True], marker="o", label="compliant encounter (CPA)"),
                Line2D([], [], color=VERDICT_COLOURS[False], marker="o", label="failed encounter (CPA)")]
    ax.legend(handles=handles, loc="best", fontsize=7)
    _place_labels(fig, ax, labels)
    return fig


def save_episode_plot(path: str | Path, trajectory: Trajectory, score: EpisodeCompliance, **kwargs: Any) -> Path:
    """Draw the episode (:func:`plot_episode`) and write it as a PNG.

    :param path: the file; missing parent folders are created.
    :param trajectory: the episode.
    :param score: its scoring.
    :param kwargs: the keyword arguments of :func:`plot_episode` (``ax`` excluded).
    :return: the path written.
    """
    if "ax" in kwargs:
        raise ValueError("ax: save_episode_plot draws its own figure; call plot_episode to draw on given axes")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plot_episode(trajectory, score, **kwargs)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def episode_plot_name(controller: str, seed: int, episode: int, case: int | None = None) -> str:
    """File name of an episode's picture: ``<controller>_seed<S>[_case<C>]_ep<E>.png``.

    :param controller: controller label; characters other than letters, digits, ``.``, ``_`` and ``-`` (the
        ``:`` of ``tesac:model``, a path separator) become ``_``.
    :param seed: evaluation seed.
    :param episode: episode index.
    :param case: Imazu case or None.
    :return: the file name.
    """
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", controller)
    return f"{safe}_seed{seed}" + ("" if case is None else f"_case{case}") + f"_ep{episode}.png"


class EpisodePlotter:
    """The evaluation loop's episode hook: pictures the first episodes of each controller and seed.

    Called with each finished episode's record and plotting sample
    (:func:`~sb3_colregs.evaluation.runner.run_evaluation`, ``on_sample``), after the record is written. It
    re-scores the sample's trajectory with the env's COLREGs thresholds (the record keeps only a summary of each
    encounter; the scorer is deterministic, so this is the env's own result) and writes
    ``<folder>/<name>`` (:func:`episode_plot_name`). A plotting error never propagates (the episode's results are
    written already): it is kept in :attr:`errors` and passed to ``on_error``.

    :param folder: where the pictures go (created at the first one).
    :param per_seed: pictures per controller and seed (>= 0; the first episodes that qualify, in run order; a
        failed attempt counts, so a broken setup costs at most this many attempts).
    :param failed_only: only episodes with at least one failed (non-compliant) encounter qualify.
    :param on_error: called with each error message, e.g. to print it at once.
    """

    def __init__(self, folder: str | Path, per_seed: int, failed_only: bool = False,
                 on_error: Callable[[str], None] | None = None) -> None:
        if isinstance(per_seed, bool) or not isinstance(per_seed, int) or per_seed < 0:
            raise ValueError(f"per_seed: must be an int >= 0, got {per_seed!r}")
        self.folder = Path(folder)
        self.per_seed = per_seed
        self.failed_only = failed_only
        self.on_error = on_error
        self.written: list[Path] = []
        self.errors: list[str] = []
        self._attempts: dict[tuple[str, int], int] = {}

    def wants(self, record: Mapping[str, Any]) -> bool:
        """Whether this finished episode gets a picture (quota left, and a failed encounter with ``failed_only``).

        :param record: the episode record (``controller``, ``seed``, ``status``, ``n_encounters``,
            ``n_compliant``).
        """
        if record.get("status", "ok") != "ok":
            return False
        if self._attempts.get((record["controller"], record["seed"]), 0) >= self.per_seed:
            return False
        return not self.failed_only or int(record.get("n_compliant") or 0) < int(record.get("n_encounters") or 0)

    def __call__(self, record: Mapping[str, Any], sample: Mapping[str, Any]) -> Path | None:
        """Picture the episode if it qualifies (:meth:`wants`).

        :param record: the episode record.
        :param sample: its plotting sample (``trajectory``, ``islands``, ``route``, ``goal``, ``outcome``,
            ``colregs_config``).
        :return: the PNG written, or None (not wanted, or failed: see :attr:`errors`).
        """
        if not self.wants(record):
            return None
        key = (record["controller"], record["seed"])
        self._attempts[key] = self._attempts.get(key, 0) + 1
        name = episode_plot_name(record["controller"], record["seed"], record["episode"], record.get("case"))
        path = self.folder / name
        try:
            traj: Trajectory = sample["trajectory"]
            config: ColregsConfig | None = sample.get("colregs_config")
            case = "" if record.get("case") is None else f", case {record['case']}"
            title = f"{record['controller']}, seed {record['seed']}{case}, episode {record['episode']}: " \
                    f"{sample.get('outcome', '?')}"
            save_episode_plot(path, traj, score_episode(traj, config), islands=sample.get("islands", ()),
                              route=sample.get("route"), goal=sample.get("goal"), outcome=sample.get("outcome"),
                              title=title)
        except Exception as exc:  # the results are written already; report, never lose the run for a picture
            msg = f"episode plot {path} not written: {type(exc).__name__}: {exc}"
            self.errors.append(msg)
            if self.on_error is not None:
                self.on_error(msg)
            return None
        self.written.append(path)
        return path
