"""Nothing lost: a run resumed from a checkpoint and its resume bundle is the run continued.

One uninterrupted run (120 steps, checkpoints with bundles every 60) is the reference; the resumed runs must
continue its step counter, replay buffer, PER priorities and β, curriculum phase, and end with its parameters.
"""

from __future__ import annotations

import dataclasses
import json
import pickle
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl

import sb3_colregs.tesac.callbacks as curriculum_module
import sb3_colregs.training.recipe as recipe
from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.scenarios import generate
from sb3_colregs.tesac import TESAC
from sb3_colregs.tesac.buffers import PrioritizedFrameReplayBuffer
from sb3_colregs.tesac.callbacks import CurriculumPhase
from sb3_colregs.train import main, parse_args
from sb3_colregs.training import SetupError, TrainConfig, find_resume_point, resume_config, train
from sb3_colregs.training.resume import load_state
from sb3_colregs.training.safe_save import atomic_write

SHORT = {"route_length": [1500.0, 2000.0], "n_islands": 1}
# The checkpoint at N/2 falls inside the first (seeded) episode, which the resume must replay.
ENV_KWARGS = {"scenario_kwargs": SHORT}
N, HALF = 120, 60


def _config(log_folder: Path, **kw: Any) -> TrainConfig:
    # buffer_size 100 < N: the circular buffer wraps after the resume point, zeroing the priorities it overwrites.
    base = dict(algo="tesac", env_id="ColregsStatic-v0", env_kwargs=ENV_KWARGS, n_envs=1, eval_freq=0,
                save_freq=HALF, buffer_size=100, learning_starts=40, n_timesteps=N, verbose=0, log_folder=log_folder,
                save_replay_buffer=True)
    return TrainConfig(**{**base, **kw})


class _Probe(BaseCallback):
    """Records, at the start of training, what the run starts from (after a resume: what it restored)."""

    def __init__(self, seen: dict[str, Any]) -> None:
        super().__init__(0)
        self.seen = seen

    def _on_training_start(self) -> None:
        buffer = self.model.replay_buffer
        self.seen.update(num_timesteps=self.model.num_timesteps, per_beta=self.model.per_beta,
                         buffer=pickle.loads(pickle.dumps(buffer)))

    def _on_step(self) -> bool:
        return True


def _train_probed(config: TrainConfig) -> tuple[Any, dict[str, Any]]:
    seen: dict[str, Any] = {}
    original = recipe._callbacks
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(recipe, "_callbacks", lambda *a, **k: [*original(*a, **k), _Probe(seen)])
        result = train(config)
    return result, seen


def _parameters(path: Path) -> dict[str, th.Tensor]:
    model = TESAC.load(path, buffer_size=1, device="cpu")
    state = {f"policy.{k}": v for k, v in model.policy.state_dict().items()}
    for name in ("actor", "critic"):
        for key, value in getattr(model, name).optimizer.state_dict()["state"].items():
            state.update({f"{name}.opt.{key}.{k}": v for k, v in value.items() if isinstance(v, th.Tensor)})
    state["log_ent_coef"] = model.log_ent_coef.detach()
    return state


def _assert_same_parameters(a: Path, b: Path) -> None:
    pa, pb = _parameters(a), _parameters(b)
    assert pa.keys() == pb.keys()
    differ = [k for k in pa if not th.equal(pa[k], pb[k])]
    assert not differ, f"{len(differ)} of {len(pa)} tensors differ, e.g. {differ[:3]}"


def _assert_same_buffer(a: PrioritizedFrameReplayBuffer, b: PrioritizedFrameReplayBuffer) -> None:
    assert (a.pos, a.full, a.size()) == (b.pos, b.full, b.size())
    for key in a.frames:
        np.testing.assert_array_equal(a.frames[key], b.frames[key])
        np.testing.assert_array_equal(a.next_frames[key], b.next_frames[key])
    for name in ("actions", "rewards", "dones", "timeouts", "episode_steps", "levels"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.tree.priorities, b.tree.priorities)
    assert (a.tree.total, a.tree.min, a.tree.count) == (b.tree.total, b.tree.min, b.tree.count)
    assert (a.max_priority, a.mean_priority, a.beta) == (b.max_priority, b.mean_priority, b.beta)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def first_run(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The uninterrupted reference run: N steps, a checkpoint and a bundle at N/2 and at N, the final bundle."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        return train(_config(tmp_path_factory.mktemp("first")))
    finally:
        th.set_num_threads(threads)


def test_prioritized_buffer_round_trips_through_sb3_save_replay_buffer(tmp_path):
    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    buffer = PrioritizedFrameReplayBuffer(40, env.observation_space, env.action_space, device="cpu", seed=3)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(60):  # wraps around: overwritten windows get priority 0
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        nxt, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        info = {**info, "TimeLimit.truncated": truncated and not terminated}
        buffer.add({k: v[None] for k, v in obs.items()}, {k: v[None] for k, v in nxt.items()}, action[None],
                   np.array([reward]), np.array([done]), [info])
        obs = nxt if not done else env.reset()[0]
        sample = buffer.sample(8)
        buffer.update_priorities(sample.indices, rng.normal(size=8))
    save_to_pkl(tmp_path / "buffer.pkl", buffer)  # what SB3's model.save_replay_buffer does
    restored = load_from_pkl(tmp_path / "buffer.pkl")
    _assert_same_buffer(buffer, restored)
    a, b = buffer.sample(16), restored.sample(16)  # same generator state: same draws, weights and windows
    np.testing.assert_array_equal(a.indices, b.indices)
    assert th.equal(a.weights, b.weights)
    assert all(th.equal(a.observations[k], b.observations[k]) for k in a.observations)


def test_a_resumed_run_is_the_run_continued(first_run, tmp_path):
    run = first_run.run_dir
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [
        "tesac_120_steps.resume", "tesac_120_steps.zip", "tesac_60_steps.resume", "tesac_60_steps.zip"]
    assert (run / "ColregsStatic-v0.resume").is_file() and not list(run.rglob(".*tmp*"))
    checkpoint = run / "checkpoints" / "tesac_60_steps.zip"
    saved = load_state(find_resume_point(checkpoint))["replay_buffer"]
    saved_beta = TESAC.load(checkpoint, buffer_size=1, device="cpu").per_beta

    resumed, seen = _train_probed(resume_config(checkpoint, log_folder=tmp_path))
    # The step counter continues: learn ran for the remaining N/2 steps only.
    assert seen["num_timesteps"] == HALF and resumed.timesteps == N
    # The replay buffer, its priorities and β are those saved.
    assert saved.size() == HALF
    _assert_same_buffer(seen["buffer"], saved)
    assert seen["per_beta"] == saved_beta == saved.beta
    # ... and it ends where the uninterrupted run ended: same weights, optimisers, entropy coefficient, buffer.
    _assert_same_parameters(first_run.model_path, resumed.model_path)
    final_a = load_state(find_resume_point(first_run.model_path))["replay_buffer"]
    final_b = load_state(find_resume_point(resumed.model_path))["replay_buffer"]
    assert final_b.full  # wrapped after the resume
    _assert_same_buffer(final_a, final_b)
    # Logs go to a new run folder that names what it continued.
    config = yaml.safe_load((resumed.run_dir / "config.yml").read_text())
    assert config["resumed_from"]["timesteps"] == HALF and config["resumed_from"]["run_dir"] == str(run.resolve())
    summary = json.loads((resumed.run_dir / "summary.json").read_text())
    assert summary["timesteps"] == N and summary["resumed_from"].endswith("tesac_60_steps.resume")
    assert sorted(p.name for p in (resumed.run_dir / "checkpoints").iterdir()) == [
        "tesac_120_steps.resume", "tesac_120_steps.zip"]  # the next checkpoint falls at the same step


def _short_scenario(path: Path, generator: str, **kwargs: Any) -> str:
    """A scenario file drawn from ``generator`` with a 30 s time limit: 30-step episodes, so that evaluations are
    cheap and training episodes end (and restart unseeded, from the env's generator) around the checkpoint."""
    spec = generate(generator, np.random.default_rng(0), **kwargs)
    dataclasses.replace(spec, time_limit=30.0).save(path)
    return str(path)


def test_the_curriculum_phase_continues(tmp_path, monkeypatch):
    # Phase 1's criterion ("success rate >= 0") holds at the first evaluation (step 40); phase 2's never does.
    phases = (
        CurriculumPhase("p1", _short_scenario(tmp_path / "static.yml", "static", **SHORT), "success_rate", ">=", 0.0),
        CurriculumPhase("p2", _short_scenario(tmp_path / "dynamic.yml", "dynamic", n_targets=1, **SHORT),
                        "collision_rate", "<", -1.0),
    )
    monkeypatch.setattr(curriculum_module, "PAPER_PHASES", phases)
    config = _config(tmp_path / "first", env_kwargs={}, n_timesteps=80, save_freq=40, eval_freq=40,
                     eval_episodes=1, curriculum=True)
    first = train(config)
    history = [json.loads(line) for line in (first.run_dir / "curriculum.jsonl").read_text().splitlines()]
    assert [(h["timesteps"], h["phase"], h["advanced_to"]) for h in history] == [(40, "p1", "p2"), (80, "p2", None)]

    point = find_resume_point(first.run_dir / "checkpoints" / "tesac_40_steps.zip")
    assert point.meta["curriculum_phase"] == "p2"
    # At the checkpoint the training env is 10 steps into its second episode, started before the switch.
    record = load_state(point)["envs"]["train"]["envs"][0]
    assert record["episode"]["seed"] is None and len(record["episode"]["actions"]) == 10
    assert record["episode"]["scenario"][0] == phases[0].scenario and record["scenario"][0] == phases[1].scenario
    resumed = train(resume_config(point.bundle, log_folder=tmp_path / "resumed"))
    # The resumed run starts in phase 2, keeps the history and evaluates at the same steps with the same results
    # (the evaluation envs' random states are restored too).
    assert [json.loads(line) for line in (resumed.run_dir / "curriculum.jsonl").read_text().splitlines()] == history
    final = load_state(find_resume_point(resumed.model_path))
    assert final["callbacks"]["curriculum"]["phase_index"] == 1
    evaluations = np.load(resumed.run_dir / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [40, 80]  # EvalCallback's history is inherited
    _assert_same_parameters(first.model_path, resumed.model_path)


def test_an_interrupt_writes_a_complete_bundle_and_the_run_resumes_from_it(first_run, tmp_path):
    # In a child process: a callback sends SIGINT (Ctrl-C) to its own process at step 50; training stops at the
    # next rollout start with interrupted.zip and interrupted.resume. Same configuration as the reference run.
    script = textwrap.dedent(f"""
        import os, signal, sys
        from pathlib import Path
        import torch
        torch.set_num_threads(1)
        from stable_baselines3.common.callbacks import BaseCallback
        import sb3_colregs.training.recipe as recipe
        from sb3_colregs.training import TrainConfig, train

        class CtrlC(BaseCallback):
            def _on_step(self):
                if self.num_timesteps == 50:
                    os.kill(os.getpid(), signal.SIGINT)
                return True

        original = recipe._callbacks
        recipe._callbacks = lambda *a, **k: [*original(*a, **k), CtrlC()]
        config = {_config(tmp_path).to_dict()!r}
        try:
            train(TrainConfig(**config))
        except KeyboardInterrupt as exc:
            print("KeyboardInterrupt", exc)
            sys.exit(3)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert out.returncode == 3 and "stopped at a rollout start" in out.stdout, out.stderr[-3000:]
    run = next((tmp_path / "tesac").iterdir())
    assert sorted(p.name for p in run.iterdir() if p.suffix in (".zip", ".resume")) == [
        "interrupted.resume", "interrupted.zip"]
    assert not list(run.rglob(".*tmp*"))  # no temporary file left
    point = find_resume_point(run)  # the folder's latest bundle
    assert point.bundle.name == "interrupted.resume" and point.num_timesteps == 50
    state = load_state(point)
    assert state["replay_buffer"].size() == 50 and state["replay_buffer"].tree.count == 50
    assert set(state["rng"]) >= {"python", "numpy", "torch", "action_space"}
    # The env's record holds the current episode's actions: as many as the buffer's last transition says.
    buffer = state["replay_buffer"]
    last = (buffer.pos - 1) % buffer.buffer_size
    expected = 0 if buffer.dones[last, 0] else int(buffer.episode_steps[last, 0]) + 1
    assert len(state["envs"]["train"]["envs"][0]["episode"]["actions"]) == expected

    # Through the CLI: the run's own options, a new log folder; it ends as the uninterrupted run ended.
    path = main(["--algo", "tesac", "--resume", str(run), "--log-folder", str(tmp_path / "resumed"), "-v", "0"])
    assert TESAC.load(path, buffer_size=1).num_timesteps == N
    _assert_same_parameters(first_run.model_path, path)


def test_bundle_writes_are_atomic(tmp_path):
    target = tmp_path / "interrupted.resume"
    target.write_bytes(b"previous bundle")

    def broken(fh):
        fh.write(b"half a bund")
        raise KeyboardInterrupt  # a second Ctrl-C during the write

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, broken)
    assert target.read_bytes() == b"previous bundle"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["interrupted.resume"]


def test_missing_or_mismatched_bundles_and_changed_options_are_clear_errors(first_run, tmp_path, capsys):
    run = first_run.run_dir
    checkpoint = run / "checkpoints" / "tesac_60_steps.zip"
    base = ["--algo", "tesac", "--log-folder", str(tmp_path), "-v", "0"]
    # A zip without a bundle (a run without --save-replay-buffer).
    lonely = tmp_path / "lonely.zip"
    lonely.write_bytes(checkpoint.read_bytes())
    with pytest.raises(SystemExit):
        parse_args([*base, "--resume", str(lonely)])
    assert "no resume bundle lonely.resume next to it" in capsys.readouterr().err
    # A bundle whose zip was replaced after it was written.
    copied = tmp_path / "copy"
    copied.mkdir()
    (copied / "tesac_60_steps.zip").write_bytes((run / "checkpoints" / "tesac_120_steps.zip").read_bytes())
    (copied / "tesac_60_steps.resume").write_bytes(checkpoint.with_suffix(".resume").read_bytes())
    with pytest.raises(SystemExit):
        parse_args([*base, "--resume", str(copied / "tesac_60_steps.zip")])
    assert "does not match" in capsys.readouterr().err
    # Options that the checkpoint fixed cannot change; the budget, logging and saving can.
    with pytest.raises(SystemExit):
        parse_args([*base, "--resume", str(checkpoint), "--seed", "3"])
    assert "--seed 3 differs from the run being resumed (0)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parse_args([*base, "--resume", str(checkpoint), "--load", str(checkpoint)])
    assert "exclude each other" in capsys.readouterr().err
    config = parse_args([*base, "--resume", str(checkpoint), "--n-timesteps", "500", "--save-freq", "0"])
    assert (config.n_timesteps, config.save_freq, config.seed, config.buffer_size) == (500, 0, 0, 100)
    assert config.env_kwargs == ENV_KWARGS and config.resume == checkpoint.with_suffix(".resume")
    with pytest.raises(SetupError, match="cannot change"):
        resume_config(checkpoint, seed=3)
    with pytest.raises(SetupError, match=r"TrainConfig\.seed is 3, the run had 0"):
        train(replace(resume_config(checkpoint, log_folder=tmp_path), seed=3))
    # The final bundle is at the end of the budget: resuming it needs a larger one.
    with pytest.raises(SetupError, match="nothing left to train"):
        train(resume_config(run, log_folder=tmp_path))
    assert not list(tmp_path.glob("tesac/*"))  # no run folder left behind by the refused resumes
