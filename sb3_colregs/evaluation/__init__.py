"""Evaluation harness: run controllers on seeded episodes, aggregate the paper's Table 5 metrics, write outputs.

The CLI is :mod:`sb3_colregs.evaluate` (``python -m sb3_colregs.evaluate``). Its team path (a team task as
``--env``) lives in the ``team_*`` modules: ``team_specs`` (learners and opponents checked), ``team_runner`` (the
episode loop), ``team_aggregate`` (win / loss / draw with Wilson intervals, degradation), ``team_outputs``,
``team_plots`` and ``team_cli``; they are not re-exported here because they import torch (a model learner).
"""

from sb3_colregs.evaluation.aggregate import METRICS, aggregate, mean_std, per_case, seed_metrics
from sb3_colregs.evaluation.episode_plot import EpisodePlotter, plot_episode, save_episode_plot
from sb3_colregs.evaluation.runner import EvaluationRun, Job, episode_seed, run_episode, run_evaluation

__all__ = [
    "METRICS",
    "EpisodePlotter",
    "EvaluationRun",
    "Job",
    "aggregate",
    "episode_seed",
    "mean_std",
    "per_case",
    "plot_episode",
    "run_episode",
    "run_evaluation",
    "save_episode_plot",
    "seed_metrics",
]
