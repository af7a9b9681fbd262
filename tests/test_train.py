"""Training CLI and curriculum: fail-fast argument checks, tiny end-to-end runs, automatic phase switches."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.tesac import TESAC
from sb3_colregs.tesac.callbacks import CurriculumCallback, CurriculumPhase
from sb3_colregs.train import main, parse_args

SHORT = {"route_length": [1500.0, 2000.0], "n_islands": 1}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--algo", "tesac", "--env", "CartPole-v9"], "not registered"),
        (["--algo", "tesac", "--n-timesteps", "0"], "--n-timesteps must be >= 1"),
        (["--algo", "tesac", "--load", "missing.zip"], "does not exist"),
        (["--algo", "tesac", "--hyperparams", "missing.yml"], "does not exist"),
        (["--algo", "sac", "--preset", "cpu"], "tesac only"),
        (["--algo", "tesac", "--env-kwargs", "{not json"], "not JSON"),
        (["--algo", "tesac", "--curriculum-start", "2"], "needs --curriculum"),
        (["--algo", "ppo"], "invalid choice"),
        (["--algo", "tesac", "--bc-steps", "100"], "needs --demo-episodes"),
        (["--algo", "tesac", "--bc-alpha", "2.5"], "needs --demo-episodes"),
        (["--algo", "tesac", "--critic-warmup", "10"], "needs --demo-episodes"),
        (["--algo", "sac", "--demo-episodes", "2"], "tesac only"),
    ],
)
def test_bad_arguments_fail_before_training(argv, message, capsys):
    with pytest.raises(SystemExit):
        parse_args(argv)
    assert message in capsys.readouterr().err


def test_unknown_preset_and_bad_scenario_fail_before_training(tmp_path):
    with pytest.raises(SystemExit, match="preset"):
        main(["--algo", "tesac", "--preset", "gpu", "--log-folder", str(tmp_path), "-v", "0"])
    with pytest.raises(SystemExit, match="could not create"):
        main(["--algo", "tesac", "--env", "ColregsNav-v0", "--env-kwargs", '{"scenario": "nowhere"}',
              "--log-folder", str(tmp_path), "-v", "0"])
    assert not list(tmp_path.glob("**/*.zip"))


def test_tiny_tesac_run_saves_a_zip_that_plain_sac_loads(tmp_path):
    env_kwargs = json.dumps({"scenario_kwargs": SHORT})
    path = main(["--algo", "tesac", "--env", "ColregsStatic-v0", "--env-kwargs", env_kwargs, "--n-timesteps", "160",
                 "--learning-starts", "100", "--eval-freq", "0", "--save-freq", "80", "--log-folder", str(tmp_path),
                 "--buffer-size", "1000", "-v", "0"])
    assert path.is_file() and path.name == "ColregsStatic-v0.zip"
    run = path.parent
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["algo"] == "tesac" and config["n_timesteps"] == 160 and config["preset"] == "cpu"
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["tesac_160_steps.zip", "tesac_80_steps.zip"]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["timesteps"] == 160
    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    obs, _ = env.reset(seed=7)
    tesac = TESAC.load(path, env=DummyVecEnv([lambda: ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)]))
    sac = SAC.load(path, buffer_size=1)
    np.testing.assert_array_equal(tesac.predict(obs, deterministic=True)[0], sac.predict(obs, deterministic=True)[0])


def test_tiny_sac_baseline_run(tmp_path):
    path = main(["--algo", "sac", "--env", "ColregsStatic-v0", "--env-kwargs", json.dumps({"scenario_kwargs": SHORT}),
                 "--n-timesteps", "120", "--learning-starts", "60", "--eval-freq", "0", "--save-freq", "0",
                 "--buffer-size", "500", "--log-folder", str(tmp_path), "-v", "0"])
    model = SAC.load(path, buffer_size=1)
    assert model.actor.features_extractor.__class__.__name__ == "FlattenExtractor"
    assert model.observation_space.shape == (sum(np.prod(s.shape) for s in ColregsNavEnv().observation_space.values()),)


def test_curriculum_advances_when_the_criterion_holds():
    # Phase 1's criterion ("success rate >= 0") holds at the first evaluation; phase 2's never does.
    phases = (
        CurriculumPhase("p1", "static", "success_rate", ">=", 0.0, SHORT),
        CurriculumPhase("p2", "dynamic", "collision_rate", "<", -1.0, {"n_targets": 1, **SHORT}),
    )
    make = [lambda: ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)]
    train_env, eval_env = DummyVecEnv(make), DummyVecEnv(make)
    model = TESAC("MultiInputPolicy", train_env, buffer_size=500, learning_starts=1000, seed=0, device="cpu",
                  policy_kwargs={"net_arch": [16]})
    callback = CurriculumCallback(eval_env, phases, eval_freq=50, n_eval_episodes=1, verbose=0)
    model.learn(100, callback=callback)
    assert [h["phase"] for h in callback.history] == ["p1", "p2"]
    assert callback.history[0]["advanced_to"] == "p2" and callback.history[1]["advanced_to"] is None
    assert train_env.get_attr("_generator") == ["dynamic"] and eval_env.get_attr("_generator") == ["dynamic"]
    assert 0.0 <= callback.history[0]["success_rate"] <= 1.0


def test_curriculum_phase_validation():
    with pytest.raises(ValueError, match="metric"):
        CurriculumPhase("x", "static", "reward", ">", 0.5)
    with pytest.raises(ValueError, match="op"):
        CurriculumPhase("x", "static", "success_rate", "=>", 0.5)
    assert CurriculumPhase("x", "static", "success_rate", ">", 0.98).met({"success_rate": 0.99})
    assert not CurriculumPhase("x", "static", "success_rate", ">", 0.98).met({"success_rate": 0.98})


def test_a_phase_with_further_criteria_needs_all_of_them():
    phase = CurriculumPhase("enc", "random", "success_rate", ">", 0.98, also=(("compliance_rate", ">=", 0.95),))
    assert phase.criteria == (("success_rate", ">", 0.98), ("compliance_rate", ">=", 0.95))
    assert phase.met({"success_rate": 1.0, "compliance_rate": 0.95})
    assert not phase.met({"success_rate": 1.0, "compliance_rate": 0.94})
    assert not phase.met({"success_rate": 0.98, "compliance_rate": 1.0})
    # No scored encounter gives a NaN compliance rate: the stage cannot be passed without encounters.
    assert not phase.met({"success_rate": 1.0, "compliance_rate": float("nan")})
    assert not phase.met({"success_rate": 1.0})
    with pytest.raises(ValueError, match=r"also\[0\]"):
        CurriculumPhase("x", "random", "success_rate", ">", 0.5, also=(("energy", ">", 1.0),))
    with pytest.raises(ValueError, match=r"also\[0\]"):
        CurriculumPhase("x", "random", "success_rate", ">", 0.5, also=(("success_rate", ">"),))


def test_the_default_curriculum_ends_with_an_encounter_stage_that_keeps_the_test_suites_out():
    from sb3_colregs.scenarios import generate
    from sb3_colregs.tesac.callbacks import PAPER_PHASES

    assert [p.scenario for p in PAPER_PHASES] == ["static", "dynamic", "random"]
    stage = PAPER_PHASES[2]
    assert stage.met({"success_rate": 0.99, "compliance_rate": 0.95})
    assert not stage.met({"success_rate": 0.99, "compliance_rate": 0.9})
    # Every episode of the stage has 1-3 targets, each on a near-collision course with the own ship (the
    # generator's DCPA bound of 100 m, from straight-line tracks), and some of them follow the rules.
    behaviours = []
    for seed in range(6):
        spec = generate(stage.scenario, np.random.default_rng(seed), **stage.scenario_kwargs)
        own = spec.own_ship
        assert 1 <= len(spec.targets) <= 3 and spec.name == "random"
        route = np.hypot(own.goal[0] - own.start[0], own.goal[1] - own.start[1])
        assert 3000.0 - 1e-6 <= route <= 4000.0 + 1e-6
        p0, v0 = np.array(own.start, float), own.speed * np.array([np.cos(own.heading), np.sin(own.heading)])
        for t in spec.targets:
            dp = np.array([t.north, t.east]) - p0
            dv = t.speed * np.array([np.cos(t.course), np.sin(t.course)]) - v0
            t_cpa = max(0.0, -float(dp @ dv) / float(dv @ dv))
            assert np.linalg.norm(dp + dv * t_cpa) <= 100.0 + 1e-6
            behaviours.append(t.behaviour)
    assert "give_way" in behaviours and "constant" in behaviours
