"""Team evaluation plots (matplotlib, Agg, no pyplot): win / loss / draw bars with their Wilson intervals, and a
picture per team episode as the episodes finish.

:func:`plot_team_rates` draws one panel per outcome (win, loss, draw), opponents on the x axis, one bar per learner,
error bars from the 95 % Wilson interval (asymmetric), held-out opponents hatched.

:class:`TeamEpisodePlotter` is the team loop's ``on_finished`` hook (``--episode-plots N``): it pictures the
first N episodes of each (learner, opponent, seed) with :func:`~sb3_colregs.teams.plot.plot_team_episode` while the
env still holds the episode, named ``<learner>_vs_<opponent>_seed<S>_ep<E>.png``
(:func:`~sb3_colregs.evaluation.episode_plot.episode_plot_name`). A picture that cannot be drawn is reported and
the run goes on, as in the single-ship :class:`~sb3_colregs.evaluation.episode_plot.EpisodePlotter`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.evaluation.episode_plot import episode_plot_name
from sb3_colregs.teams import plot as team_plot

__all__ = ["TeamEpisodePlotter", "plot_team_rates", "team_episode_plot_name"]

_OUTCOMES = ("win", "loss", "draw")


def plot_team_rates(summary: dict[str, dict[str, dict[str, Any]]], path: str | Path,
                    held_out: Sequence[str] = ()) -> Path | None:
    """Bars of the win / loss / draw rates per opponent and learner with 95 % Wilson intervals (module docstring).

    :param summary: :func:`~sb3_colregs.evaluation.team_aggregate.team_summary` output.
    :param path: PNG to write.
    :param held_out: opponents drawn hatched and marked in their tick label.
    :return: the path, or None without learners.
    """
    if not summary:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    learners = list(summary)
    opponents = list(dict.fromkeys(o for cells in summary.values() for o in cells))
    fig = Figure(figsize=(max(6.0, 1.6 * len(opponents) * 3), 4.2))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3, sharey=True)
    x = np.arange(len(opponents))
    width = 0.8 / len(learners)
    colours = [f"C{i % 10}" for i in range(len(learners))]
    for ax, outcome in zip(axes, _OUTCOMES):
        for i, learner in enumerate(learners):
            rate, lo, hi = [], [], []
            for opp in opponents:
                c = summary[learner].get(opp)
                if c is None or c[outcome]["rate"] is None:
                    rate.append(np.nan)
                    lo.append(0.0)
                    hi.append(0.0)
                    continue
                r = 100.0 * c[outcome]["rate"]
                rate.append(r)
                # Clipped at 0: at k = 0 or k = n an interval end equals the rate up to rounding.
                lo.append(max(0.0, r - 100.0 * c[outcome]["ci95"][0]))
                hi.append(max(0.0, 100.0 * c[outcome]["ci95"][1] - r))
            bars = ax.bar(x + (i - (len(learners) - 1) / 2) * width, rate, width, yerr=[lo, hi], capsize=3,
                          color=colours[i], label=learner, gid=f"{outcome}_{learner}")
            for bar, opp in zip(bars, opponents):
                if opp in held_out:
                    bar.set_hatch("//")
        ax.set_xticks(x, [o + ("\n(held out)" if o in held_out else "") for o in opponents], fontsize=8)
        ax.set_title(f"{outcome} rate (%, 95 % Wilson interval)", fontsize=9)
        ax.set_ylim(0.0, 105.0)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].set_ylabel("% of episodes")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    return path


def team_episode_plot_name(record: Mapping[str, Any]) -> str:
    """``<learner>_vs_<opponent>_seed<S>_ep<E>.png`` of an episode record (unsafe characters become ``_``)."""
    return episode_plot_name(f"{record['learner']}_vs_{record['opponent']}", int(record["seed"]),
                             int(record["episode"]))


class TeamEpisodePlotter:
    """The team loop's episode hook: pictures the first episodes of each (learner, opponent, seed).

    :param folder: where the pictures go (created at the first one).
    :param per_seed: pictures per (learner, opponent, seed), >= 0 (the first episodes that qualify; a failed
        attempt counts).
    :param failed_only: only episodes with a non-compliant encounter of the learning team with a neutral qualify.
    :param on_error: called with each error message.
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
        self._attempts: dict[tuple[str, str, int], int] = {}

    def wants(self, record: Mapping[str, Any]) -> bool:
        """Whether this finished episode gets a picture (quota left; a failed encounter with ``failed_only``)."""
        if record.get("status", "ok") != "ok":
            return False
        if self._attempts.get((record["learner"], record["opponent"], record["seed"]), 0) >= self.per_seed:
            return False
        return not self.failed_only or int(record.get("n_compliant") or 0) < int(record.get("n_encounters") or 0)

    def __call__(self, record: Mapping[str, Any], env: Any) -> Path | None:
        """Picture the episode the env holds if it qualifies (:meth:`wants`).

        :param record: the episode record.
        :param env: the team env, still holding the finished episode.
        :return: the PNG written, or None.
        """
        if not self.wants(record):
            return None
        key = (record["learner"], record["opponent"], record["seed"])
        self._attempts[key] = self._attempts.get(key, 0) + 1
        path = self.folder / team_episode_plot_name(record)
        try:
            # The default title below it gives the outcome and why.
            heading = f"{record['learner']} v {record['opponent']}, seed {record['seed']}, episode {record['episode']}"
            self.folder.mkdir(parents=True, exist_ok=True)
            fig = team_plot.plot_team_episode(env, heading=heading)
            fig.savefig(path, dpi=110, bbox_inches="tight")
        except Exception as exc:  # the record is written already; never lose the run for a picture
            msg = f"episode plot {path} not written: {type(exc).__name__}: {exc}"
            self.errors.append(msg)
            if self.on_error is not None:
                self.on_error(msg)
            return None
        self.written.append(path)
        return path
