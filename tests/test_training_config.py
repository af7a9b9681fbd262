"""TrainConfig: the typed options of a training run, validated as ``python -m sb3_colregs.train`` validates flags."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sb3_colregs.train import FLAGS, build_parser, parse_args
from sb3_colregs.training import TrainConfig, TrainConfigError


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"algo": "ppo"}, "algo"),
        ({"env_id": "NoSuchEnv-v0"}, "env_id"),
        ({"encoder": "cnn"}, "encoder"),
        ({"vec_env": "ray"}, "vec_env"),
        ({"seed": "0"}, "seed"),
        ({"n_timesteps": 0}, "n_timesteps"),
        ({"n_envs": 0}, "n_envs"),
        ({"learning_starts": -1}, "learning_starts"),
        ({"buffer_size": 0}, "buffer_size"),
        ({"eval_freq": -1}, "eval_freq"),
        ({"save_freq": -1}, "save_freq"),
        ({"threads": -1}, "threads"),
        ({"eval_episodes": 0}, "eval_episodes"),
        ({"curriculum": 1}, "curriculum"),
        ({"algo": "sac", "prioritized_replay": False}, "algo"),
        ({"algo": "sac", "demo_episodes": 2}, "algo"),
        ({"demo_episodes": -1}, "demo_episodes"),
        ({"demo_episodes": 2, "demo_controller": "expert"}, "demo_controller"),
        ({"demo_controller": "colregs"}, "demo_controller"),
        ({"bc_steps": 100}, "bc_steps"),
        ({"bc_alpha": 2.5}, "bc_alpha"),
        ({"bc_alpha": float("nan"), "demo_episodes": 1}, "bc_alpha"),
        ({"critic_warmup": 10}, "critic_warmup"),
        ({"env_kwargs": [1, 2]}, "env_kwargs"),
        ({"env_kwargs": {"reward": object()}}, "env_kwargs"),
        ({"curriculum": True, "env_id": "ColregsCrossing-v0"}, "curriculum"),
        ({"curriculum_start": 2}, "curriculum_start"),
        ({"curriculum": True, "curriculum_start": 4}, "curriculum_start"),
        ({"load": "missing.zip"}, "load"),
        ({"hyperparams": "missing.yml"}, "hyperparams"),
    ],
)
def test_a_bad_field_raises_a_value_error_naming_it(changes, field) -> None:
    with pytest.raises(ValueError, match=rf"TrainConfig\.{field}\b") as info:
        TrainConfig(**{"algo": "tesac", **changes})
    assert isinstance(info.value, TrainConfigError) and info.value.field == field


def test_the_cli_renders_the_same_rule_with_its_flags() -> None:
    with pytest.raises(TrainConfigError) as info:
        TrainConfig("sac", preset="cpu")
    assert str(info.value) == ("TrainConfig.preset, TrainConfig.encoder, TrainConfig.prioritized_replay=False and "
                               "TrainConfig.demo_episodes apply to TrainConfig.algo tesac only")
    assert info.value.render(FLAGS) == "--preset, --encoder, --no-per and --demo-episodes apply to --algo tesac only"
    with pytest.raises(TrainConfigError) as info:
        TrainConfig("tesac", n_timesteps=0)
    assert info.value.render(FLAGS) == "--n-timesteps must be >= 1, got 0"


def test_defaults_are_the_cli_defaults_and_every_field_is_a_flag() -> None:
    assert parse_args(["--algo", "tesac"]) == TrainConfig("tesac")
    options = {s for action in build_parser()._actions for s in action.option_strings}
    for f in dataclasses.fields(TrainConfig):
        assert FLAGS[f.name] in options, f.name
    argv = ["--algo", "tesac", "--env", "ColregsNav-v0", "--no-per", "--env-kwargs", '{"case": 5}', "--seed", "3",
            "--log-folder", "runs", "--curriculum", "--curriculum-start", "2"]
    assert parse_args(argv) == TrainConfig("tesac", env_id="ColregsNav-v0", prioritized_replay=False,
                                           env_kwargs={"case": 5}, seed=3, log_folder=Path("runs"), curriculum=True,
                                           curriculum_start=2)


def test_paths_are_normalised_and_the_config_is_frozen(tmp_path: Path) -> None:
    cfg = TrainConfig("sac", log_folder=str(tmp_path), hyperparams=None)
    assert cfg.log_folder == tmp_path and cfg.hyperparams_path.name == "sac.yml"
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.seed = 1  # type: ignore[misc]
    # dataclasses.replace re-validates.
    with pytest.raises(ValueError, match=r"TrainConfig\.eval_episodes"):
        dataclasses.replace(cfg, eval_episodes=0)
