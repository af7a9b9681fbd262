"""Learning-curve plot of a training run: ``python -m sb3_colregs.plot_training RUN_DIR [--out curve.png]``.

Reads what ``python -m sb3_colregs.train`` writes into its run folder: the Monitor CSVs (training episodes:
return, length, success), ``evaluations.npz`` (SB3 EvalCallback: returns and successes per evaluation) and,
with ``--curriculum``, ``curriculum.jsonl`` (phase switches). Writes a two-panel PNG: episode return (training
episodes and a rolling mean; evaluation means) and success rate (rolling training rate; evaluation rate with a
95 % Wilson interval) against environment steps, and prints the evaluation table.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from sb3_colregs.stats import wilson_interval


def _monitor_episodes(run_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cumulative steps, returns, successes) of all training episodes, ordered by wall time."""
    rows = []
    for path in sorted((run_dir / "monitor").glob("*.monitor.csv")):
        with open(path, encoding="utf-8") as fh:
            next(fh)  # JSON header line
            rows += [(float(r["t"]), float(r["r"]), int(r["l"]), r.get("is_success") == "True")
                     for r in csv.DictReader(fh)]
    if not rows:
        raise ValueError(f"{run_dir}/monitor holds no finished training episode")
    rows.sort()
    lengths = np.array([r[2] for r in rows])
    return np.cumsum(lengths), np.array([r[1] for r in rows]), np.array([r[3] for r in rows], dtype=float)


def _rolling(x: np.ndarray, window: int) -> np.ndarray:
    window = max(1, min(window, x.size))
    kernel = np.ones(window) / window
    return np.convolve(x, kernel, mode="valid")


def plot_run(run_dir: Path, out: Path, window: int = 20) -> list[dict[str, float]]:
    """Write the learning-curve PNG; returns the evaluation rows (timesteps, mean return, success rate).

    :param run_dir: a run folder of ``sb3_colregs.train``.
    :param out: PNG path.
    :param window: rolling window (episodes) for the training curves.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, returns, success = _monitor_episodes(run_dir)
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax_r.plot(steps, returns, ".", color="0.7", markersize=3, label="training episodes")
    if returns.size >= 2:
        ax_r.plot(steps[window - 1:] if returns.size >= window else steps[-1:], _rolling(returns, window),
                  color="tab:blue", label=f"rolling mean ({window})")
        ax_s.plot(steps[window - 1:] if success.size >= window else steps[-1:], _rolling(success, window),
                  color="tab:blue", label=f"training success, rolling ({window})")
    rows: list[dict[str, float]] = []
    eval_path = run_dir / "evaluations.npz"
    if eval_path.is_file():
        data = np.load(eval_path)
        t = data["timesteps"]
        mean_r = data["results"].mean(axis=1)
        ax_r.plot(t, mean_r, "o-", color="tab:orange", label="evaluation mean")
        if "successes" in data.files and data["successes"].size:
            succ = data["successes"].astype(float)
            rate = succ.mean(axis=1)
            lo_hi = np.array([wilson_interval(int(s.sum()), s.size) for s in succ])
            ax_s.errorbar(t, rate, yerr=[rate - lo_hi[:, 0], lo_hi[:, 1] - rate], fmt="o-", color="tab:orange",
                          capsize=3, label="evaluation success (95 % CI)")
            rows = [{"timesteps": int(a), "mean_return": float(b), "success_rate": float(c), "episodes": int(s.size)}
                    for a, b, c, s in zip(t, mean_r, rate, succ)]
    cur = run_dir / "curriculum.jsonl"
    if cur.is_file():
        for line in cur.read_text(encoding="utf-8").splitlines():
            rec = json.loads(line)
            if rec.get("advanced_to"):
                for ax in (ax_r, ax_s):
                    ax.axvline(rec["timesteps"], color="tab:green", linestyle="--", linewidth=1)
                ax_s.text(rec["timesteps"], 0.5, f" -> {rec['advanced_to']}", color="tab:green", fontsize=8)
    ax_r.set_ylabel("episode return")
    ax_s.set_ylabel("success rate")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_xlabel("environment steps")
    ax_r.legend(fontsize=8)
    ax_s.legend(fontsize=8, loc="lower right")
    ax_r.set_title(run_dir.name, fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return rows


def main(argv: list[str] | None = None) -> None:
    """CLI entry point."""
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.plot_training", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", type=Path)
    p.add_argument("--out", type=Path, default=None, help="PNG path (default RUN_DIR/learning_curve.png)")
    p.add_argument("--window", type=int, default=20)
    args = p.parse_args(argv)
    if not args.run_dir.is_dir():
        p.error(f"{args.run_dir} is not a folder")
    out = args.out or args.run_dir / "learning_curve.png"
    rows = plot_run(args.run_dir, out, args.window)
    for row in rows:
        print(f"{row['timesteps']:>8}  return {row['mean_return']:8.1f}  success {row['success_rate']:.2f} "
              f"({row['episodes']} episodes)")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
