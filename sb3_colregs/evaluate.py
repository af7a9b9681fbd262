"""Evaluate controllers side by side on the same seeded episodes (the paper's Table 5 metrics).

    python -m sb3_colregs.evaluate --controller orca --controller dwa --env ColregsCrossing-v0 \\
        --episodes 100 --seeds 0 1 2 3 4 --out runs/eval_crossing
    python -m sb3_colregs.evaluate --controller tesac --model runs/tesac.zip --controller orca \\
        --env ColregsImazu-v0 --episodes 1 --seeds 0 1 2 --out runs/eval_imazu
    python -m sb3_colregs.evaluate --controller colregs --controller orca --controller dwa \\
        --env ColregsCrossing-v0 --episodes 20 --seeds 0 --out runs/eval_colregs

Controllers: ``tesac`` and ``sac`` (learned, need ``--model``), ``orca``, ``dwa`` and ``colregs`` (the rule-based
COLREGs expert: role-aware navigation stack + scenario-based MPC, ``sb3_colregs.control.colregs_expert``).

Episode ``e`` of seed ``s`` resets the env with the first word of ``numpy.random.SeedSequence([s, e])``
(``[s, case, e]`` for an Imazu case), so every controller meets the same scenarios. ``--env ColregsImazu-v0``
runs ``--episodes`` episodes of each of the 22 cases (or ``--cases``) per seed and adds a per-case table.
``--model`` gives the model zips of the learned controllers (tesac, sac) in their order; alternatively one
``--model`` per ``--controller`` with ``none`` for the classical controllers (orca, dwa, colregs).

Outputs in ``--out``: ``episodes.jsonl`` (written as episodes finish), ``results.json``, ``results.csv``,
``episodes.csv``, ``trajectories.png`` and ``metrics.png``; a table on the terminal. A crashed episode is
reported with its seed and the run goes on; the summary is written even after a crash or Ctrl-C (exit code 1
or 130).

``episodes/`` in ``--out`` holds a picture per episode, ``<controller>_seed<S>_ep<E>.png`` (``_case<C>`` before
``_ep`` for Imazu), of the first ``--episode-plots`` episodes of each controller and seed (with
``--episode-plots-failed`` the first ones with a failed encounter): the tracks, and for each scored encounter the
CPA marked and labelled with the role, the verdict, the failed rules and the CPA range
(:mod:`sb3_colregs.evaluation.episode_plot`). They are drawn as the episodes finish, after each episode's record is
written; a picture that cannot be drawn is reported and the run goes on.

**Team tasks.** A team task (``area_defense``, ``escort``, ``pursuit_evasion``) or a registered team id
(``ColregsAreaDefense2v2-v0`` …) as ``--env`` evaluates team learners against named opponents:

    python -m sb3_colregs.evaluate --env ColregsAreaDefense2v2-v0 --controller runs/team/model.zip \
        --controller random --controller zone_guard --opponents direct_rush split_rush evasive \
        --held-out gap_runner --episodes 20 --seeds 1000 --out runs/eval_team

``--controller`` is then a learner of the learning team (``random``, a heuristic of that side, a model zip, or
``tesac`` / ``sac`` with ``--model``) and ``--opponents`` the heuristics (or model zips) of the other side; every
learner plays every opponent on the same seeded episodes (reset seeds as above). ``--held-out`` opponents (added
to the opponents) are those not met in training: the strategy degradation rate is the drop of the pooled win rate
from the others to them. Outputs in ``--out``: ``episodes.jsonl`` (as episodes finish), ``results.json``,
``results.md``, ``results.csv`` (per learner and opponent: win / loss / draw with 95 % Wilson intervals, end
reasons, team–team and team–neutral collisions, COLREGs compliance towards the neutrals, energy, episode length),
``episodes.csv``, ``win_rates.png`` and in ``episodes/`` the pictures of the first ``--episode-plots`` episodes of
each learner, opponent and seed, ``<learner>_vs_<opponent>_seed<S>_ep<E>.png``
(:mod:`sb3_colregs.evaluation.team_plots`; with ``--episode-plots-failed`` the first ones with a non-compliant
encounter of the learning team with a neutral). A bad name fails before any episode runs; ``--cases`` and
``--fallback`` are refused and ``--samples`` is not used.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.control.factory import KINDS, LEARNED_KINDS, load_controller
from sb3_colregs.control.fallback import SafetyFallback
from sb3_colregs.evaluation.aggregate import aggregate, per_case
from sb3_colregs.evaluation.episode_plot import EpisodePlotter
from sb3_colregs.evaluation.outputs import print_tables, write_episodes_csv, write_results_json, write_summary_csv
from sb3_colregs.evaluation.plots import plot_metrics, plot_trajectories
from sb3_colregs.evaluation.runner import Job, run_evaluation
from sb3_colregs.teams import TASKS, TEAM_ENV_IDS

IMAZU_ENV = "ColregsImazu-v0"
#: Default of ``--episode-plots``: two pictures per controller and seed cost a second or two each next to episodes
#: that take seconds to minutes, bound the folder to 2 × controllers × seeds files, and give every controller and
#: seed a look without asking; 0 switches them off.
EPISODE_PLOTS = 2
EPISODE_FOLDER = "episodes"
_NO_MODEL = ("none", "-", "")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for the docs and the tests)."""
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.evaluate", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", action="append", default=[], metavar="KIND",
                   help=f"controller to evaluate, repeatable: {', '.join(KINDS)}; on a team env a learner of the "
                        "learning team: random, a heuristic of its side, a model zip (or tesac/sac with --model)")
    p.add_argument("--model", action="append", default=[], metavar="PATH",
                   help="model zip of each learned controller, in order (or one per --controller, 'none' for the "
                        "classical ones: orca, dwa, colregs)")
    p.add_argument("--env", default="ColregsCrossing-v0",
                   help="Gymnasium env id (default ColregsCrossing-v0), or a team task / registered team id "
                        f"({', '.join(TEAM_ENV_IDS)})")
    p.add_argument("--opponents", nargs="+", default=None, metavar="NAME",
                   help="team envs: heuristics (or model zips) of the other side that every learner plays "
                        "(default: every heuristic of that side but hold_course)")
    p.add_argument("--held-out", nargs="+", default=None, metavar="NAME",
                   help="team envs: opponents not met in training (added to --opponents); reports the strategy "
                        "degradation rate, the drop of the win rate from the other opponents to these")
    p.add_argument("--episodes", type=int, default=10, help="episodes per seed (per case for Imazu), >= 1")
    p.add_argument("--seeds", type=int, nargs="*", default=[0], help="evaluation seeds (>= 0)")
    p.add_argument("--cases", type=int, nargs="+", default=None, help=f"Imazu cases (1-22) with --env {IMAZU_ENV}")
    p.add_argument("--out", type=Path, default=Path("eval_out"), help="output folder")
    p.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                   help="env keyword argument (YAML value), repeatable, e.g. --opt dt=1.0")
    p.add_argument("--fallback", choices=("colregs", "hold_course"), default=None,
                   help="wrap every controller in the safety fallback (sb3_colregs.control.fallback): below a sensing "
                        "health of 0.5 the COLREGs expert (or hold course at half speed) drives; use with "
                        "--opt observation=fused")
    p.add_argument("--samples", type=int, default=3,
                   help="sample episodes per controller in trajectories.png (single-ship envs)")
    p.add_argument("--max-steps", type=int, default=100_000, help="per-episode step guard")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=int, default=1,
                   help="torch intra-op threads for learned controllers (default 1: a policy's actions depend on "
                        "the thread count in the last float bits, so 1 makes runs reproducible across machines)")
    p.add_argument("--episode-plots", type=int, default=EPISODE_PLOTS, metavar="N",
                   help=f"pictures per controller and seed in --out/{EPISODE_FOLDER}/: tracks, CPA, role, verdict and "
                        f"failed rules of each encounter (default {EPISODE_PLOTS}: the first N episodes; 0: none)")
    p.add_argument("--episode-plots-failed", action="store_true",
                   help="picture only episodes with a failed (non-compliant) encounter: the first N of those")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots (episode pictures included)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the results of an earlier run in --out (refused without it)")
    return p


def _opts(parser: argparse.ArgumentParser, items: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            parser.error(f"--opt expects KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = yaml.safe_load(v)
    return out


def _pair_models(parser: argparse.ArgumentParser, kinds: list[str], models: list[str]) -> list[str | None]:
    """Model path per controller (module docstring)."""
    n_learned = sum(k in LEARNED_KINDS for k in kinds)
    if len(models) == len(kinds) and len(models) != n_learned:
        paired: list[str | None] = []
        for k, m in zip(kinds, models):
            if k in LEARNED_KINDS:
                if m.lower() in _NO_MODEL:
                    parser.error(f"controller {k!r} needs a model file, got --model {m!r}")
                paired.append(m)
            elif m.lower() not in _NO_MODEL:
                parser.error(f"controller {k!r} takes no model; give --model none for it, got {m!r}")
            else:
                paired.append(None)
        return paired
    if len(models) != n_learned:
        parser.error(f"{len(kinds)} --controller ({n_learned} learned: tesac/sac) but {len(models)} --model; give one "
                     "--model per learned controller, in order (or one per --controller, 'none' for orca/dwa/colregs)")
    it = iter(models)
    return [next(it) if k in LEARNED_KINDS else None for k in kinds]


def _labels(kinds: list[str], models: list[str | None]) -> list[str]:
    labels = []
    for k, m in zip(kinds, models):
        base = k if kinds.count(k) == 1 else (f"{k}:{Path(m).stem}" if m else k)
        label, i = base, 2
        while label in labels:
            label, i = f"{base}-{i}", i + 1
        labels.append(label)
    return labels


def _check_common(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The checks of the flags that the single-ship and the team paths share."""
    if not args.seeds:
        parser.error("--seeds: the seed list is empty; give at least one seed")
    if any(s < 0 for s in args.seeds):
        parser.error(f"--seeds must be >= 0, got {args.seeds}")
    if len(set(args.seeds)) != len(args.seeds):
        parser.error(f"--seeds has duplicates: {args.seeds}")
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.samples < 0 or args.max_steps < 1:
        parser.error("--samples must be >= 0 and --max-steps >= 1")
    if args.episode_plots < 0:
        parser.error(f"--episode-plots must be >= 0, got {args.episode_plots}")
    if args.episode_plots_failed and args.episode_plots == 0:
        parser.error("--episode-plots-failed needs --episode-plots N >= 1 (N pictures per controller and seed)")
    if args.threads < 1:
        parser.error(f"--threads must be >= 1, got {args.threads}")


def _prepare_out(parser: argparse.ArgumentParser, out: Path, overwrite: bool) -> Path:
    """Create the output folder (after every check passed) and return its fresh ``episodes.jsonl`` path."""
    jsonl = out / "episodes.jsonl"
    if out.exists() and not out.is_dir():
        parser.error(f"--out {str(out)!r} is a file, not a folder")
    if jsonl.exists() and not overwrite:
        # A finished evaluation can cost hours: never delete its episodes without being told to.
        parser.error(f"--out {str(out)!r} already holds episodes.jsonl from an earlier run; choose another folder "
                     "or pass --overwrite to replace it")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f"--out {str(out)!r}: cannot create the folder: {exc}")
    jsonl.unlink(missing_ok=True)
    if overwrite and (out / EPISODE_FOLDER).is_dir():
        # The earlier run's pictures would pass for this run's.
        for old in (out / EPISODE_FOLDER).glob("*.png"):
            old.unlink()
    return jsonl


def _team_main(parser: argparse.ArgumentParser, args: argparse.Namespace, command: list[str]) -> int:
    """The team path (module docstring, "Team tasks"): every check, then the folder, then the episodes."""
    for flag, value in (("--cases", args.cases), ("--fallback", args.fallback)):
        if value is not None:
            parser.error(f"{flag} is only valid with a single-ship env, not the team env {args.env!r}")
    _check_common(parser, args)
    from sb3_colregs.evaluation.team_cli import plan_team_evaluation, run_team_plan  # torch only when asked for

    try:
        plan = plan_team_evaluation(args.env, _opts(parser, args.opt), args.controller, args.model, args.opponents,
                                    args.held_out or [], args.threads)
    except ValueError as exc:
        parser.error(str(exc))
    jsonl = _prepare_out(parser, args.out, args.overwrite)
    return run_team_plan(plan, args.out, jsonl, command=command, seeds=args.seeds, episodes=args.episodes,
                         max_steps=args.max_steps, episode_plots=0 if args.no_plots else args.episode_plots,
                         failed_only=args.episode_plots_failed, plots=not args.no_plots,
                         progress=not args.no_progress, episode_folder=EPISODE_FOLDER)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 some episode crashed, 130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    command = ["python", "-m", "sb3_colregs.evaluate", *(sys.argv[1:] if argv is None else list(argv))]
    if args.env in TASKS or args.env in TEAM_ENV_IDS:
        return _team_main(parser, args, command)
    if args.opponents is not None or args.held_out is not None:
        parser.error(f"--opponents and --held-out are for team envs ({', '.join(TEAM_ENV_IDS)}), not {args.env!r}")
    kinds = [k.lower() for k in args.controller]
    if not kinds:
        parser.error(f"give at least one --controller ({', '.join(KINDS)})")
    for k in kinds:
        if k not in KINDS:
            parser.error(f"unknown controller {k!r}; choose from {', '.join(KINDS)}")
    _check_common(parser, args)
    models = _pair_models(parser, kinds, list(args.model))
    if any(k in LEARNED_KINDS for k in kinds):
        import torch

        torch.set_num_threads(args.threads)
    if args.env not in gym.registry:
        parser.error(f"unknown env {args.env!r}; registered ColregsNav envs: "
                     f"{sorted(e for e in gym.registry if e.startswith('Colregs'))}; team tasks: "
                     f"{sorted(TEAM_ENV_IDS)} or {list(TASKS)}")
    opts = _opts(parser, args.opt)
    imazu = args.env == IMAZU_ENV
    cases: list[int] | None = None
    if imazu:
        cases = list(args.cases) if args.cases else list(range(1, 23))
        bad = [c for c in cases if not 1 <= c <= 22]
        if bad:
            parser.error(f"--cases must be in 1..22, got {bad}")
    elif args.cases:
        parser.error(f"--cases is only valid with --env {IMAZU_ENV}")

    def make_env(case: int | None) -> Any:
        return gym.make(args.env, **opts) if case is None else gym.make(args.env, case=case, **opts)

    try:
        probe = make_env(cases[0] if cases else None)
    except Exception as exc:
        parser.error(f"could not build env {args.env!r} with {opts}: {exc}")
    try:
        controllers = [load_controller(k, m, probe) for k, m in zip(kinds, models)]
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    finally:
        probe.close()
    labels = _labels(kinds, models)
    if args.fallback is not None:
        controllers = [SafetyFallback(c, args.fallback) for c in controllers]
        labels = [f"{label}+fallback" for label in labels]
    for c, label in zip(controllers, labels):
        c.name = label
    jobs = [Job(label, c) for label, c in zip(labels, controllers)]

    out: Path = args.out
    jsonl = _prepare_out(parser, out, args.overwrite)
    console = Console()
    total = len(jobs) * len(args.seeds) * args.episodes * (len(cases) if cases else 1)
    progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        TimeRemainingColumn(), console=console, disable=args.no_progress)

    with progress:
        task = progress.add_task("evaluating", total=total)

        def on_episode(r: dict[str, Any]) -> None:
            progress.update(task, advance=1, description=f"{r['controller']} seed {r['seed']}")
            if r.get("status") == "error":
                case = "" if r.get("case") is None else f", case {r['case']}"
                progress.console.print(f"[red]episode crashed: controller {r['controller']}, seed {r['seed']}, "
                                       f"episode {r['episode']}{case}, reset seed {r['reset_seed']}: {r['error']}")

        plotter = None
        if not args.no_plots and args.episode_plots > 0:
            plotter = EpisodePlotter(out / EPISODE_FOLDER, args.episode_plots, args.episode_plots_failed,
                                     on_error=lambda msg: progress.console.print(f"[yellow]{escape(msg)}"))
        run = run_evaluation(jobs, make_env, args.seeds, args.episodes, cases, jsonl, args.samples, args.max_steps,
                             on_episode, plotter)

    summary = aggregate(run.records)
    cases_summary = per_case(run.records) if imazu else None
    settings = {
        "env": args.env, "env_kwargs": opts, "episodes": args.episodes, "seeds": list(args.seeds), "cases": cases,
        "controllers": [{"name": j.name, "kind": k, "model": m} for j, k, m in zip(jobs, kinds, models)],
        "seeding": "reset seed = SeedSequence([seed, episode]) (Imazu: [seed, case, episode]).generate_state(1)[0]",
        "interrupted": run.interrupted,
        "episode_plots": 0 if args.no_plots else args.episode_plots, "episode_plots_failed": args.episode_plots_failed,
    }
    write_results_json(out / "results.json", command=command, settings=settings, summary=summary,
                       records=run.records, per_case=cases_summary)
    write_summary_csv(out / "results.csv", summary)
    write_episodes_csv(out / "episodes.csv", run.records)
    if not args.no_plots:
        try:
            plot_trajectories(run.samples, out / "trajectories.png")
            plot_metrics(summary, out / "metrics.png")
        except Exception as exc:  # a plotting problem must not hide the results
            console.print(f"[yellow]plots not written: {type(exc).__name__}: {exc}")
    print_tables(summary, cases_summary, console, title=f"{args.env}: {len(args.seeds)} seeds × {args.episodes} ep.")
    for f in run.failures:
        case = "" if f.get("case") is None else f", case {f['case']}"
        console.print(f"[red]crashed: {f['controller']} seed {f['seed']} episode {f['episode']}{case} "
                      f"(reset seed {f['reset_seed']}): {f['error']}")
    console.print(f"results in {out}/ (results.json, results.csv, episodes.csv, episodes.jsonl)")
    if plotter is not None:
        for msg in plotter.errors:
            console.print(f"[yellow]{escape(msg)}")
        which = "with a failed encounter " if args.episode_plots_failed else ""
        console.print(f"episode pictures {which}in {out / EPISODE_FOLDER}/: {len(plotter.written)} written"
                      + (f", [yellow]{len(plotter.errors)} not written" if plotter.errors else ""))
    if run.interrupted:
        return 130
    return 1 if run.failures else 0


if __name__ == "__main__":
    sys.exit(main())
