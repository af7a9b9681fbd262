"""The training recipe called as a library: a tiny run writes its folder; setup failures raise SetupError."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch as th
import yaml

from sb3_colregs.training import SetupError, TrainConfig, train

SHORT = {"route_length": [1500.0, 2000.0], "n_islands": 1}


@pytest.fixture(autouse=True)
def _one_thread():
    threads = th.get_num_threads()
    yield
    th.set_num_threads(threads)


def test_tiny_library_run_produces_the_final_zip(tmp_path: Path) -> None:
    config = TrainConfig("tesac", env_kwargs={"scenario_kwargs": SHORT}, n_timesteps=120, learning_starts=100,
                         buffer_size=500, eval_freq=0, save_freq=0, log_folder=tmp_path, verbose=0)
    result = train(config)
    assert result.run_dir == tmp_path / "tesac" / "ColregsStatic-v0_1"
    assert result.model_path == result.run_dir / "ColregsStatic-v0.zip" and result.model_path.is_file()
    assert result.timesteps == 120
    record = yaml.safe_load((result.run_dir / "config.yml").read_text(encoding="utf-8"))
    assert record["command"] is None and record["preset"] == "cpu" and record["n_timesteps"] == 120
    assert record["model_kwargs"]["buffer_size"] == 500 and record["model_kwargs"]["learning_starts"] == 100
    summary = json.loads((result.run_dir / "summary.json").read_text(encoding="utf-8"))
    assert summary == {"training_time_s": result.training_time_s, "timesteps": 120, "model": str(result.model_path)}
    assert list((result.run_dir / "monitor").glob("*.monitor.csv"))


def test_setup_failures_raise_before_training(tmp_path: Path) -> None:
    with pytest.raises(SetupError, match="preset"):
        train(TrainConfig("tesac", preset="gpu", log_folder=tmp_path, verbose=0))
    assert not (tmp_path / "tesac").exists()  # the preset is resolved before the run folder is made
    with pytest.raises(SetupError, match="could not create"):
        train(TrainConfig("tesac", env_id="ColregsNav-v0", env_kwargs={"scenario": "nowhere"}, log_folder=tmp_path,
                          verbose=0))
    assert not list(tmp_path.glob("**/*.zip"))


def test_a_curriculum_run_starts_and_demonstrates_in_its_phase_s_scenario() -> None:
    # The first episode and the demonstrations are built before the curriculum callback's first switch, so the
    # env kwargs themselves must carry the starting phase's generator options (here the encounter stage's routes).
    from sb3_colregs.tesac.callbacks import ENCOUNTER_SCENARIO, PAPER_PHASES
    from sb3_colregs.training.recipe import _env_kwargs

    config = TrainConfig(algo="tesac", env_id="ColregsNav-v0", curriculum=True, curriculum_start=3,
                         env_kwargs={"coordination": "role_aware"})
    assert PAPER_PHASES[2].scenario_kwargs == ENCOUNTER_SCENARIO
    assert _env_kwargs(config) == {"coordination": "role_aware", "scenario": "random",
                                   "scenario_kwargs": ENCOUNTER_SCENARIO}
    mine = TrainConfig(algo="tesac", env_id="ColregsNav-v0", curriculum=True, env_kwargs={"scenario": "crossing"})
    assert _env_kwargs(mine) == {"scenario": "crossing"}
