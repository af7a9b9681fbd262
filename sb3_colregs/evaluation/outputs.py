"""Evaluation outputs: ``results.json``, ``results.csv``, ``episodes.csv``, the rich tables, the versions.

- ``episodes.jsonl`` (written while running, see :mod:`~sb3_colregs.evaluation.runner`): one record per line.
- ``results.json``: ``command``, ``versions``, ``settings``, ``summary`` (:func:`~.aggregate.aggregate`),
  ``per_case`` (Imazu), ``episodes`` (every record), ``failures`` (controller, seed, episode, case, reset seed,
  error of each crashed episode).
- ``results.csv``: one row per controller and metric: mean, std, number of seeds, the per-seed values.
- ``episodes.csv``: one row per episode, the scalar fields of the records.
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
    """Rich table of the Imazu cases: success, compliance, min range per controller."""
    table = Table(title="Imazu cases: success % / compliance % / min range m")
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
                     fmt(v["min_range_m"], None, 0)]
            row.append(" / ".join(parts))
        table.add_row(*row)
    return table


def print_tables(summary: dict[str, Any], per_case: dict[str, Any] | None, console: Console | None = None,
                 title: str = "Evaluation") -> None:
    """Print the summary table (and the Imazu table) to the terminal."""
    console = console or Console()
    console.print(summary_table(summary, title))
    if per_case:
        console.print(per_case_table(per_case))
