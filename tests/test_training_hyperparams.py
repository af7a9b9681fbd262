"""resolve_model_kwargs and the YAML helpers against hand-built expectations."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from sb3_colregs.nn.extractor import TEFeaturesExtractor
from sb3_colregs.nn.presets import get_preset
from sb3_colregs.training import (
    default_hyperparams_path,
    load_hyperparams,
    parse_policy_kwargs,
    resolve_model_kwargs,
)


def _preset_model_kwargs(name: str) -> dict:
    """What a TE-SAC model of preset ``name`` gets with an empty YAML entry, built from the preset by hand."""
    preset = get_preset(name)
    return {**preset["sac_kwargs"], "policy_kwargs": {
        "features_extractor_class": TEFeaturesExtractor,
        "features_extractor_kwargs": preset["features_extractor_kwargs"],
        "net_arch": preset["net_arch"],
    }}


def test_cpu_preset_with_an_empty_entry() -> None:
    resolved = resolve_model_kwargs("tesac", {})
    assert resolved.preset == "cpu" and resolved.policy == "MultiInputPolicy"
    assert resolved.n_timesteps == 100_000 and resolved.n_envs == 1
    assert resolved.model_kwargs == _preset_model_kwargs("cpu")


def test_entry_overrides_preset_and_arguments_override_entry() -> None:
    entry = {"preset": "paper", "n_timesteps": 500, "n_envs": 2, "policy": "MultiInputPolicy", "batch_size": 32,
             "learning_starts": 10, "train_freq": 2}
    before = copy.deepcopy(entry)
    resolved = resolve_model_kwargs("tesac", entry)
    assert entry == before  # the caller's entry is not consumed
    expected = _preset_model_kwargs("paper")
    expected.update(batch_size=32, learning_starts=10, train_freq=2)
    assert resolved.preset == "paper" and resolved.n_timesteps == 500 and resolved.n_envs == 2
    assert resolved.model_kwargs == expected  # run keys (preset, n_timesteps, n_envs, policy) are not model kwargs

    resolved = resolve_model_kwargs("tesac", entry, preset="cpu", n_timesteps=7, n_envs=1, learning_starts=0,
                                    buffer_size=123, prioritized_replay=False, bc_alpha=2.5)
    expected = _preset_model_kwargs("cpu")
    expected.update(batch_size=32, learning_starts=0, train_freq=2, buffer_size=123, prioritized_replay=False,
                    bc_alpha=2.5)
    assert resolved.preset == "cpu" and resolved.n_timesteps == 7 and resolved.n_envs == 1
    assert resolved.model_kwargs == expected


@pytest.mark.parametrize(("encoder", "changed"), [("nognn", {"use_gnn": False}), ("lstm", {"encoder": "lstm"}),
                                                  (None, {})])
def test_encoder_ablation(encoder, changed) -> None:
    fe_kwargs = resolve_model_kwargs("tesac", {}, encoder=encoder).model_kwargs["policy_kwargs"]
    assert fe_kwargs["features_extractor_kwargs"] == {**get_preset("cpu")["features_extractor_kwargs"], **changed}


def test_yaml_policy_kwargs_string_is_parsed(tmp_path: Path) -> None:
    path = tmp_path / "hp.yml"
    path.write_text(
        "default:\n"
        "  policy_kwargs: \"dict(net_arch=[32, 32], features_extractor_kwargs=dict(features_dim=16))\"\n"
        "ColregsStatic-v0:\n"
        "  n_timesteps: 900\n"
        "  policy_kwargs: \"dict(net_arch=[256, 256])\"\n",
        encoding="utf-8",
    )
    # An env id without an entry gets ``default``.
    tesac = resolve_model_kwargs("tesac", load_hyperparams(path, "ColregsCrossing-v0"), hyperparams_path=path)
    policy_kwargs = tesac.model_kwargs["policy_kwargs"]
    assert policy_kwargs["net_arch"] == [32, 32]
    assert policy_kwargs["features_extractor_kwargs"] == {**get_preset("cpu")["features_extractor_kwargs"],
                                                          "features_dim": 16}
    sac = resolve_model_kwargs("sac", load_hyperparams(path, "ColregsStatic-v0"), hyperparams_path=path)
    assert sac.policy == "MlpPolicy" and sac.preset is None and sac.n_timesteps == 900
    assert sac.model_kwargs == {"policy_kwargs": {"net_arch": [256, 256]}}


def test_policy_kwargs_and_yaml_errors(tmp_path: Path) -> None:
    assert parse_policy_kwargs(None, "x") == {}
    with pytest.raises(ValueError, match="not a dict"):
        parse_policy_kwargs("__import__('os')", "x.yml")
    with pytest.raises(ValueError, match="must be a mapping"):
        parse_policy_kwargs("[1, 2]", "x.yml")
    with pytest.raises(ValueError, match="preset"):
        resolve_model_kwargs("tesac", {}, preset="huge")
    with pytest.raises(ValueError, match="does not exist"):
        load_hyperparams(tmp_path / "missing.yml", "ColregsStatic-v0")
    (tmp_path / "other.yml").write_text("ColregsNav-v0: {}\n", encoding="utf-8")
    with pytest.raises(ValueError, match="no entry for 'ColregsStatic-v0'"):
        load_hyperparams(tmp_path / "other.yml", "ColregsStatic-v0")


def test_default_path_prefers_the_working_directory(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert default_hyperparams_path("tesac").is_file()  # the repository's
    (tmp_path / "hyperparams").mkdir()
    (tmp_path / "hyperparams" / "tesac.yml").write_text("default: {}\n", encoding="utf-8")
    assert default_hyperparams_path("tesac") == Path("hyperparams") / "tesac.yml"
