"""Combine the episodes of several ``evaluate`` runs into one table (the COLREGs tables of docs/results.md).

    python benchmarks/combine_results.py --out benchmarks/results/v3_crossing --episodes 40 \\
        --run "COLREGs expert=runs/v3/crossing_role_aware:colregs" \\
        --run "COLREGs expert=runs/v3/crossing_colregs_s234:colregs" \\
        --run "ORCA, role-aware=runs/v3/crossing_orca_role_aware:orca" ...

Each ``--run LABEL=FOLDER:CONTROLLER`` takes the finished episodes of ``CONTROLLER`` from ``FOLDER/episodes.jsonl``
(also from a run that was stopped early) and files them under ``LABEL``; several ``--run`` with one label are
pooled (e.g. one run per seed range). Episodes are identified by (seed, case, episode): the evaluation seeds every
episode from them alone (``SeedSequence([seed, episode])``), so the same key is the same episode in every run, and
``--episodes N`` keeps episodes 0..N−1 of each seed so that every label covers the same set (a key found twice for
one label is an error). Writes ``results.json`` (the pooled records, with the source runs), ``results.md`` and
prints the markdown; the metrics are :func:`sb3_colregs.evaluation.aggregate.aggregate`'s, as in ``evaluate``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sb3_colregs.evaluation.aggregate import aggregate, per_case
from sb3_colregs.evaluation.outputs import summary_markdown, write_results_json


def _parse_run(text: str) -> tuple[str, Path, str]:
    label, sep, rest = text.partition("=")
    folder, sep2, controller = rest.rpartition(":")
    if not (sep and sep2 and label and folder and controller):
        raise argparse.ArgumentTypeError(f"--run must be LABEL=FOLDER:CONTROLLER, got {text!r}")
    return label, Path(folder), controller


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", type=_parse_run, action="append", required=True, metavar="LABEL=FOLDER:CONTROLLER")
    p.add_argument("--episodes", type=int, default=None, help="keep episodes 0..N-1 of each seed (per case)")
    p.add_argument("--seeds", type=int, nargs="*", default=None, help="keep these seeds only")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--title", default="Evaluation")
    args = p.parse_args()
    records: list[dict] = []
    seen: dict[str, set] = {}
    sources = []
    for label, folder, controller in args.run:
        path = folder / "episodes.jsonl"
        if not path.is_file():
            p.error(f"{path}: no such file")
        n = 0
        for line in path.read_text(encoding="utf-8").splitlines():
            r = json.loads(line)
            if r.get("controller") != controller or r.get("status") != "ok":
                continue
            if args.episodes is not None and r["episode"] >= args.episodes:
                continue
            if args.seeds is not None and r["seed"] not in args.seeds:
                continue
            key = (r["seed"], r.get("case"), r["episode"])
            if key in seen.setdefault(label, set()):
                p.error(f"{label}: episode {key} found twice (from {path})")
            seen[label].add(key)
            records.append({**r, "controller": label})
            n += 1
        sources.append({"label": label, "run": str(folder), "controller": controller, "episodes": n})
    sets = {label: keys for label, keys in seen.items()}
    first = next(iter(sets.values()))
    for label, keys in sets.items():
        if keys != first:
            print(f"warning: {label} covers {len(keys)} episodes, not the same set as the first label ({len(first)})")
    summary = aggregate(records)
    cases = per_case(records) if any(r.get("case") is not None for r in records) else None
    args.out.mkdir(parents=True, exist_ok=True)
    write_results_json(args.out / "results.json", command=["python", "benchmarks/combine_results.py", *sys.argv[1:]],
                       settings={"sources": sources, "episodes": args.episodes, "seeds": args.seeds},
                       summary=summary, records=records, per_case=cases)
    text = summary_markdown(summary, args.title, cases)
    (args.out / "results.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
