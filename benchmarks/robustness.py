"""Robustness grid (issue 16 item 7, the paper's Table 7): controllers × sea state, packet loss and latency.

Every cell is one ``python -m sb3_colregs.evaluate`` run (one controller, one condition) in its own folder under
``--out``; a cell whose ``results.json`` exists is skipped, so an interrupted grid resumes where it stopped. The
combined table (``robustness.md`` and ``robustness.json`` in ``--out``) pools each cell's ``episodes.jsonl``:
success and collision rates with 95 % Wilson intervals, the pooled binary and continuous COLREGs compliance
(Σ over encounters) and the episodes per cell.

Groups (``--groups``):

* ``sea``: sea state 0–3, ground-truth observation, for the COLREGs expert, ORCA, the shipped TE-SAC and (with
  ``--perturbed-model``) the noise-trained TE-SAC on crossing. Only TE-SAC reads the sensors; the expert and ORCA
  read the true state, so for them only the waves change anything.
* ``comm``: the shipped TE-SAC with ``observation=fused`` on the communication cells (sea state × packet loss ×
  latency; latency and loss act on the AIS reports of the fused observation only).
* ``perturbed``: the same cells for a TE-SAC trained with observation noise (``--perturbed-model``).
* ``imazu``: Imazu cases under sea state 3 (and 0 for comparison) for the same controllers as ``sea``.

Every controller runs on the same navigation stack (``--coordination``, default ``role_aware``, the stack of the
headline COLREGs table), and TE-SAC on the env options its checkpoint was trained with (``--tesac-opts``, default
the ``env_kwargs`` of the shipped checkpoint's card; the noise-trained model is trained by the same recipe, so it
takes the same options).

Usage::

    python benchmarks/robustness.py --out benchmarks/results/robustness_colregs --jobs 2
    python benchmarks/robustness.py --out benchmarks/results/robustness --groups perturbed \\
        --perturbed-model runs/robust/tesac_noise.zip
    python benchmarks/robustness.py --out benchmarks/results/robustness --table-only
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_colregs.envs.metrics import pooled_compliance_rate, pooled_compliance_score
from sb3_colregs.pretrained import card
from sb3_colregs.teams.metrics import wilson_interval

SHIPPED_NAME = "tesac_colregs_cpu"
SHIPPED_TESAC = f"sb3_colregs/pretrained/{SHIPPED_NAME}.zip"

#: The paper's Table 7 levels of packet loss and latency.
PACKET_LOSSES: tuple[float, ...] = (0.0, 0.05, 0.10)
LATENCIES_S: tuple[float, ...] = (0.0, 0.1, 0.2)


def full_comm_grid(sea_states: tuple[int, ...] = (0, 3)) -> tuple[tuple[int, float, float], ...]:
    """(sea_state, packet_loss, latency_s) of the full communication grid at these sea states (9 cells each)."""
    return tuple((s, p, lat) for s in sea_states for p in PACKET_LOSSES for lat in LATENCIES_S)


#: The full grid at sea states 0 and 3 (18 cells); the default subset below is its diagonal and corners plus the
#: paper's single-factor Table 7 cells (latency alone, loss alone).
COMM_CELLS_FULL: tuple[tuple[int, float, float], ...] = full_comm_grid((0, 3))
COMM_CELLS: tuple[tuple[int, float, float], ...] = (
    (0, 0.0, 0.0),
    (0, 0.0, 0.1),
    (0, 0.0, 0.2),
    (0, 0.05, 0.0),
    (0, 0.10, 0.0),
    (0, 0.05, 0.1),
    (0, 0.10, 0.2),
    (3, 0.0, 0.0),
    (3, 0.10, 0.2),
)

#: Table 7's single-ship column: the condition label and its (sea_state, packet_loss, latency_s) cell.
TABLE7_ROWS: tuple[tuple[str, tuple[int, float, float]], ...] = (
    ("ideal (fused, no loss, no latency)", (0, 0.0, 0.0)),
    ("latency 100 ms", (0, 0.0, 0.1)),
    ("latency 200 ms", (0, 0.0, 0.2)),
    ("packet loss 5 %", (0, 0.05, 0.0)),
    ("packet loss 10 %", (0, 0.10, 0.0)),
)


@dataclass(frozen=True)
class Cell:
    """One evaluation run: a controller under one condition.

    :param name: folder name under ``--out`` (unique).
    :param group: the grid group (sea, comm, perturbed, imazu).
    :param controller: ``evaluate --controller`` kind.
    :param label: the controller's name in the table (e.g. ``tesac (noise-trained)``).
    :param model: model zip of a learned controller, else None.
    :param env: Gymnasium id.
    :param opts: env keyword arguments (``--opt``).
    :param seeds: evaluation seeds.
    :param episodes: episodes per seed (per case for Imazu).
    :param cases: Imazu cases, else None.
    """

    name: str
    group: str
    controller: str
    label: str
    model: str | None
    env: str
    opts: dict[str, Any] = field(default_factory=dict)
    seeds: tuple[int, ...] = (300,)
    episodes: int = 1
    cases: tuple[int, ...] | None = None

    def command(self, out: Path, threads: int = 1) -> list[str]:
        """The ``evaluate`` command line of this cell, writing into ``out``."""
        cmd = [sys.executable, "-m", "sb3_colregs.evaluate", "--controller", self.controller]
        if self.model is not None:
            cmd += ["--model", self.model]
        cmd += ["--env", self.env, "--episodes", str(self.episodes), "--seeds", *map(str, self.seeds)]
        if self.cases:
            cmd += ["--cases", *map(str, self.cases)]
        for key, value in self.opts.items():
            cmd += ["--opt", f"{key}={value}"]
        cmd += ["--out", str(out), "--no-plots", "--episode-plots", "0", "--no-progress", "--threads", str(threads)]
        cmd += ["--overwrite"]  # only reached when the cell has no results.json: a partial run is redone
        return cmd


def _comm_name(prefix: str, sea: int, loss: float, latency: float) -> str:
    return f"{prefix}_fused_s{sea}_p{round(loss * 100):02d}_l{round(latency * 1000):03d}"


def shipped_tesac_opts() -> dict[str, Any]:
    """The env options of the shipped TE-SAC checkpoint (its card's ``env_kwargs``)."""
    return dict(card(SHIPPED_NAME)["env_kwargs"])


def build_grid(
    groups: list[str],
    seeds: tuple[int, ...],
    episodes: int,
    imazu_cases: tuple[int, ...],
    perturbed_model: str | None,
    comm_cells: tuple[tuple[int, float, float], ...] = COMM_CELLS,
    sea_states: tuple[int, ...] = (0, 3, 1, 2),
    imazu_sea_states: tuple[int, ...] = (3, 0),
    tesac_model: str = SHIPPED_TESAC,
    tesac_opts: dict[str, Any] | None = None,
    coordination: str | None = "role_aware",
) -> list[Cell]:
    """The cells of the requested groups, most important first (the run order).

    :param tesac_model: the shipped TE-SAC zip of the ``sea``, ``comm`` and ``imazu`` groups.
    :param tesac_opts: env options of both TE-SAC models (default :func:`shipped_tesac_opts`).
    :param coordination: the navigation stack of every cell (``coordination`` env option; None: the env's
        default). A TE-SAC option of the same name must agree.
    :raises ValueError: for an unknown group, ``perturbed`` without a model, or a TE-SAC option that contradicts
        ``coordination``.
    """
    unknown = set(groups) - {"sea", "comm", "perturbed", "imazu"}
    if unknown:
        raise ValueError(f"groups: unknown {sorted(unknown)}")
    if "perturbed" in groups and perturbed_model is None:
        raise ValueError("perturbed_model: the 'perturbed' group needs --perturbed-model")
    stack = {} if coordination is None else {"coordination": coordination}
    learned = dict(shipped_tesac_opts() if tesac_opts is None else tesac_opts)
    if stack and learned.get("coordination", coordination) != coordination:
        raise ValueError(f"tesac_opts: coordination={learned['coordination']!r} contradicts the grid's "
                         f"coordination={coordination!r}")
    learned = {**stack, **learned}
    crossing = "ColregsCrossing-v0"
    cells: list[Cell] = []
    controllers: list[tuple[str, str, str | None, dict[str, Any]]] = [
        ("colregs", "colregs", None, stack), ("orca", "orca", None, stack), ("tesac", "tesac", tesac_model, learned)]
    if perturbed_model is not None:
        controllers.append(("tesac", "tesacnoise", perturbed_model, learned))
    labels = {"tesacnoise": "tesac noise-trained"}
    if "sea" in groups:
        for sea in sea_states:
            for kind, name, model, opts in controllers:
                cells.append(Cell(f"sea_{name}_s{sea}", "sea", kind, labels.get(name, name), model, crossing,
                                  {**opts, "sea_state": sea}, seeds, episodes))
    fused_groups = [("comm", "tesac", "tesac (fused)", tesac_model), ("perturbed", "tesacnoise",
                                                                       "tesac noise-trained (fused)", perturbed_model)]
    for group, prefix, label, model in fused_groups:
        if group not in groups:
            continue
        for sea, loss, lat in comm_cells:
            opts = {**learned, "observation": "fused", "sea_state": sea, "packet_loss": loss, "latency_s": lat}
            cells.append(Cell(_comm_name(prefix, sea, loss, lat), group, "tesac", label, model, crossing, opts,
                              seeds, episodes))
    if "imazu" in groups:
        for sea in imazu_sea_states:
            for kind, name, model, opts in controllers:
                cells.append(Cell(f"imazu_{name}_s{sea}", "imazu", kind, labels.get(name, name), model,
                                  "ColregsImazu-v0", {**opts, "sea_state": sea}, (300,), 1, imazu_cases))
    return cells


def run_cell(cell: Cell, root: Path, threads: int = 1) -> str:
    """Run one cell unless its results exist; returns a one-line log."""
    out = root / cell.name
    if (out / "results.json").exists():
        return f"skip {cell.name} (results exist)"
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    proc = subprocess.run(cell.command(out, threads), capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        return f"FAIL {cell.name} rc={proc.returncode} after {dt:.0f} s: {proc.stderr.strip()[-2000:]}"
    (out / "cell.json").write_text(json.dumps({**cell.__dict__, "wall_s": dt}, indent=1, default=list))
    return f"done {cell.name} in {dt:.0f} s"


def _episodes(folder: Path) -> list[dict[str, Any]]:
    path = folder / "episodes.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def summarise(cell: Cell, episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Pooled metrics of one cell's episodes (only ``status == ok`` episodes count)."""
    eps = [e for e in episodes if e.get("status", "ok") == "ok"]
    n = len(eps)
    k_s = sum(bool(e["success"]) for e in eps)
    k_c = sum(bool(e["collision"]) for e in eps)
    return {
        "cell": cell.name,
        "group": cell.group,
        "controller": cell.label,
        "env": cell.env,
        "opts": cell.opts,
        "cases": list(cell.cases) if cell.cases else None,
        "episodes": n,
        "success": k_s,
        "success_rate": k_s / n if n else None,
        "success_ci95": list(wilson_interval(k_s, n)),
        "collisions": k_c,
        "collision_rate": k_c / n if n else None,
        "collision_ci95": list(wilson_interval(k_c, n)),
        "encounters": sum(int(e.get("n_encounters") or 0) for e in eps),
        "compliance_rate": pooled_compliance_rate(eps),
        "compliance_score": pooled_compliance_score(eps),
        "min_range_m_mean": sum(e["min_range_m"] for e in eps) / n if n else None,
    }


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _ci(row: dict[str, Any], key: str) -> str:
    k, n = row[key], row["episodes"]
    lo, hi = row[f"{'success' if key == 'success' else 'collision'}_ci95"]
    return f"{k}/{n} [{100 * lo:.0f}, {100 * hi:.0f}]"


def _n(row: dict[str, Any]) -> str:
    return str(row["episodes"]) if row.get("complete", True) else f"{row['episodes']} (partial)"


def _condition(row: dict[str, Any]) -> str:
    o = row["opts"]
    parts = [f"sea {o.get('sea_state', 0)}"]
    if o.get("observation") == "fused":
        parts.append(f"loss {100 * o['packet_loss']:.0f} %")
        parts.append(f"latency {1000 * o['latency_s']:.0f} ms")
    if row["cases"]:
        c = list(row["cases"])
        contiguous = len(c) > 2 and c == list(range(c[0], c[-1] + 1))
        parts.append(f"cases {c[0]}–{c[-1]}" if contiguous else "cases " + ",".join(map(str, c)))
    return ", ".join(parts)


def markdown(rows: list[dict[str, Any]]) -> str:
    """The combined table and the Table 7 single-ship column as markdown."""
    head = (
        "| group | controller | condition | episodes | success [95 % CI] | collisions [95 % CI] | encounters "
        "| compliance (binary) | compliance (score) | mean min range |\n"
        "|---|---|---|---:|---|---|---:|---:|---:|---:|\n"
    )
    lines = [
        f"| {r['group']} | {r['controller']} | {_condition(r)} | {_n(r)} | {_ci(r, 'success')} "
        f"| {_ci(r, 'collisions')} | {r['encounters']} | {_pct(r['compliance_rate'])} | {_pct(r['compliance_score'])} "
        f"| {r['min_range_m_mean']:.0f} m |"
        for r in rows
        if r["episodes"]
    ]
    text = "## Robustness grid\n\n" + head + "\n".join(lines) + "\n"
    by_cell = {r["cell"]: r for r in rows}
    t7 = []
    for prefix, label in (("tesac", "shipped TE-SAC"), ("tesacnoise", "noise-trained TE-SAC")):
        for cond, (sea, loss, lat) in TABLE7_ROWS:
            r = by_cell.get(_comm_name(prefix, sea, loss, lat))
            if r and r["episodes"]:
                t7.append(
                    f"| {label} | {cond} | {_n(r)} | {_ci(r, 'success')} | {_ci(r, 'collisions')} "
                    f"| {_pct(r['compliance_rate'])} | {_pct(r['compliance_score'])} |"
                )
    if t7:
        text += (
            "\n## Table 7, single-ship column (crossing, observation=fused, sea state 0)\n\n"
            "| policy | condition | episodes | success [95 % CI] | collisions [95 % CI] | compliance (binary) "
            "| compliance (score) |\n|---|---|---:|---|---|---:|---:|\n" + "\n".join(t7) + "\n"
        )
    return text


#: The factors of the communication grid: (name in the table, option key, format of a level).
FACTORS: tuple[tuple[str, str, str], ...] = (
    ("sea state", "sea_state", "{:.0f}"),
    ("packet loss", "packet_loss", "{:.0%}"),
    ("latency", "latency_s", "{:.1f} s"),
)


def marginal_rows(cells: list[Cell], episodes: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Each level of each factor of the fused groups, pooled over the cells that have it (every other factor).

    The cells share their evaluation seeds, so a pooled level holds more episodes but not more distinct
    scenarios; the rows compare levels on the same scenarios (paired), they are not independent samples.

    :param cells: the grid's cells.
    :param episodes: each cell's episode records by cell name.
    :return: one :func:`summarise` row per (group, factor, level) with ``factor``, ``level`` and ``cells`` added.
    """
    rows = []
    for group in ("comm", "perturbed"):
        members = [c for c in cells if c.group == group and episodes.get(c.name)]
        for factor, key, _ in FACTORS:
            for level in sorted({c.opts[key] for c in members}):
                at = [c for c in members if c.opts[key] == level]
                pooled = [e for c in at for e in episodes[c.name]]
                proxy = Cell(f"{group}_{key}_{level}", group, "tesac", at[0].label, at[0].model, at[0].env,
                             {key: level}, at[0].seeds, at[0].episodes)
                rows.append({**summarise(proxy, pooled), "factor": factor, "level": level, "cells": len(at)})
    return rows


def marginal_markdown(rows: list[dict[str, Any]]) -> str:
    """The pooled factor levels (:func:`marginal_rows`) as markdown."""
    if not rows:
        return ""
    fmt = {name: f for name, _, f in FACTORS}
    lines = [
        f"| {r['controller']} | {r['factor']} | {fmt[r['factor']].format(r['level'])} | {r['cells']} "
        f"| {r['episodes']} | {_ci(r, 'success')} | {_ci(r, 'collisions')} | {r['encounters']} "
        f"| {_pct(r['compliance_rate'])} | {_pct(r['compliance_score'])} | {r['min_range_m_mean']:.0f} m |"
        for r in rows
    ]
    return (
        "\n## Each factor's levels, pooled over the other factors (cells share their seeds: paired, not "
        "independent)\n\n| policy | factor | level | cells | episodes | success [95 % CI] | collisions [95 % CI] "
        "| encounters | compliance (binary) | compliance (score) | mean min range |\n"
        "|---|---|---|---:|---:|---|---|---:|---:|---:|---:|\n" + "\n".join(lines) + "\n"
    )


def write_tables(cells: list[Cell], root: Path) -> list[dict[str, Any]]:
    """Summarise every cell with episodes and write ``robustness.md`` / ``robustness.json`` in ``root``
    (the cells, then the pooled factor levels of :func:`marginal_rows`)."""
    episodes = {c.name: _episodes(root / c.name) for c in cells}
    rows = []
    for c in cells:
        row = summarise(c, episodes[c.name])
        ran = root / c.name / "cell.json"
        if ran.exists():  # the run's own record, not this invocation's arguments, says what the cell ran
            recorded = json.loads(ran.read_text())
            row.update(opts=recorded["opts"], cases=recorded.get("cases"))
        row["complete"] = (root / c.name / "results.json").exists()  # else an interrupted cell: fewer episodes
        rows.append(row)
    rows = [r for r in rows if r["episodes"]]
    pooled = marginal_rows(cells, episodes)
    root.mkdir(parents=True, exist_ok=True)
    (root / "robustness.json").write_text(json.dumps({"cells": rows, "factor_levels": pooled}, indent=1))
    (root / "robustness.md").write_text(markdown(rows) + marginal_markdown(pooled))
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/robustness_colregs"))
    p.add_argument("--groups", nargs="+", default=["sea", "comm", "imazu"])
    p.add_argument("--seeds", type=int, nargs="+", default=[300, 301, 302], help="held-out crossing seeds")
    p.add_argument("--episodes", type=int, default=1, help="episodes per seed")
    p.add_argument("--imazu-cases", type=int, nargs="+", default=[1, 2, 3, 4])
    p.add_argument("--tesac-model", default=SHIPPED_TESAC, help="the TE-SAC zip (default: the shipped one)")
    p.add_argument("--tesac-opts", type=json.loads, default=None,
                   help="JSON env options of both TE-SAC models (default: the shipped card's env_kwargs)")
    p.add_argument("--coordination", default="role_aware",
                   help="navigation stack of every cell (coordination env option); 'default' keeps the env's")
    p.add_argument("--perturbed-model", default=None, help="TE-SAC zip trained with --obs-noise")
    p.add_argument("--full-comm", action="store_true",
                   help="all 9 loss × latency cells at each --comm-sea-states, not the default subset")
    p.add_argument("--comm-sea-states", type=int, nargs="+", default=[0, 3],
                   help="sea states of the --full-comm grid")
    p.add_argument("--sea-states", type=int, nargs="+", default=[0, 3, 1, 2])
    p.add_argument("--imazu-sea-states", type=int, nargs="+", default=[3, 0])
    p.add_argument("--jobs", type=int, default=1, help="cells run in parallel")
    p.add_argument("--only", nargs="+", default=None, help="run only the cells of these names")
    p.add_argument("--table-only", action="store_true", help="rebuild the tables from existing cells")
    args = p.parse_args(argv)
    if args.tesac_opts is not None and not isinstance(args.tesac_opts, dict):
        p.error(f"--tesac-opts must be a JSON object, got {args.tesac_opts!r}")
    all_groups = ["sea", "comm", "imazu"] + (["perturbed"] if args.perturbed_model else [])
    comm = full_comm_grid(tuple(args.comm_sea_states)) if args.full_comm else COMM_CELLS
    seeds = tuple(args.seeds)
    common = dict(seeds=seeds, episodes=args.episodes, imazu_cases=tuple(args.imazu_cases),
                  perturbed_model=args.perturbed_model, comm_cells=comm, sea_states=tuple(args.sea_states),
                  imazu_sea_states=tuple(args.imazu_sea_states), tesac_model=args.tesac_model,
                  tesac_opts=args.tesac_opts,
                  coordination=None if args.coordination == "default" else args.coordination)
    try:
        cells = build_grid(args.groups, **common)
    except ValueError as err:
        p.error(str(err))
    if not args.table_only:
        if args.only:
            unknown = set(args.only) - {c.name for c in cells}
            if unknown:
                p.error(f"--only: no cell named {sorted(unknown)} in --groups {args.groups}")
            cells = [c for c in cells if c.name in set(args.only)]
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            for line in pool.map(lambda c: run_cell(c, args.out), cells):
                print(line, flush=True)
    # The table covers every group with results, so separate invocations (e.g. 'perturbed' later) combine.
    table = {**common, "sea_states": (0, 1, 2, 3), "imazu_sea_states": (3, 0),
             "comm_cells": full_comm_grid((0, 1, 2, 3))}
    table_cells = build_grid(all_groups, **table)
    if not args.perturbed_model:  # still list noise-trained cells that an earlier invocation wrote
        known = {c.name for c in table_cells}
        table_cells += [
            c for c in build_grid(["perturbed"], **{**table, "perturbed_model": "?"})
            if c.name not in known and (args.out / c.name).exists()
        ]
    rows = write_tables(table_cells, args.out)
    print(markdown(rows))


if __name__ == "__main__":
    main()
