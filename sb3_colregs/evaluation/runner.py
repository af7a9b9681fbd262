"""Running controllers on seeded episodes: one episode, and the whole evaluation loop.

Seeding: episode ``e`` of seed ``s`` resets the env with ``SeedSequence([s, e])`` (``[s, case, e]`` for an
Imazu case), its first 32-bit word (:func:`episode_seed`). Every controller therefore meets the same scenarios
(the scenario and the traffic are drawn at reset from that seed); seeds and episodes give independent streams.

The loop writes every finished (or crashed) episode at once as one JSON line (``episodes.jsonl``) so that a
crash or an interrupt never loses the episodes already run. A crash inside an episode (controller or env) is
caught, recorded with its controller, seed, episode, case and reset seed, reported, and the loop goes on.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.colregs.scoring import RULES
from sb3_colregs.control.base import Controller

#: Per-encounter fields copied into an episode record (the full results stay in ``info["episode_metrics"]``).
_ENCOUNTER_KEYS = ("target", "role", "compliant", "failed_rules", "score", "rule_scores", "head_on_doubt",
                   "overridden_by")


def episode_seed(seed: int, episode: int, case: int | None = None) -> int:
    """The env reset seed of episode ``episode`` of evaluation seed ``seed`` (module docstring).

    :param seed: evaluation seed, >= 0.
    :param episode: episode index, >= 0.
    :param case: Imazu case or None.
    :return: a seed in [0, 2³²).
    """
    entropy = [int(seed), int(episode)] if case is None else [int(seed), int(case), int(episode)]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def _num(x: Any) -> float | None:
    """A finite float or None (JSON has no inf/NaN)."""
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def jsonable(obj: Any) -> Any:
    """Recursively convert numpy scalars/arrays and non-finite floats (→ None) to plain JSON types."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _num(obj)
    return obj


def run_episode(env: Any, controller: Controller, reset_seed: int, max_steps: int = 100_000
                ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run one episode to its end and time every controller call.

    :param env: a ColregsNav env (possibly wrapped); it must put ``episode_metrics`` into the last ``info``.
    :param controller: the controller.
    :param reset_seed: the env reset seed.
    :param max_steps: guard against an env that never ends (RuntimeError).
    :return: ``(record, sample)``: the flat episode record (:mod:`~sb3_colregs.evaluation.aggregate`) and a
        plotting sample (trajectory, islands, route, goal, area, outcome and the env's COLREGs thresholds).
    """
    obs, _ = env.reset(seed=int(reset_seed))
    controller.reset(env)
    times = []
    perf = time.perf_counter
    start = perf()
    info: dict[str, Any] = {}
    for _ in range(max_steps):
        t0 = perf()
        action = controller.act(env, obs)
        times.append(perf() - t0)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    else:
        raise RuntimeError(f"the episode did not end within max_steps = {max_steps}")
    wall = perf() - start
    if "episode_metrics" not in info:
        raise RuntimeError("the env did not report info['episode_metrics'] at the end of the episode")
    m = info["episode_metrics"]
    u = env.unwrapped
    traj = u.world.trajectory()
    ms = 1e3 * np.asarray(times)
    dcpa = [v for v in (m.get("min_dcpa_m") or []) if v is not None]
    comp = m.get("compliance") or {}
    encounters = comp.get("encounters", [])
    record = {
        "scenario": m.get("scenario"),
        "success": bool(m["success"]),
        "collision": bool(m["collision"]),
        "grounding": bool(m["grounding"]),
        "timeout": bool(m["timeout"]),
        "out_of_area": bool(m.get("out_of_area", False)),
        "path_length_m": _num(m["path_length_m"]),
        "mean_abs_curvature_rad_per_m": _num(m["mean_abs_curvature_rad_per_m"]),
        "energy_mj": _num(m["energy_mj"]),
        "duration_s": _num(m.get("duration_s")),
        "min_range_m": _num(m.get("min_range_m")),
        "min_dcpa_m": _num(min(dcpa)) if dcpa else None,
        "min_range_per_target_m": jsonable(m.get("min_range_per_target_m", [])),
        "min_dcpa_per_target_m": jsonable(m.get("min_dcpa_m", [])),
        "compliance_rate": _num(m.get("compliance_rate")),
        "compliance_score": _num(m.get("compliance_score", comp.get("mean_score"))),
        "n_encounters": int(m.get("n_encounters") or 0),
        "n_compliant": int(comp.get("n_compliant") or 0),
        **{f"fail_{rule}": sum(rule in (e.get("failed_rules") or ()) for e in encounters) for rule in RULES},
        "encounters": jsonable([{k: e.get(k) for k in _ENCOUNTER_KEYS} for e in encounters]),
        "episode_return": _num(m.get("episode_return")),
        "n_replans": m.get("n_replans"),
        "steps": len(times),
        "n_calls": len(times),
        "decision_ms_mean": float(ms.mean()) if ms.size else None,
        "decision_ms_p50": float(np.percentile(ms, 50)) if ms.size else None,
        "decision_ms_p95": float(np.percentile(ms, 95)) if ms.size else None,
        "decision_ms_max": float(ms.max()) if ms.size else None,
        "wall_s": wall,
        "start_position": traj.position[0, 0].tolist(),
        "final_position": traj.position[-1, 0].tolist(),
    }
    sample = {
        "trajectory": traj,
        "islands": [np.asarray(p.exterior.coords) for p in u.world.chart.islands],
        "route": np.asarray(u.coordinator.route),
        "goal": np.asarray(u.world.goal),
        "area": tuple(u.world.chart.area),
        "outcome": _outcome(record),
        "colregs_config": u.world.config.colregs,
    }
    return record, sample


def _outcome(r: dict[str, Any]) -> str:
    for key in ("success", "collision", "grounding", "out_of_area", "timeout"):
        if r.get(key):
            return key
    return "ended"


@dataclass
class Job:
    """One controller to evaluate.

    :param name: unique label in the tables.
    :param controller: the controller.
    """

    name: str
    controller: Controller


@dataclass
class EvaluationRun:
    """What :func:`run_evaluation` produced.

    :param records: every episode record (crashed ones with ``status == "error"``), in run order.
    :param samples: per controller, ``{(seed, case, episode): sample}`` for the plotted episodes.
    :param interrupted: the loop was stopped by KeyboardInterrupt.
    """

    records: list[dict[str, Any]] = field(default_factory=list)
    samples: dict[str, dict[tuple[Any, ...], dict[str, Any]]] = field(default_factory=dict)
    interrupted: bool = False

    @property
    def failures(self) -> list[dict[str, Any]]:
        """The crashed episodes."""
        return [r for r in self.records if r.get("status") == "error"]


def run_evaluation(
    jobs: Sequence[Job],
    make_env: Callable[[int | None], Any],
    seeds: Sequence[int],
    episodes: int,
    cases: Sequence[int] | None = None,
    jsonl_path: str | Path | None = None,
    n_samples: int = 3,
    max_steps: int = 100_000,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
    on_sample: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
) -> EvaluationRun:
    """Run every controller on the same seeded episodes.

    :param jobs: the controllers.
    :param make_env: ``make_env(case)`` builds an env (``case`` None unless ``cases`` is given).
    :param seeds: evaluation seeds (>= 0).
    :param episodes: episodes per seed (per case with ``cases``), >= 1.
    :param cases: Imazu cases, or None.
    :param jsonl_path: append one JSON line per episode here (flushed at once).
    :param n_samples: keep the plotting samples of this many episodes of the first seed per controller.
    :param max_steps: per-episode step guard.
    :param on_episode: called with each record (progress reporting).
    :param on_sample: called with ``(record, sample)`` of each finished episode right after its record is
        written, e.g. to picture it (:class:`~sb3_colregs.evaluation.episode_plot.EpisodePlotter`) while its
        trajectory is at hand (not for crashed episodes). It should not raise: an exception propagates out of the
        loop (the episodes run so far are in ``jsonl_path`` already).
    :return: the :class:`EvaluationRun`.
    """
    run = EvaluationRun()
    envs: dict[int | None, Any] = {}
    out = open(jsonl_path, "a", encoding="utf-8") if jsonl_path is not None else None
    case_list: list[int | None] = list(cases) if cases else [None]
    try:
        for job in jobs:
            run.samples[job.name] = {}
            for s_idx, seed in enumerate(seeds):
                kept = 0
                for case in case_list:
                    if case not in envs:
                        envs[case] = make_env(case)
                    env = envs[case]
                    for e in range(episodes):
                        reset_seed = episode_seed(seed, e, case)
                        head = {"controller": job.name, "seed": int(seed), "episode": e, "case": case,
                                "reset_seed": reset_seed}
                        sample: dict[str, Any] | None = None
                        try:
                            record, sample = run_episode(env, job.controller, reset_seed, max_steps)
                            record = {**head, "status": "ok", **record}
                            if s_idx == 0 and kept < n_samples:
                                run.samples[job.name][(seed, case, e)] = sample
                                kept += 1
                        except Exception as exc:  # a crash must not lose the other episodes
                            record = {**head, "status": "error", "error": f"{type(exc).__name__}: {exc}",
                                      "traceback": traceback.format_exc()}
                        run.records.append(record)
                        if out is not None:
                            out.write(json.dumps(jsonable(record)) + "\n")
                            out.flush()
                        if on_sample is not None and sample is not None:
                            on_sample(record, sample)
                        sample = None  # not kept unless it is one of run.samples
                        if on_episode is not None:
                            on_episode(record)
    except KeyboardInterrupt:
        run.interrupted = True
    finally:
        if out is not None:
            out.close()
        for env in envs.values():
            env.close()
    return run
