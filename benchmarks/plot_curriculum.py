"""Success and COLREGs compliance of the curriculum's evaluations over training, one line per run.

    python benchmarks/plot_curriculum.py --out curves.png logs/colregs_recipe/tesac/ColregsNav-v0_1 ...

Reads each run folder's ``curriculum.jsonl`` (or the file itself), one record per curriculum evaluation
(``sb3_colregs.tesac.callbacks.CurriculumCallback``), and draws the success rate and the pooled binary compliance
rate against env steps. Error bars are 95 % Wilson intervals of the success rate over the evaluation's episodes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from sb3_colregs.teams.metrics import wilson_interval


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path, help="run folders or curriculum.jsonl files")
    p.add_argument("--labels", nargs="*", default=None)
    p.add_argument("--episodes", type=int, required=True, help="episodes per curriculum evaluation")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    labels = args.labels or [str(r) for r in args.runs]
    if len(labels) != len(args.runs):
        p.error("--labels needs one label per run")
    fig, (ax_s, ax_c) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for run, label in zip(args.runs, labels):
        path = run / "curriculum.jsonl" if run.is_dir() else run
        records = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
        steps = [r["timesteps"] for r in records]
        success = [r["success_rate"] for r in records]
        lo, hi = zip(*(wilson_interval(round(s * args.episodes), args.episodes) for s in success))
        ax_s.errorbar(steps, success, yerr=[[s - a for s, a in zip(success, lo)], [b - s for s, b in zip(success, hi)]],
                      marker="o", capsize=3, label=label)
        ax_c.plot(steps, [r["compliance_rate"] for r in records], marker="o", label=label)
    ax_s.set_ylabel("success rate")
    ax_c.set_ylabel("COLREGs compliance (binary, pooled)")
    ax_c.set_xlabel("environment steps")
    for ax in (ax_s, ax_c):
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
