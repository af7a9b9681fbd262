"""Golden regression: behaviour recorded on the code before the architecture step must not change.

``tests/golden/golden.json`` is written by ``tests/golden/record.py``. It was first recorded on the pre-refactor commit
(3205e6e) and the architecture step reproduced it bit for bit; it was re-recorded once since, on e46ba7c, when the
behaviour changed on purpose (the ordered 5-ship crossing, the dynamic traffic mix, give-way traffic that latches
roles, the Rule 14(c) band and the new scoring). Re-record only for such a documented change. Every comparison is
exact: the observation digests (SHA-256 of every array of every observation), the checkpoints'
float32 actions, and the complete ``info["episode_metrics"]``, the return and a digest of the trajectory of
each episode. By default the suite runs ORCA on all six pinned episodes, each checkpoint on two and DWA on one
(DWA costs ~35 s an episode); ``SB3_COLREGS_GOLDEN=full`` runs all 24 (about 6 minutes on 2 cores), as does
``python tests/golden/record.py --check``.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path
from typing import Any

import pytest

import sb3_colregs  # noqa: F401  (registers the envs)

_HERE = Path(__file__).resolve().parent / "golden"
_spec = importlib.util.spec_from_file_location("golden_record", _HERE / "record.py")
record = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(record)  # type: ignore[union-attr]

GOLDEN: dict[str, Any] = json.loads((_HERE / "golden.json").read_text())
FULL = os.environ.get("SB3_COLREGS_GOLDEN", "") == "full"

#: Episodes checked in the default suite (the others need SB3_COLREGS_GOLDEN=full).
DEFAULT = {
    *(f"orca|{env}|{extra}|{seed}" for env, extra, seed in (
        ("ColregsCrossing-v0", "", 11), ("ColregsCrossing-v0", "", 12), ("ColregsDynamic-v0", "", 21),
        ("ColregsDynamic-v0", "", 22), ("ColregsImazu-v0", "case=10", 31), ("ColregsImazu-v0", "case=17", 32))),
    "tesac_static_cpu|ColregsCrossing-v0||11",
    "tesac_static_cpu|ColregsImazu-v0|case=10|31",
    "tesac_dynamic_cpu|ColregsDynamic-v0||21",
    "tesac_dynamic_cpu|ColregsImazu-v0|case=17|32",
    "dwa|ColregsImazu-v0|case=10|31",
}


def test_golden_file_covers_the_recorded_grid():
    keys = {record.episode_key(env, kw, seed, c) for env, kw, seed in record.EPISODES for c in record.CONTROLLERS}
    assert set(GOLDEN["episodes"]) == keys
    assert DEFAULT <= keys


@pytest.fixture(scope="module")
def models() -> dict[str, Any]:
    return {name: record._model(name) for name in record.CONTROLLERS if name.startswith("tesac_")}


@pytest.mark.parametrize("rollout", record.ACTION_ROLLOUTS, ids=lambda r: f"{r[0]}-{r[1]}")
def test_observations_and_checkpoint_actions_unchanged(rollout, models):
    env_id, seed, n = rollout
    got = json.loads(json.dumps(record.run_actions(env_id, seed, n, models)))
    want = GOLDEN["actions"][f"{env_id}|{seed}"]
    first_obs = next((i for i, (a, b) in enumerate(zip(got["obs_digests"], want["obs_digests"])) if a != b), None)
    assert first_obs is None, f"observation {first_obs} differs"
    for name in models:
        first = next((i for i, (a, b) in enumerate(zip(got["actions"][name], want["actions"][name])) if a != b), None)
        assert first is None, f"{name}: action {first} differs: {got['actions'][name][first]} vs " \
                              f"{want['actions'][name][first]}"


@pytest.mark.parametrize("key", sorted(GOLDEN["episodes"]))
def test_episode_metrics_unchanged(key):
    if key not in DEFAULT and not FULL:
        pytest.skip("full golden set only (SB3_COLREGS_GOLDEN=full)")
    controller, env_id, extra, seed = key.split("|")
    kwargs = {k: int(v) for k, v in (kv.split("=") for kv in extra.split(",") if kv)}
    got = json.loads(json.dumps(record.run_episode(env_id, kwargs, int(seed), controller)))
    want = GOLDEN["episodes"][key]
    diff = sorted(k for k in set(want["metrics"]) | set(got["metrics"])
                  if want["metrics"].get(k) != got["metrics"].get(k))
    assert not diff, f"episode_metrics differ in {diff}"
    assert got == want
