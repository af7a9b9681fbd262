"""Aggregation of episode records into the paper's Table 5 metrics: per seed, then mean ± std over seeds.

An *episode record* is the flat dict that :func:`sb3_colregs.evaluation.runner.run_episode` returns (and that
``episodes.jsonl`` stores one per line): ``controller``, ``seed``, ``episode``, ``success``, ``collision``,
``grounding``, ``timeout``, ``path_length_m``, ``mean_abs_curvature_rad_per_m``, ``energy_mj``,
``min_range_m``, ``min_dcpa_m`` (the smallest over the targets), ``n_encounters``, ``n_compliant``,
``compliance_score`` (mean continuous encounter score), ``fail_<rule>`` (encounters failing each rule of
:data:`~sb3_colregs.colregs.scoring.RULES`), ``decision_ms_mean``, ``decision_ms_p95``, ``n_calls`` (and
``case`` for Imazu runs). Records with ``status == "error"`` (a crashed episode) are counted in ``n_failed``
and left out of every metric.

Per seed (all the seed's finished episodes):

==============================  ==========================================================================
``success_rate_pct``            100 × mean(success)
``compliance_rate_pct``         100 × Σ n_compliant / Σ n_encounters (pooled encounters; None without any)
``compliance_score_pct``        100 × Σ encounter scores / Σ n_encounters (continuous, pooled alike)
``failures_<rule>``             Σ encounters failing the rule (8, 13–17, safety) over the episodes
``collision_rate_pct``          100 × mean(collision); likewise ``grounding_rate_pct``, ``timeout_rate_pct``,
                                ``out_of_area_rate_pct`` (left the chart: the episode's other way to fail)
``path_length_km``              mean path length of the *successful* episodes, km (None without success)
``curvature_1e-3_rad_per_m``    mean |curvature| of the successful episodes, 10⁻³ rad/m
``energy_mj``                   mean energy of the successful episodes (MJ per task)
``min_dcpa_nm``                 mean over episodes (with targets) of the smallest predicted DCPA, nm
``min_range_m``                 mean over episodes (with targets) of the realised minimum range, m
``decision_ms``                 mean wall-clock time per controller call (pooled over calls: Σ mean·n / Σ n)
``decision_ms_p95``             mean over episodes of the per-episode 95th percentile
==============================  ==========================================================================

Over seeds: the mean and the sample standard deviation (ddof = 1) of the per-seed values that exist (None
with fewer than two); ``per_seed`` keeps the per-seed values in seed order. Per controller also the totals
over all its finished episodes: ``n_encounters``, ``n_compliant`` and ``rule_failures`` ({rule: encounters
failing it}).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from sb3_colregs.colregs.scoring import RULES
from sb3_colregs.envs.metrics import pooled_compliance_rate, pooled_compliance_score
from sb3_colregs.units import NM

#: Aggregate metrics in table order: key, label.
METRICS: tuple[tuple[str, str], ...] = (
    ("success_rate_pct", "Task success rate (%)"),
    ("compliance_rate_pct", "COLREGs compliance rate (%)"),
    ("compliance_score_pct", "COLREGs compliance score (%, continuous)"),
    ("collision_rate_pct", "Collision rate (%)"),
    ("grounding_rate_pct", "Grounding rate (%)"),
    ("timeout_rate_pct", "Timeout rate (%)"),
    ("out_of_area_rate_pct", "Out-of-area rate (%)"),
    ("path_length_km", "Average path length (km, successful)"),
    ("curvature_1e-3_rad_per_m", "Average path curvature (10⁻³ rad/m, successful)"),
    ("energy_mj", "Energy (MJ/task, successful)"),
    ("min_dcpa_nm", "Average minimum DCPA (nm)"),
    ("min_range_m", "Average minimum range (m)"),
    ("decision_ms", "Average decision time (ms)"),
    ("decision_ms_p95", "Decision time p95 (ms)"),
    *((f"failures_{rule}", f"Rule {rule} failures (encounters per seed)" if rule != "safety"
       else "Safety-domain failures (encounters per seed)") for rule in RULES),
)


def _finite(x: Any) -> bool:
    return x is not None and not isinstance(x, bool) and math.isfinite(float(x))


def _mean(values: Iterable[Any]) -> float | None:
    vals = [float(v) for v in values if _finite(v)]
    return sum(vals) / len(vals) if vals else None


def finished(records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records of episodes that ran to the end (no ``status == "error"``)."""
    return [r for r in records if r.get("status", "ok") != "error"]


def rule_failures(record: dict[str, Any]) -> dict[str, int] | None:
    """Encounters of one episode record failing each rule: the ``fail_<rule>`` fields, else counted from the
    record's ``encounters`` list; None for a record that has neither (and has encounters).

    :param record: a finished episode record.
    :return: ``{rule: count}`` for every rule of :data:`RULES`, or None.
    """
    if all(f"fail_{rule}" in record for rule in RULES):
        return {rule: int(record[f"fail_{rule}"] or 0) for rule in RULES}
    encounters = record.get("encounters")
    if encounters is None:
        return dict.fromkeys(RULES, 0) if not record.get("n_encounters") else None
    return {rule: sum(rule in (e.get("failed_rules") or ()) for e in encounters) for rule in RULES}


def _failure_totals(eps: Sequence[dict[str, Any]]) -> dict[str, int | None]:
    """Σ rule failures over episodes; a rule's total is None if any episode's counts are unknown."""
    counts = [rule_failures(r) for r in eps]
    if any(c is None for c in counts):
        return dict.fromkeys(RULES, None)
    return {rule: sum(c[rule] for c in counts if c is not None) for rule in RULES}


def seed_metrics(records: Sequence[dict[str, Any]]) -> dict[str, float | None]:
    """The per-seed metrics (module docstring) of one controller's episodes of one seed.

    :param records: the episode records (errors are skipped).
    :return: ``{metric: value or None}`` plus ``n_episodes``.
    """
    eps = finished(records)
    n = len(eps)
    out: dict[str, float | None] = {k: None for k, _ in METRICS}
    out["n_episodes"] = float(n)
    if n == 0:
        return out
    for key, field in (("success_rate_pct", "success"), ("collision_rate_pct", "collision"),
                       ("grounding_rate_pct", "grounding"), ("timeout_rate_pct", "timeout"),
                       ("out_of_area_rate_pct", "out_of_area")):
        out[key] = 100.0 * sum(bool(r.get(field, False)) for r in eps) / n
    rate = pooled_compliance_rate(eps)
    out["compliance_rate_pct"] = None if rate is None else 100.0 * rate
    score = pooled_compliance_score(eps)
    out["compliance_score_pct"] = None if score is None else 100.0 * score
    for rule, total in _failure_totals(eps).items():
        out[f"failures_{rule}"] = None if total is None else float(total)
    won = [r for r in eps if r.get("success")]
    length = _mean(r.get("path_length_m") for r in won)
    out["path_length_km"] = None if length is None else length / 1000.0
    curv = _mean(r.get("mean_abs_curvature_rad_per_m") for r in won)
    out["curvature_1e-3_rad_per_m"] = None if curv is None else curv * 1e3
    out["energy_mj"] = _mean(r.get("energy_mj") for r in won)
    dcpa = _mean(r.get("min_dcpa_m") for r in eps)
    out["min_dcpa_nm"] = None if dcpa is None else dcpa / NM
    out["min_range_m"] = _mean(r.get("min_range_m") for r in eps)
    calls = [(float(r["decision_ms_mean"]), int(r.get("n_calls") or 0))
             for r in eps if _finite(r.get("decision_ms_mean"))]
    total = sum(c for _, c in calls)
    out["decision_ms"] = sum(m * c for m, c in calls) / total if total else None
    out["decision_ms_p95"] = _mean(r.get("decision_ms_p95") for r in eps)
    return out


def mean_std(values: Sequence[float | None]) -> dict[str, Any]:
    """Mean and sample std (ddof = 1) of the values that exist.

    :param values: per-seed values (None or non-finite are skipped).
    :return: ``{"mean", "std", "n", "per_seed"}``; mean None without values, std None with fewer than two.
    """
    vals = [float(v) for v in values if _finite(v)]
    n = len(vals)
    mean = sum(vals) / n if n else None
    std = math.sqrt(sum((v - mean) ** 2 for v in vals) / (n - 1)) if n >= 2 else None  # type: ignore[operator]
    return {"mean": mean, "std": std, "n": n, "per_seed": [None if not _finite(v) else float(v) for v in values]}


def aggregate(records: Iterable[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per controller: the per-seed metrics and their mean ± std over seeds.

    :param records: episode records of any controllers and seeds (crashed ones included).
    :return: ``{controller: {"seeds": [...], "n_episodes": int, "n_failed": int, "metrics": {metric: mean_std},
        "n_encounters": int, "n_compliant": int, "rule_failures": {rule: int or None}}}``, controllers and seeds in
        order of first appearance.
    """
    by_ctrl: dict[str, dict[Any, list[dict[str, Any]]]] = {}
    failed: dict[str, int] = {}
    for r in records:
        ctrl = str(r["controller"])
        by_ctrl.setdefault(ctrl, {}).setdefault(r["seed"], []).append(r)
        failed[ctrl] = failed.get(ctrl, 0) + (r.get("status", "ok") == "error")
    out: dict[str, dict[str, Any]] = {}
    for ctrl, seeds in by_ctrl.items():
        per_seed = [seed_metrics(eps) for eps in seeds.values()]
        eps = finished(r for rs in seeds.values() for r in rs)
        out[ctrl] = {
            "seeds": list(seeds),
            "n_episodes": int(sum(m["n_episodes"] or 0 for m in per_seed)),
            "n_failed": failed[ctrl],
            "metrics": {k: mean_std([m[k] for m in per_seed]) for k, _ in METRICS},
            "n_encounters": sum(int(r.get("n_encounters") or 0) for r in eps),
            "n_compliant": sum(int(r.get("n_compliant") or 0) for r in eps),
            "rule_failures": _failure_totals(eps),
        }
    return out


def per_case(records: Iterable[dict[str, Any]]) -> dict[str, dict[int, dict[str, Any]]]:
    """Imazu per-case summary per controller, pooled over seeds and episodes.

    :param records: episode records with a ``case`` field.
    :return: ``{controller: {case: {"n", "success_rate_pct", "compliance_rate_pct", "compliance_score_pct",
        "min_range_m"}}}``.
    """
    groups: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for r in finished(records):
        if r.get("case") is None:
            continue
        groups.setdefault(str(r["controller"]), {}).setdefault(int(r["case"]), []).append(r)
    out: dict[str, dict[int, dict[str, Any]]] = {}
    for ctrl, cases in groups.items():
        out[ctrl] = {}
        for case in sorted(cases):
            m = seed_metrics(cases[case])
            out[ctrl][case] = {"n": len(cases[case]), "success_rate_pct": m["success_rate_pct"],
                               "compliance_rate_pct": m["compliance_rate_pct"],
                               "compliance_score_pct": m["compliance_score_pct"], "min_range_m": m["min_range_m"]}
    return out
