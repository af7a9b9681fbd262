"""Tests of the rl-zoo3 integration (skipped without the optional ``[zoo]`` extra)."""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

rl_zoo3 = pytest.importorskip("rl_zoo3")

from sb3_colregs import zoo  # noqa: E402
from sb3_colregs.nn.extractor import TEFeaturesExtractor  # noqa: E402
from sb3_colregs.tesac import TESAC  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "zoo_configs" / "tesac.py"


def test_register_tesac_in_rl_zoo3_tables() -> None:
    zoo.register_tesac()
    import rl_zoo3.exp_manager
    import rl_zoo3.train

    for module in (rl_zoo3, rl_zoo3.train, rl_zoo3.exp_manager):
        assert module.ALGOS["tesac"] is TESAC
    assert rl_zoo3.utils.ALGOS["sac"].__name__ == "SAC"  # the built-in entries are kept


def test_hyperparams_equal_the_train_cli_model(monkeypatch) -> None:
    from sb3_colregs.train import parse_args
    from sb3_colregs.training import resolve_model

    monkeypatch.delenv(zoo.PRESET_ENV_VAR, raising=False)
    hp = zoo.tesac_hyperparams()
    raw = yaml.safe_load((REPO / "hyperparams" / "tesac.yml").read_text(encoding="utf-8"))
    assert set(hp) == set(raw)
    for env_id in ("ColregsStatic-v0", "ColregsCrossing-v0"):
        entry = dict(hp[env_id])
        resolved = resolve_model(parse_args(["--algo", "tesac", "--env", env_id]))
        assert resolved.preset == "cpu"
        assert resolved.policy == "MultiInputPolicy"  # from the YAML
        assert entry.pop("n_timesteps") == resolved.n_timesteps == raw[env_id]["n_timesteps"]
        assert entry.pop("n_envs") == resolved.n_envs
        assert entry.pop("policy") == "MultiInputPolicy"
        assert entry == resolved.model_kwargs
        assert entry["policy_kwargs"]["features_extractor_class"] is TEFeaturesExtractor


def test_preset_switch_by_argument_and_environment(monkeypatch) -> None:
    # Chen et al. 2025, Table 3: features 256, MLP (256, 256); the cpu preset: 64, (64, 64).
    monkeypatch.delenv(zoo.PRESET_ENV_VAR, raising=False)
    cpu = zoo.tesac_hyperparams()["ColregsStatic-v0"]["policy_kwargs"]
    assert cpu["features_extractor_kwargs"]["features_dim"] == 64 and cpu["net_arch"] == [64, 64]
    paper = zoo.tesac_hyperparams("paper")["ColregsStatic-v0"]["policy_kwargs"]
    assert paper["features_extractor_kwargs"]["features_dim"] == 256 and paper["net_arch"] == [256, 256]
    monkeypatch.setenv(zoo.PRESET_ENV_VAR, "paper")
    assert zoo.tesac_hyperparams()["ColregsStatic-v0"]["policy_kwargs"] == paper
    with pytest.raises(ValueError, match="preset"):
        zoo.tesac_hyperparams("huge")


def test_config_file_loads_as_rl_zoo3_loads_it(monkeypatch) -> None:
    monkeypatch.delenv(zoo.PRESET_ENV_VAR, raising=False)
    # rl-zoo3 exec()s a .py config in an empty namespace (no __file__) ...
    namespace: dict = {}
    exec(CONFIG.read_text(encoding="utf-8"), namespace)
    assert namespace["hyperparams"] == zoo.tesac_hyperparams()
    # ... or imports a module name; the launcher's default is this module's lazy attribute.
    assert importlib.import_module("sb3_colregs.zoo").hyperparams == zoo.tesac_hyperparams()


def test_launcher_arguments(monkeypatch) -> None:
    import rl_zoo3.train

    seen: list = []
    monkeypatch.setattr(rl_zoo3.train, "train", lambda: seen.append(list(sys.argv)))
    monkeypatch.delenv(zoo.PRESET_ENV_VAR, raising=False)
    zoo.main(["--algo", "tesac", "--env", "ColregsStatic-v0", "--preset", "paper"])
    assert seen[-1][1:] == ["--algo", "tesac", "--env", "ColregsStatic-v0", "--conf-file", "sb3_colregs.zoo"]
    assert os.environ[zoo.PRESET_ENV_VAR] == "paper"
    zoo.main(["--algo", "tesac", "--env", "ColregsStatic-v0", "-conf", str(CONFIG)])
    assert seen[-1].count(str(CONFIG)) == 1 and "sb3_colregs.zoo" not in seen[-1]
    with pytest.raises(SystemExit, match=r"sb3_colregs\.tune"):
        zoo.main(["--algo", "tesac", "--env", "ColregsStatic-v0", "-optimize"])
    with pytest.raises(SystemExit, match="preset"):
        zoo.main(["--algo", "tesac", "--preset", "huge"])
    assert len(seen) == 2


def test_tiny_rl_zoo3_run_saves_a_model_that_sac_loads(tmp_path: Path, monkeypatch) -> None:
    from stable_baselines3 import SAC

    monkeypatch.delenv(zoo.PRESET_ENV_VAR, raising=False)
    monkeypatch.chdir(tmp_path)
    zoo.main(["--algo", "tesac", "--env", "ColregsStatic-v0", "--gym-packages", "sb3_colregs",
              "--conf-file", str(CONFIG), "-n", "120", "--eval-freq", "-1", "--seed", "3", "-f", "logs",
              "--num-threads", "1", "--verbose", "0", "-params", "learning_starts:100", "buffer_size:500"])
    run = tmp_path / "logs" / "tesac" / "ColregsStatic-v0_1"
    path = run / "ColregsStatic-v0.zip"
    assert path.is_file()
    assert (run / "ColregsStatic-v0" / "config.yml").is_file() and (run / "0.monitor.csv").is_file()
    command = (run / "ColregsStatic-v0" / "args.yml").read_text(encoding="utf-8")
    assert "tesac" in command
    sac = SAC.load(path, buffer_size=1, device="cpu")
    tesac = TESAC.load(path, device="cpu")
    assert sac.num_timesteps == 120
    assert isinstance(sac.policy.actor.features_extractor, TEFeaturesExtractor)
    assert sac.learning_starts == 100 and sac.batch_size == 64  # -params override and the cpu preset
    obs = {k: v[None] for k, v in sac.observation_space.sample().items()}
    np.testing.assert_array_equal(sac.predict(obs, deterministic=True)[0], tesac.predict(obs, deterministic=True)[0])
