"""The team path of ``python -m sb3_colregs.evaluate``: check everything, then play, write and picture.

:func:`plan_team_evaluation` resolves and checks the learners, the opponents and the env options (every model
loaded and matched against the env's observation space) and raises a ``ValueError`` naming what is wrong, so
that the CLI fails before it creates the output folder or runs an episode. :func:`run_team_plan` plays the
(learner, opponent) jobs (:func:`~sb3_colregs.evaluation.team_runner.run_team_evaluation`: each episode written
to ``episodes.jsonl`` as it ends), pictures the first episodes, and writes the summary files even after a crash
or Ctrl-C.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from sb3_colregs.evaluation.outputs import write_episodes_csv
from sb3_colregs.evaluation.team_aggregate import team_degradation, team_summary
from sb3_colregs.evaluation.team_outputs import (
    print_team_tables,
    team_summary_markdown,
    write_team_results_json,
    write_team_summary_csv,
)
from sb3_colregs.evaluation.team_plots import TeamEpisodePlotter, plot_team_rates
from sb3_colregs.evaluation.team_runner import TeamJob, run_team_evaluation
from sb3_colregs.evaluation.team_specs import TeamSpec, check_observation_space, resolve_learners, resolve_opponents
from sb3_colregs.teams import heuristics_for, make_team_env

__all__ = ["TeamPlan", "plan_team_evaluation", "run_team_plan"]


@dataclass
class TeamPlan:
    """A checked team evaluation.

    :param env_id: the team task or registered id.
    :param env_kwargs: the ``make_team_env`` options.
    :param task: the task.
    :param learning_team: the learning side.
    :param learners: the learners.
    :param opponents: the opponents (held-out ones included).
    :param held_out: labels of the held-out opponents.
    :param jobs: one per (learner, opponent), learners outer.
    """

    env_id: str
    env_kwargs: dict[str, Any]
    task: str
    learning_team: str
    learners: list[TeamSpec]
    opponents: list[TeamSpec]
    held_out: list[str]
    jobs: list[TeamJob] = field(default_factory=list)


def _make_env(env_id: str, env_kwargs: dict[str, Any], opponent: Any) -> Any:
    return make_team_env(env_id, opponent=opponent(), **env_kwargs)


def plan_team_evaluation(env_id: str, env_kwargs: dict[str, Any], controllers: Sequence[str], models: Sequence[str],
                         opponents: Sequence[str] | None, held_out: Sequence[str], threads: int = 1) -> TeamPlan:
    """Resolve and check a team evaluation (module docstring).

    :param env_id: a team task or registered team id.
    :param env_kwargs: ``make_team_env`` options (``--opt``).
    :param controllers: the learners (``--controller``).
    :param models: the zips of ``tesac`` / ``sac`` learners (``--model``).
    :param opponents: the opponents (``--opponents``); None: every heuristic of the other side but
        ``hold_course``.
    :param held_out: opponents not met in training (``--held-out``), appended to the opponents if missing.
    :param threads: torch intra-op threads (set before a model is loaded).
    :raises ValueError: naming the bad value.
    """
    try:
        probe = make_team_env(env_id, **env_kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"could not build the team env {env_id!r} with {env_kwargs}: {exc}") from exc
    task, side, other = probe.task, probe.learning_team, probe.opponent_team
    learners = resolve_learners(list(controllers), list(models), task, side)
    names = list(opponents) if opponents is not None else [h for h in heuristics_for(task, other)
                                                              if h != "hold_course"]
    names += [h for h in held_out if h not in names]
    opps = resolve_opponents(names, task, other)
    held = [s.label for s in opps if s.value in held_out]
    if held and len(held) == len(opps):
        raise ValueError(f"--held-out: every opponent ({', '.join(held)}) is held out; the strategy degradation "
                         "needs at least one opponent met in training in --opponents")
    loaded: dict[str, Any] = {}
    if any(s.kind == "model" for s in (*learners, *opps)):
        import torch

        torch.set_num_threads(threads)
    plan = TeamPlan(env_id, dict(env_kwargs), task, side, learners, opps, held)
    make_learners = [_factory(spec, loaded, probe) for spec in learners]
    make_opponents = [_factory(spec, loaded, probe) for spec in opps]
    for learner, make_learner in zip(learners, make_learners):
        for opp, make_opponent in zip(opps, make_opponents):
            plan.jobs.append(TeamJob(learner.label, opp.label, make_learner,
                                     functools.partial(_make_env, env_id, plan.env_kwargs, make_opponent)))
    return plan


def _factory(spec: TeamSpec, loaded: dict[str, Any], probe: Any) -> Any:
    """The spec's policy builder; a model is loaded (once) and checked against the env's observation space."""
    try:
        factory = spec.factory(loaded)
    except Exception as exc:  # a zip that is not an SB3 model
        raise ValueError(f"{spec.label}: could not load the model {spec.value!r}: {type(exc).__name__}: "
                         f"{exc}") from exc
    if spec.kind == "model":
        check_observation_space(loaded[spec.value], probe, f"model {spec.value!r}")
    return factory


def run_team_plan(plan: TeamPlan, out: Path, jsonl: Path, *, command: Sequence[str], seeds: Sequence[int],
                  episodes: int, max_steps: int = 100_000, episode_plots: int = 2, failed_only: bool = False,
                  plots: bool = True, progress: bool = True, episode_folder: str = "episodes") -> int:
    """Play the plan's jobs and write every output into ``out`` (module docstring).

    :param plan: a checked plan (:func:`plan_team_evaluation`).
    :param out: the output folder (exists).
    :param jsonl: its ``episodes.jsonl`` (fresh).
    :param command: the command line, for ``results.json``.
    :param seeds: evaluation seeds.
    :param episodes: episodes per seed, learner and opponent.
    :param max_steps: per-episode step guard.
    :param episode_plots: pictures per (learner, opponent, seed); 0: none.
    :param failed_only: picture only episodes with a non-compliant encounter with a neutral.
    :param plots: write ``win_rates.png``.
    :param progress: show a progress bar.
    :param episode_folder: sub-folder of the pictures.
    :return: the exit code: 0, 1 when an episode crashed, 130 when interrupted.
    """
    console = Console()
    total = len(plan.jobs) * len(seeds) * episodes
    bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   TimeRemainingColumn(), console=console, disable=not progress)
    plotter = None
    with bar:
        task = bar.add_task("evaluating", total=total)

        def on_episode(r: dict[str, Any]) -> None:
            bar.update(task, advance=1, description=f"{r['learner']} v {r['opponent']} seed {r['seed']}")
            if r.get("status") == "error":
                bar.console.print(f"[red]episode crashed: {escape(r['learner'])} v {escape(r['opponent'])}, seed "
                                  f"{r['seed']}, episode {r['episode']}, reset seed {r['reset_seed']}: "
                                  f"{escape(r['error'])}")

        if episode_plots > 0:
            plotter = TeamEpisodePlotter(out / episode_folder, episode_plots, failed_only,
                                         on_error=lambda msg: bar.console.print(f"[yellow]{escape(msg)}"))
        run = run_team_evaluation(plan.jobs, seeds, episodes, jsonl, max_steps, on_episode, plotter)
    summary = team_summary(run.records)
    degradation = team_degradation(summary, plan.held_out)
    settings = {
        "env": plan.env_id, "env_kwargs": plan.env_kwargs, "task": plan.task, "learning_team": plan.learning_team,
        "episodes": episodes, "seeds": list(seeds),
        "learners": [{"name": s.label, "kind": s.kind, "spec": s.value} for s in plan.learners],
        "opponents": [{"name": s.label, "kind": s.kind, "spec": s.value} for s in plan.opponents],
        "held_out": plan.held_out,
        "seeding": "reset seed = SeedSequence([seed, episode]).generate_state(1)[0]; learner rng = "
                   "default_rng(reset seed); a fresh learner per (learner, opponent)",
        "interrupted": run.interrupted, "episode_plots": episode_plots, "episode_plots_failed": failed_only,
    }
    title = f"{plan.env_id}: {len(seeds)} seeds × {episodes} episodes per learner and opponent"
    write_team_results_json(out / "results.json", command=command, settings=settings, summary=summary,
                            degradation=degradation, records=run.records)
    (out / "results.md").write_text(team_summary_markdown(summary, degradation, title, plan.held_out),
                                    encoding="utf-8")
    write_team_summary_csv(out / "results.csv", summary)
    write_episodes_csv(out / "episodes.csv", run.records)
    if plots:
        try:
            plot_team_rates(summary, out / "win_rates.png", plan.held_out)
        except Exception as exc:  # a plotting problem must not hide the results
            console.print(f"[yellow]plot not written: {type(exc).__name__}: {exc}")
    print_team_tables(summary, degradation, console, title, plan.held_out)
    for f in run.failures:
        console.print(f"[red]crashed: {escape(f['learner'])} v {escape(f['opponent'])} seed {f['seed']} episode "
                      f"{f['episode']} (reset seed {f['reset_seed']}): {escape(f['error'])}")
    console.print(f"results in {out}/ (results.md, results.json, results.csv, episodes.csv, episodes.jsonl"
                  + (", win_rates.png)" if plots else ")"))
    if plotter is not None:
        for msg in plotter.errors:
            console.print(f"[yellow]{escape(msg)}")
        console.print(f"episode pictures in {out / episode_folder}/: {len(plotter.written)} written"
                      + (f", [yellow]{len(plotter.errors)} not written" if plotter.errors else ""))
    if run.interrupted:
        return 130
    return 1 if run.failures else 0
