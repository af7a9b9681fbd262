"""Nothing lost: interrupts save the model reached so far, saves are atomic, setup errors are messages."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from stable_baselines3 import SAC

from sb3_colregs.tesac import TESAC
from sb3_colregs.train import main
from sb3_colregs.training import TrainConfig, train
from sb3_colregs.training.safe_save import atomic_save

SHORT = {"scenario_kwargs": {"route_length": [1500.0, 2000.0], "n_islands": 1}}
TINY = ["--algo", "tesac", "--env", "ColregsStatic-v0", "--env-kwargs", json.dumps(SHORT), "--eval-freq", "0",
        "--save-freq", "0", "--buffer-size", "1000", "-v", "0"]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _config(tmp_path: Path, **kw) -> TrainConfig:
    base = dict(algo="tesac", env_id="ColregsStatic-v0", env_kwargs=SHORT, eval_freq=0, save_freq=0, buffer_size=1000,
                verbose=0, log_folder=tmp_path, n_timesteps=200, learning_starts=50)
    return TrainConfig(**{**base, **kw})


def test_interrupt_during_behaviour_cloning_saves_the_model(tmp_path, monitor=None):
    import sb3_colregs.tesac.demonstrations as demos

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    original = demos.pretrain_actor
    demos.pretrain_actor = interrupted
    try:
        with pytest.raises(KeyboardInterrupt):
            train(_config(tmp_path, demo_episodes=1, bc_steps=100))
    finally:
        demos.pretrain_actor = original
    saved = list(tmp_path.glob("tesac/*/interrupted.zip"))
    assert len(saved) == 1
    SAC.load(saved[0], buffer_size=1)  # a complete, loadable zip


def test_sigterm_during_training_saves_the_model(tmp_path):
    # In a child process: a callback sends SIGTERM to its own process mid-training (pytest workers must not get it).
    script = textwrap.dedent(f"""
        import os, signal, sys
        import torch
        torch.set_num_threads(1)
        from stable_baselines3.common.callbacks import BaseCallback
        import sb3_colregs.training.recipe as recipe
        from sb3_colregs.training import TrainConfig, train

        class Term(BaseCallback):
            def _on_step(self):
                if self.num_timesteps == 120:
                    os.kill(os.getpid(), signal.SIGTERM)
                return True

        original = recipe._callbacks
        recipe._callbacks = lambda *a, **k: [*original(*a, **k), Term()]
        try:
            train(TrainConfig(algo="tesac", env_id="ColregsStatic-v0", env_kwargs={SHORT!r}, eval_freq=0, save_freq=0,
                              buffer_size=1000, verbose=0, log_folder={str(tmp_path)!r}, n_timesteps=100000,
                              learning_starts=110))
        except BaseException as exc:
            print(type(exc).__name__)
            sys.exit(3)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert out.returncode == 3 and "TrainingTerminated" in out.stdout, out.stderr[-2000:]
    saved = list(tmp_path.glob("tesac/*/interrupted.zip"))
    assert len(saved) == 1
    assert SAC.load(saved[0], buffer_size=1).num_timesteps >= 120


def test_atomic_save_keeps_the_old_file_when_the_save_fails(tmp_path):
    target = tmp_path / "best_model.zip"
    target.write_bytes(b"previous")

    class Broken:
        def save(self, path):
            Path(path).write_bytes(b"half a zi")
            raise KeyboardInterrupt  # a second Ctrl-C during the save

    with pytest.raises(KeyboardInterrupt):
        atomic_save(Broken(), target)
    assert target.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best_model.zip"]  # no temporary file left


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--device", "banana"], "error: device 'banana'"),
        (["--env", "CartPole-v1"], "is not a ColregsNav env"),
    ],
)
def test_setup_errors_are_messages_and_leave_no_run_folder(tmp_path, capsys, extra, message):
    argv = [*TINY, "--n-timesteps", "100", "--log-folder", str(tmp_path), *extra]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert message in str(exc.value) + capsys.readouterr().err
    assert not list(tmp_path.glob("*/*"))  # no run folder left behind


def test_unusable_log_folder_and_corrupt_checkpoint_are_messages(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(SystemExit, match="cannot create the run folder"):
        main([*TINY, "--n-timesteps", "100", "--log-folder", str(blocker / "logs")])
    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(SystemExit, match="not a readable tesac checkpoint"):
        main([*TINY, "--n-timesteps", "100", "--log-folder", str(tmp_path / "logs"), "--load", str(corrupt)])
    assert not list((tmp_path / "logs").glob("*/*"))


def test_tesac_load_refuses_a_flattened_mlp_sac(tmp_path):
    path = main(["--algo", "sac", "--env", "ColregsStatic-v0", "--env-kwargs", json.dumps(SHORT), "--n-timesteps",
                 "60", "--learning-starts", "30", "--eval-freq", "0", "--save-freq", "0", "--buffer-size", "200",
                 "--log-folder", str(tmp_path), "-v", "0"])
    with pytest.raises(ValueError, match=r"not a TE-SAC checkpoint.*FlattenExtractor.*SAC\.load"):
        TESAC.load(path, buffer_size=1)
