"""Outputs of a team evaluation: ``results.md``, ``results.json``, ``results.csv`` and the terminal tables.

- ``episodes.jsonl`` (written while running, :mod:`~sb3_colregs.evaluation.team_runner`) and ``episodes.csv``
  (:func:`~sb3_colregs.evaluation.outputs.write_episodes_csv`): one record per episode.
- ``results.json``: ``command``, ``versions``, ``settings``, ``summary``
  (:func:`~sb3_colregs.evaluation.team_aggregate.team_summary`), ``degradation``
  (:func:`~sb3_colregs.evaluation.team_aggregate.team_degradation`), ``episodes`` (every record) and ``failures``.
- ``results.csv``: one row per (learner, opponent) with the counts, rates and intervals, collisions, compliance,
  energy and episode length.
- ``results.md`` (:func:`team_summary_markdown`): the outcome table per (learner, opponent), the end reasons and,
  with held-out opponents, the strategy degradation per learner.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from sb3_colregs.evaluation.outputs import versions
from sb3_colregs.evaluation.runner import jsonable

__all__ = ["TABLE_COLUMNS", "print_team_tables", "team_rows", "team_summary_markdown", "write_team_results_json",
           "write_team_summary_csv"]

#: Columns of the outcome table (markdown and terminal).
TABLE_COLUMNS: tuple[str, ...] = (
    "learner", "opponent", "n", "win % [95 % CI]", "loss % [95 % CI]", "draw % [95 % CI]",
    "team–team coll.", "team–neutral coll.", "COLREGs v neutrals % (enc.)", "energy MJ", "length s",
)


def _pct(x: dict[str, Any]) -> str:
    if x["rate"] is None:
        return "–"
    lo, hi = x["ci95"]
    return f"{100 * x['rate']:.0f} [{100 * lo:.1f}, {100 * hi:.1f}]"


def _mean(x: dict[str, Any], digits: int) -> str:
    if x["mean"] is None:
        return "–"
    return f"{x['mean']:.{digits}f}" if x["std"] is None else f"{x['mean']:.{digits}f} ± {x['std']:.{digits}f}"


def team_rows(summary: dict[str, dict[str, dict[str, Any]]], held_out: Sequence[str] = ()) -> list[list[str]]:
    """The outcome table's rows (:data:`TABLE_COLUMNS`), learners then opponents in summary order.

    :param summary: :func:`~sb3_colregs.evaluation.team_aggregate.team_summary` output.
    :param held_out: opponents marked ``(held out)``.
    """
    rows = []
    for learner, cells in summary.items():
        for opp, c in cells.items():
            comp = c["compliance"]
            rate = "–" if comp["rate"] is None else f"{100 * comp['rate']:.1f}"
            n = f"{c['n']}" + (f" (+{c['n_failed']} crashed)" if c["n_failed"] else "")
            rows.append([learner, opp + (" (held out)" if opp in held_out else ""), n, _pct(c["win"]),
                         _pct(c["loss"]), _pct(c["draw"]), str(c["collisions"]["team_team"]),
                         str(c["collisions"]["team_neutral"]), f"{rate} ({comp['n_encounters']})",
                         _mean(c["energy_mj"], 1), _mean(c["duration_s"], 0)])
    return rows


def _md_row(cells: Sequence[Any]) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def team_summary_markdown(summary: dict[str, dict[str, dict[str, Any]]], degradation: dict[str, dict[str, Any]],
                          title: str = "Team evaluation", held_out: Sequence[str] = ()) -> str:
    """The team results as GitHub-flavoured markdown (module docstring).

    :param summary: :func:`~sb3_colregs.evaluation.team_aggregate.team_summary` output.
    :param degradation: :func:`~sb3_colregs.evaluation.team_aggregate.team_degradation` output.
    :param title: heading of the document.
    :param held_out: the held-out opponents (marked in the table).
    :return: the markdown text (ends with a newline).
    """
    lines = [f"# {title}", "",
             "Rates of the learning team in % with 95 % Wilson intervals, pooled over seeds and episodes; collisions "
             "in learning-team ships summed over the episodes; COLREGs compliance of the learning team towards the "
             "neutrals pooled over its encounters; energy of the learning team and episode length as mean ± std "
             "over the episodes.", "",
             _md_row(TABLE_COLUMNS), _md_row(["---", "---", *("---:" for _ in TABLE_COLUMNS[2:])])]
    lines += [_md_row(r) for r in team_rows(summary, held_out)]
    reasons = sorted({k for cells in summary.values() for c in cells.values() for k in c["reasons"]})
    lines += ["", "## End reasons (episodes)", "", _md_row(["learner", "opponent", *reasons]),
              _md_row(["---", "---", *("---:" for _ in reasons)])]
    for learner, cells in summary.items():
        for opp, c in cells.items():
            lines.append(_md_row([learner, opp, *(c["reasons"].get(k, 0) for k in reasons)]))
    if degradation:
        lines += ["", "## Strategy degradation (win rate against opponents met in training − held-out ones)", "",
                  _md_row(["learner", "seen", "win % seen [95 % CI]", "held out", "win % held out [95 % CI]",
                           "drop (points)", "relative"]),
                  _md_row(["---", "---", "---:", "---", "---:", "---:", "---:"])]
        for learner, d in degradation.items():
            rel = d["relative"]
            lines.append(_md_row([
                learner, ", ".join(d["seen"]),
                f"{100 * d['seen_win_rate']:.1f} [{100 * d['seen_ci95'][0]:.1f}, {100 * d['seen_ci95'][1]:.1f}]",
                ", ".join(d["unseen"]),
                f"{100 * d['unseen_win_rate']:.1f} [{100 * d['unseen_ci95'][0]:.1f}, "
                f"{100 * d['unseen_ci95'][1]:.1f}]",
                f"{100 * d['drop']:.1f}", "–" if rel != rel else f"{100 * rel:.0f} %"]))
    return "\n".join(lines) + "\n"


def write_team_results_json(path: str | Path, *, command: Sequence[str], settings: dict[str, Any],
                            summary: dict[str, Any], degradation: dict[str, Any],
                            records: Sequence[dict[str, Any]]) -> Path:
    """Write ``results.json`` (module docstring); non-finite numbers become null."""
    failures = [{k: r.get(k) for k in ("learner", "opponent", "seed", "episode", "reset_seed", "error")}
                for r in records if r.get("status") == "error"]
    doc = {"command": list(command), "versions": versions(), "settings": settings, "summary": summary,
           "degradation": degradation, "episodes": list(records), "failures": failures}
    path = Path(path)
    path.write_text(json.dumps(jsonable(doc), indent=1, allow_nan=False), encoding="utf-8")
    return path


def write_team_summary_csv(path: str | Path, summary: dict[str, dict[str, dict[str, Any]]]) -> Path:
    """Write ``results.csv``: one row per (learner, opponent) (module docstring)."""
    head = ["learner", "opponent", "n", "n_failed"]
    for o in ("win", "loss", "draw"):
        head += [f"{o}_k", f"{o}_rate", f"{o}_ci95_low", f"{o}_ci95_high"]
    head += ["team_team_collisions", "team_neutral_collisions", "collision_episodes", "opponent_neutral_collisions",
             "n_encounters", "n_compliant", "compliance_rate", "compliance_score", "energy_mj_mean",
             "energy_mj_std", "duration_s_mean", "duration_s_std", "steps_mean", "episode_return_mean",
             "decision_ms"]
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(head)
        for learner, cells in summary.items():
            for opp, c in cells.items():
                row: list[Any] = [learner, opp, c["n"], c["n_failed"]]
                for o in ("win", "loss", "draw"):
                    row += [c[o]["k"], c[o]["rate"], *c[o]["ci95"]]
                col, comp = c["collisions"], c["compliance"]
                row += [col["team_team"], col["team_neutral"], col["episodes"], col["opponent_neutral"],
                        comp["n_encounters"], comp["n_compliant"], comp["rate"], comp["score"],
                        c["energy_mj"]["mean"], c["energy_mj"]["std"], c["duration_s"]["mean"],
                        c["duration_s"]["std"], c["steps"]["mean"], c["episode_return"]["mean"], c["decision_ms"]]
                w.writerow(["" if v is None else v for v in row])
    return path


def print_team_tables(summary: dict[str, dict[str, dict[str, Any]]], degradation: dict[str, dict[str, Any]],
                      console: Console | None = None, title: str = "Team evaluation",
                      held_out: Sequence[str] = ()) -> None:
    """Print the outcome table and the strategy degradation to the terminal."""
    console = console or Console()
    table = Table(title=title)
    for i, col in enumerate(TABLE_COLUMNS):
        table.add_column(col, justify="left" if i < 2 else "right", no_wrap=True)
    for row in team_rows(summary, held_out):
        table.add_row(*row)
    # Eleven columns of intervals do not fit 80 characters (a log file's width): drawn at least 240 wide, a line
    # may wrap on a narrow terminal but no cell is cut.
    wide = console if console.width >= 240 else Console(file=console.file, width=240)
    wide.print(table)
    for learner, d in degradation.items():
        console.print(f"{learner}: win rate {100 * d['seen_win_rate']:.1f} % against {', '.join(d['seen'])}, "
                      f"{100 * d['unseen_win_rate']:.1f} % against held-out {', '.join(d['unseen'])}: strategy "
                      f"degradation {100 * d['drop']:.1f} points")
