"""Evaluation harness: run controllers on seeded episodes, aggregate the paper's Table 5 metrics, write outputs.

The CLI is :mod:`sb3_colregs.evaluate` (``python -m sb3_colregs.evaluate``).
"""

from sb3_colregs.evaluation.aggregate import METRICS, aggregate, mean_std, per_case, seed_metrics
from sb3_colregs.evaluation.runner import EvaluationRun, Job, episode_seed, run_episode, run_evaluation

__all__ = [
    "METRICS",
    "EvaluationRun",
    "Job",
    "aggregate",
    "episode_seed",
    "mean_std",
    "per_case",
    "run_episode",
    "run_evaluation",
    "seed_metrics",
]
