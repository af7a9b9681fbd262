"""Evaluation plots (matplotlib, Agg): sample trajectories side by side and a bar chart of the main metrics (the
binary compliance rate and the continuous compliance score side by side, and the per-rule failure totals)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.colregs.scoring import RULES
from sb3_colregs.evaluation.aggregate import METRICS

#: Metrics of the bar chart (one panel each; a last panel shows the per-rule failure totals).
BAR_METRICS: tuple[str, ...] = ("success_rate_pct", "compliance_rate_pct", "compliance_score_pct",
                                "collision_rate_pct", "min_dcpa_nm", "path_length_km", "decision_ms")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_trajectories(samples: dict[str, dict[tuple[Any, ...], dict[str, Any]]], path: str | Path) -> Path | None:
    """One row per sample episode, one column per controller (the same scenario in each row).

    Axes are east (x) and north (y) in km, north up; islands filled, the D* Lite route dashed, own ship
    black, targets coloured, start ○, end ☆, goal ✕.

    :param samples: ``{controller: {(seed, case, episode): sample}}`` from the runner.
    :param path: PNG to write.
    :return: the path, or None without samples.
    """
    keys = sorted({k for d in samples.values() for k in d}, key=lambda k: tuple(-1 if v is None else v for v in k))
    ctrls = [c for c in samples if samples[c]]
    if not keys or not ctrls:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(len(keys), len(ctrls), figsize=(4.2 * len(ctrls), 4.2 * len(keys)), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for i, key in enumerate(keys):
        for j, ctrl in enumerate(ctrls):
            ax = axes[i][j]
            s = samples[ctrl].get(key)
            if s is None:
                ax.set_axis_off()
                continue
            for isl in s["islands"]:
                v = np.asarray(isl) / 1000.0
                ax.fill(v[:, 1], v[:, 0], color="#c8b98a", edgecolor="#7a6a3a", linewidth=0.6)
            route = np.asarray(s["route"]) / 1000.0
            ax.plot(route[:, 1], route[:, 0], "--", color="grey", linewidth=0.8)
            traj = s["trajectory"]
            for v in range(traj.n_vessels):
                p = traj.position[:, v] / 1000.0
                c = "black" if v == 0 else cmap((v - 1) % 10)
                ax.plot(p[:, 1], p[:, 0], color=c, linewidth=1.6 if v == 0 else 1.0)
                ax.plot(p[0, 1], p[0, 0], "o", mfc="white", mec=c, ms=4)
                ax.plot(p[-1, 1], p[-1, 0], "*", color=c, ms=7)
            g = np.asarray(s["goal"]) / 1000.0
            ax.plot(g[1], g[0], "X", color="green", ms=7)
            n0, n1, e0, e1 = (a / 1000.0 for a in s["area"])
            ax.set_xlim(e0, e1)
            ax.set_ylim(n0, n1)
            ax.set_aspect("equal")
            seed, case, ep = key
            where = f"seed {seed}, ep {ep}" + ("" if case is None else f", case {case}")
            ax.set_title(f"{ctrl}: {s['outcome']}\n{where}", fontsize=9)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
    fig.supxlabel("east (km)")
    fig.supylabel("north (km)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_metrics(summary: dict[str, Any], path: str | Path) -> Path | None:
    """Bar chart of :data:`BAR_METRICS` per controller (error bars = std over seeds), and grouped bars of the
    encounters failing each rule per controller (totals over the finished episodes).

    :param summary: :func:`~sb3_colregs.evaluation.aggregate.aggregate` output.
    :param path: PNG to write.
    :return: the path, or None without controllers.
    """
    if not summary:
        return None
    plt = _pyplot()
    labels = dict(METRICS)
    ctrls = list(summary)
    n_cols = (len(BAR_METRICS) + 2) // 2  # the metric panels plus the failures panel, on two rows
    fig, axes = plt.subplots(2, n_cols, figsize=(4.0 * n_cols, 6.5))
    cmap = plt.get_cmap("tab10")
    for ax, key in zip(axes.ravel(), BAR_METRICS):
        means = [summary[c]["metrics"][key]["mean"] for c in ctrls]
        stds = [summary[c]["metrics"][key]["std"] for c in ctrls]
        x = np.arange(len(ctrls))
        h = [np.nan if m is None else m for m in means]
        err = [0.0 if s is None else s for s in stds]
        ax.bar(x, h, yerr=err, capsize=4, color=[cmap(i % 10) for i in range(len(ctrls))])
        ax.set_xticks(x, ctrls)
        ax.set_title(labels[key], fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    ax = axes.ravel()[len(BAR_METRICS)]
    x = np.arange(len(RULES))
    width = 0.8 / max(1, len(ctrls))
    for i, c in enumerate(ctrls):
        fails = summary[c].get("rule_failures") or {}
        ax.bar(x + (i - (len(ctrls) - 1) / 2) * width, [np.nan if fails.get(r) is None else fails[r] for r in RULES],
               width, color=cmap(i % 10), label=c)
    ax.set_xticks(x, RULES)
    ax.set_title("Encounters failing each rule (totals)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    for ax in axes.ravel()[len(BAR_METRICS) + 1:]:
        ax.set_axis_off()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
