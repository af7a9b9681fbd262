"""Evaluation outputs: ``results.json``, ``results.csv``, ``episodes.csv``, the rich tables, the versions.

- ``episodes.jsonl`` (written while running, see :mod:`~sb3_colregs.evaluation.runner`): one record per line.
- ``results.json``: ``command``, ``versions``, ``settings``, ``summary`` (:func:`~.aggregate.aggregate`),
  ``per_case`` (Imazu), ``episodes`` (every record), ``failures`` (controller, seed, episode, case, reset seed,
  error of each crashed episode).
- ``results.csv``: one row per controller and metric: mean, std, number of seeds, the per-seed values.
- ``episodes.csv``: one row per episode, the scalar fields of the records.
- ``results.md`` (:func:`write_summary_markdown`): the summary table (mean ± std over seeds, binary compliance
  rate and continuous compliance score among the metrics), the per-rule failure totals per controller, and the
  Imazu table when there is one.
"""

from __future__ import annotations

import csv
import json
import platform
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from sb3_colregs.colregs.scoring import RULES
from sb3_colregs.evaluation.aggregate import METRICS
from sb3_colregs.evaluation.runner import jsonable

_PACKAGES = ("sb3_colregs", "numpy", "scipy", "shapely", "gymnasium", "stable-baselines3", "torch", "matplotlib")


def versions() -> dict[str, str | None]:
    """Python, platform and the installed versions of the packages that shape the results."""
    out: dict[str, str | None] = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def write_results_json(path: str | Path, *, command: Sequence[str], settings: dict[str, Any],
                       summary: dict[str, Any], records: Sequence[dict[str, Any]],
                       per_case: dict[str, Any] | None = None) -> Path:
    """Write ``results.json`` (module docstring); non-finite numbers become null."""
    failures = [{k: r.get(k) for k in ("controller", "seed", "episode", "case", "reset_seed", "error")}
                for r in records if r.get("status") == "error"]
    doc = {
        "command": list(command),
        "versions": versions(),
        "settings": settings,
        "summary": summary,
        "per_case": per_case or {},
        "episodes": list(records),
        "failures": failures,
    }
    path = Path(path)
    path.write_text(json.dumps(jsonable(doc), indent=1, allow_nan=False), encoding="utf-8")
    return path


def write_summary_csv(path: str | Path, summary: dict[str, Any]) -> Path:
    """Write ``results.csv``: controller, metric, mean, std, n_seeds, per_seed (';'-separated)."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["controller", "metric", "mean", "std", "n_seeds", "per_seed"])
        for ctrl, s in summary.items():
            for key, _ in METRICS:
                m = s["metrics"][key]
                per = ";".join("" if v is None else repr(float(v)) for v in m["per_seed"])
                w.writerow([ctrl, key, _cell(m["mean"]), _cell(m["std"]), m["n"], per])
    return path


def write_episodes_csv(path: str | Path, records: Sequence[dict[str, Any]]) -> Path:
    """Write ``episodes.csv``: the scalar fields of every record (lists and tracebacks left out)."""
    keys: list[str] = []
    for r in records:
        for k, v in r.items():
            if k not in keys and k != "traceback" and not isinstance(v, (list, dict, tuple)):
                keys.append(k)
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in records:
            w.writerow({k: _cell(r.get(k)) for k in keys})
    return path


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if v == v and abs(v) != float("inf") else ""
    return v


def fmt(mean: float | None, std: float | None, digits: int = 2) -> str:
    """``mean ± std`` (``–`` for a missing value)."""
    if mean is None:
        return "–"
    return f"{mean:.{digits}f}" if std is None else f"{mean:.{digits}f} ± {std:.{digits}f}"


_DIGITS = {"path_length_km": 3, "min_dcpa_nm": 3, "decision_ms": 2, "decision_ms_p95": 2}


def _rule_label(rule: str) -> str:
    return "safety" if rule == "safety" else f"Rule {rule}"


def _count(v: Any) -> str:
    return "–" if v is None else str(int(v))


def summary_table(summary: dict[str, Any], title: str = "Evaluation") -> Table:
    """Rich table: one row per metric, one column per controller (mean ± std over seeds)."""
    table = Table(title=title)
    table.add_column("Metric")
    for ctrl, s in summary.items():
        table.add_column(f"{ctrl} (n={s['n_episodes']}, seeds={len(s['seeds'])})", justify="right")
    for key, label in METRICS:
        row = [label]
        for s in summary.values():
            m = s["metrics"][key]
            row.append(fmt(m["mean"], m["std"], _DIGITS.get(key, 1)))
        table.add_row(*row)
    return table


def per_case_table(per_case: dict[str, dict[int, dict[str, Any]]]) -> Table:
    """Rich table of the Imazu cases: success, compliance rate, compliance score, min range per controller."""
    table = Table(title="Imazu cases: success % / compliance rate % / compliance score % / min range m")
    table.add_column("case", justify="right")
    cases = sorted({c for d in per_case.values() for c in d})
    for ctrl in per_case:
        table.add_column(ctrl, justify="right")
    for c in cases:
        row = [str(c)]
        for d in per_case.values():
            v = d.get(c)
            if v is None:
                row.append("–")
                continue
            parts = [fmt(v["success_rate_pct"], None, 0), fmt(v["compliance_rate_pct"], None, 0),
                     fmt(v.get("compliance_score_pct"), None, 0), fmt(v["min_range_m"], None, 0)]
            row.append(" / ".join(parts))
        table.add_row(*row)
    return table


def rule_failures_table(summary: dict[str, Any]) -> Table:
    """Rich table: encounters failing each rule, one row per controller (totals over its finished episodes)."""
    table = Table(title="Encounters failing each COLREGs rule (totals)")
    table.add_column("controller", no_wrap=True)
    table.add_column("enc.", justify="right")
    table.add_column("ok", justify="right")
    for rule in RULES:
        table.add_column(rule, justify="right")
    for ctrl, s in summary.items():
        fails = s.get("rule_failures") or {}
        table.add_row(ctrl, _count(s.get("n_encounters")), _count(s.get("n_compliant")),
                      *(_count(fails.get(rule)) for rule in RULES))
    return table


def summary_markdown(summary: dict[str, Any], title: str = "Evaluation",
                     per_case: dict[str, dict[int, dict[str, Any]]] | None = None) -> str:
    """The summary as GitHub-flavoured markdown: metrics × controllers (mean ± std over seeds), the per-rule
    failure totals per controller and, with ``per_case``, the Imazu table.

    :param summary: :func:`~sb3_colregs.evaluation.aggregate.aggregate` output.
    :param title: heading of the document.
    :param per_case: :func:`~sb3_colregs.evaluation.aggregate.per_case` output, or None.
    :return: the markdown text (ends with a newline).
    """
    ctrls = list(summary)

    def row(cells: Sequence[Any]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    lines = [f"# {title}", "", row(["Metric", *(f"{c} (n={summary[c]['n_episodes']}, seeds={len(summary[c]['seeds'])})"
                                                for c in ctrls)]),
             row(["---", *("---:" for _ in ctrls)])]
    for key, label in METRICS:
        lines.append(row([label, *(fmt(summary[c]["metrics"][key]["mean"], summary[c]["metrics"][key]["std"],
                                       _DIGITS.get(key, 1)) for c in ctrls)]))
    lines += ["", "## Encounters failing each rule (totals)", "",
              row(["controller", "encounters", "compliant", *(_rule_label(r) for r in RULES)]),
              row(["---", *("---:" for _ in range(len(RULES) + 2))])]
    for c in ctrls:
        fails = summary[c].get("rule_failures") or {}
        lines.append(row([c, _count(summary[c].get("n_encounters")), _count(summary[c].get("n_compliant")),
                          *(_count(fails.get(r)) for r in RULES)]))
    if per_case:
        cases = sorted({k for d in per_case.values() for k in d})
        lines += ["", "## Imazu cases: success % / compliance rate % / compliance score % / min range m", "",
                  row(["case", *per_case]), row(["---", *("---:" for _ in per_case)])]
        for k in cases:
            cells = []
            for d in per_case.values():
                v = d.get(k)
                cells.append("–" if v is None else " / ".join(
                    fmt(v.get(m), None, 0) for m in ("success_rate_pct", "compliance_rate_pct", "compliance_score_pct",
                                                     "min_range_m")))
            lines.append(row([k, *cells]))
    return "\n".join(lines) + "\n"


def write_summary_markdown(path: str | Path, summary: dict[str, Any], title: str = "Evaluation",
                           per_case: dict[str, dict[int, dict[str, Any]]] | None = None) -> Path:
    """Write ``results.md`` (:func:`summary_markdown`)."""
    path = Path(path)
    path.write_text(summary_markdown(summary, title, per_case), encoding="utf-8")
    return path


def print_tables(summary: dict[str, Any], per_case: dict[str, Any] | None, console: Console | None = None,
                 title: str = "Evaluation") -> None:
    """Print the summary table, the per-rule failure totals (and the Imazu table) to the terminal."""
    console = console or Console()
    console.print(summary_table(summary, title))
    console.print(rule_failures_table(summary))
    if per_case:
        console.print(per_case_table(per_case))
