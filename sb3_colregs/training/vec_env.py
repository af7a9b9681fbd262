"""The environments of a training run: monitored (optionally flattened) envs in a DummyVecEnv or SubprocVecEnv.

A run draws every env from its own seed stream, ``seed + offset``, so that evaluation scenarios never repeat the
training episodes; the offsets are module constants because the weight study and the recipe must agree on them.

Resumable envs (``resumable=True``, what the training recipe builds) are wrapped in :class:`EpisodeLog`, which
records what makes the current episode reproducible: the env's random-generator state before its reset (or the
reset seed), the scenario in force and every action since. A resumed run rebuilds the env's exact mid-episode
state by replaying that record (:meth:`EpisodeLog.restore_resume_state`) instead of pickling the env: a
``ColregsNavEnv`` does not survive a pickle round trip (the vessel state's row views come back as copies that no
longer follow the state buffer), and its planner grids would make every snapshot tens of MB. In a SubprocVecEnv
the workers of a resumable env ignore SIGINT and SIGTERM, so that Ctrl-C in a terminal (sent to the whole
process group) reaches only the main process, which stops at a consistent point and then closes the workers.

Demonstrations (:func:`build_demo_vec_env`) run in envs of their own, one per replay-buffer column, each wrapped
in a :class:`~sb3_colregs.tesac.demonstrations.DemonstrationCollector` that builds its demonstrator in the process
that holds the env (a ``SubprocVecEnv`` worker runs its column in parallel with the others).
"""

from __future__ import annotations

import copy
import functools
import os
import signal
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "CURRICULUM_SEED_OFFSET",
    "DEMO_SEED_OFFSET",
    "EVAL_SEED_OFFSET",
    "EpisodeLog",
    "build_demo_vec_env",
    "build_vec_env",
    "make_demo_env",
    "make_demonstrator",
    "make_env",
    "with_obs_noise",
]

#: Evaluation env seed = training seed + this.
EVAL_SEED_OFFSET = 1_000_000
#: Curriculum evaluation env seed = training seed + this.
CURRICULUM_SEED_OFFSET = 2_000_000
#: Seed of the first demonstration episode = training seed + this.
DEMO_SEED_OFFSET = 3_000_000


def _rng_state(env: gym.Env) -> dict[str, Any]:
    return env.unwrapped.np_random.bit_generator.state


class EpisodeLog(gym.Wrapper):
    """Records the current episode so that a fresh env can be brought to the same state by replay.

    The record is the reset's seed (or, for an unseeded reset, the env's ``np_random`` state just before it), the
    reset options, the scenario set through :meth:`set_scenario` before the reset and every action stepped since.
    The env is deterministic given these (its random draws all come from ``np_random``, ``docs/architecture.md``),
    so replaying them reproduces its state bit for bit; :meth:`restore_resume_state` checks that the replay ends
    with the recorded generator state. An action is recorded only once ``step`` has returned, so the record never
    includes a step that raised.

    :param env: the env (a monitored ColregsNav env in the recipe).
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        # The last set_scenario call made through this wrapper (None: the scenario the env was built with).
        self._scenario: tuple[Any, Any, Any] | None = None
        self._episode: dict[str, Any] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        rng = None if seed is not None else _rng_state(self.env)
        obs, info = self.env.reset(seed=seed, options=options)
        self._episode = {"seed": seed, "options": copy.deepcopy(options), "rng": rng, "scenario": self._scenario,
                         "actions": []}
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        result = self.env.step(action)
        if self._episode is not None:
            self._episode["actions"].append(np.array(action, copy=True))
        return result

    def set_scenario(
        self, scenario: Any, scenario_kwargs: dict[str, Any] | None = None, case: int | None = None
    ) -> None:
        """Forward ``ColregsNavEnv.set_scenario`` (the curriculum's ``env_method``) and remember the call.

        :param scenario: generator name, scenario file or ``ScenarioSpec``.
        :param scenario_kwargs: generator options.
        :param case: Imazu case.
        """
        self.env.get_wrapper_attr("set_scenario")(scenario, scenario_kwargs, case)
        self._scenario = (scenario, copy.deepcopy(scenario_kwargs), case)

    def resume_state(self) -> dict[str, Any]:
        """:return: the record (a copy): ``{"episode", "scenario", "rng"}``, ``rng`` the generator state now."""
        return {"episode": copy.deepcopy(self._episode), "scenario": copy.deepcopy(self._scenario),
                "rng": _rng_state(self.env)}

    def restore_resume_state(self, state: dict[str, Any]) -> tuple[Any, str | None]:
        """Bring this env to the recorded state: reset as recorded, replay the actions, set the current scenario.

        Call it on a freshly built env of the same id and kwargs before anything else sets its scenario. It does
        not raise for a replay that goes wrong (in a SubprocVecEnv worker an exception would end the worker): it
        says what went wrong instead.

        :param state: a :meth:`resume_state` result.
        :return: ``(observation after the replay, None)``, or ``(None, what went wrong)`` when the replay failed or
            did not end with the recorded generator state.
        """
        episode = state["episode"]
        obs = None
        n = 0 if episode is None else len(episode["actions"])
        try:
            set_scenario = self.env.get_wrapper_attr("set_scenario")
            if episode is not None:
                # A freshly built env has the scenario it was built with, which is what "None" stands for.
                if episode["scenario"] is not None:
                    set_scenario(*episode["scenario"])
                if episode["seed"] is None:
                    # In place: the world and the navigation stack of an episode hold this generator object.
                    self.env.unwrapped.np_random.bit_generator.state = episode["rng"]
                obs, _ = self.env.reset(seed=episode["seed"], options=copy.deepcopy(episode["options"]))
                for action in episode["actions"]:
                    obs = self.env.step(action)[0]
                self._episode = copy.deepcopy(episode)
            if state["scenario"] is not None:
                set_scenario(*state["scenario"])
            self._scenario = copy.deepcopy(state["scenario"])
        except Exception as exc:  # reported to the caller, see the docstring
            return None, f"replaying the recorded episode ({n} steps) failed: {type(exc).__name__}: {exc}"
        if _rng_state(self.env) != state["rng"]:
            return None, (f"replaying the recorded episode ({n} steps) did not reproduce the env's random state: the "
                          "env code or its options differ from the run that recorded it")
        return obs, None


def _ignore_signals() -> None:
    # A SubprocVecEnv worker: the main process handles Ctrl-C / SIGTERM and closes the workers when it stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def with_obs_noise(env: gym.Env, obs_noise: tuple[float, str, str | None] | None) -> gym.Env:
    """``env`` inside an :class:`~sb3_colregs.envs.perturbation.ObservationNoise` of ``obs_noise`` = (ε, kind,
    attacker), or ``env`` itself for None or ε = 0; ``attacker`` is a checkpoint zip whose critic the
    ``"worst_case"`` steps attack (:func:`~sb3_colregs.training.adversary.critic_gradient`; loaded here, in the
    env's process), or None for random signs."""
    if obs_noise is None or not obs_noise[0] > 0:
        return env
    from sb3_colregs.envs.perturbation import ObservationNoise

    gradient = None
    if len(obs_noise) > 2 and obs_noise[2] is not None:
        from stable_baselines3 import SAC

        from sb3_colregs.training.adversary import critic_gradient

        gradient = critic_gradient(SAC.load(obs_noise[2], buffer_size=1, device="cpu"))
    return ObservationNoise(env, obs_noise[0], obs_noise[1], gradient=gradient)


def make_env(
    env_id: str, rank: int, seed: int, env_kwargs: dict[str, Any], monitor_dir: str | None, flatten: bool,
    resumable: bool = False, in_worker: bool = False, obs_noise: tuple[float, str, str | None] | None = None,
) -> gym.Env:
    """Create one (optionally flattened, monitored) env; module level so SubprocVecEnv workers can pickle it.

    :param env_id: registered env id.
    :param rank: index of the env in the VecEnv (used for the monitor file name).
    :param seed: seed of this env's first reset (``base seed + rank``).
    :param env_kwargs: kwargs for ``gymnasium.make``.
    :param monitor_dir: folder for Monitor CSVs, or None.
    :param flatten: wrap with ``FlattenObservation`` (plain-SAC baseline).
    :param resumable: wrap the monitored env in :class:`EpisodeLog`.
    :param in_worker: this call runs in a SubprocVecEnv worker; with ``resumable`` it ignores SIGINT and SIGTERM.
    :param obs_noise: (ε, kind, attacker) of the observation perturbation put around the env (before flattening),
        or None (:func:`with_obs_noise`).
    :return: the Monitor-wrapped (and, if resumable, episode-logged) env, already reset once.
    """
    from stable_baselines3.common.monitor import Monitor

    if resumable and in_worker:
        _ignore_signals()
    env = with_obs_noise(gym.make(env_id, **env_kwargs), obs_noise)
    if flatten:
        env = gym.wrappers.FlattenObservation(env)
    filename = os.path.join(monitor_dir, str(rank)) if monitor_dir else None
    env = Monitor(env, filename=filename, info_keywords=("is_success",))
    if resumable:
        env = EpisodeLog(env)
    env.reset(seed=seed)
    return env


def build_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict[str, Any],
    monitor_dir: str | None,
    flatten: bool,
    vec_env: str = "auto",
    resumable: bool = False,
    obs_noise: tuple[float, str, str | None] | None = None,
) -> Any:
    """A VecEnv of ``n_envs`` envs made by :func:`make_env`, env ``i`` seeded ``seed + i``.

    :param env_id: registered env id.
    :param n_envs: number of envs.
    :param seed: seed of env 0.
    :param env_kwargs: kwargs for ``gymnasium.make``.
    :param monitor_dir: folder for Monitor CSVs, or None.
    :param flatten: wrap each env with ``FlattenObservation`` (plain-SAC baseline).
    :param vec_env: ``"dummy"``, ``"subproc"`` or ``"auto"`` (SubprocVecEnv for more than one env).
    :param resumable: :class:`EpisodeLog`-wrapped envs (module docstring).
    :param obs_noise: (ε, kind, attacker) of the observation perturbation of every env (:func:`make_env`), or
        None.
    :return: the ``DummyVecEnv`` or ``SubprocVecEnv``.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    use_subproc = vec_env == "subproc" or (vec_env == "auto" and n_envs > 1)
    fns = [functools.partial(make_env, env_id, i, seed + i, env_kwargs, monitor_dir, flatten, resumable,
                             use_subproc, obs_noise) for i in range(n_envs)]
    venv = SubprocVecEnv(fns) if use_subproc else DummyVecEnv(fns)
    venv.seed(seed)
    return venv


def make_demonstrator(kind: str) -> Any:
    """The demonstrator of ``--demo-controller KIND``, built where it is called (in the env's process).

    :param kind: ``"route"`` (:class:`~sb3_colregs.tesac.demonstrations.RouteFollower`, the D* Lite route
        follower) or a classical controller of :func:`~sb3_colregs.control.factory.load_controller` (``"colregs"``:
        the rule-based COLREGs expert; ``"orca"``, ``"dwa"``).
    :return: an object with ``reset(env)`` and ``act(env, obs)``.
    :raises ValueError: an unknown kind or one that needs a model file.
    """
    if kind == "route":
        from sb3_colregs.tesac.demonstrations import RouteFollower

        return RouteFollower()
    from sb3_colregs.control.factory import CLASSICAL_KINDS, load_controller

    if kind not in CLASSICAL_KINDS:
        raise ValueError(f"demonstrator {kind!r}: choose 'route' or one of {list(CLASSICAL_KINDS)}")
    return load_controller(kind)


def make_demo_env(env_id: str, column: int, env_kwargs: dict[str, Any], demo_controller: str,
                  in_worker: bool = False, obs_noise: tuple[float, str, str | None] | None = None) -> gym.Env:
    """One demonstration env: the bare ColregsNav env (no monitor: demonstrations are not training episodes; no
    time-limit wrapper: the env ends its episodes itself) in a ``DemonstrationCollector``.

    :param env_id: registered env id.
    :param column: its replay-buffer column (index in the VecEnv).
    :param env_kwargs: kwargs for ``gymnasium.make``.
    :param demo_controller: the demonstrator kind (:func:`make_demonstrator`).
    :param in_worker: this call runs in a SubprocVecEnv worker: it leaves Ctrl-C and SIGTERM to the main process,
        as the training envs' workers do.
    :param obs_noise: the training envs' observation perturbation (:func:`with_obs_noise`), or None. The
        demonstrator reads the world, so its actions are those of the clean env; the stored observations (and
        those a DAgger learner acts on) are perturbed as the training envs' are.
    :return: the collector env.
    """
    from sb3_colregs.tesac.demonstrations import DemonstrationCollector

    if in_worker:
        _ignore_signals()
    env = with_obs_noise(gym.make(env_id, **env_kwargs).unwrapped, obs_noise)
    return DemonstrationCollector(env, functools.partial(make_demonstrator, demo_controller), column)


def build_demo_vec_env(env_id: str, n_envs: int, env_kwargs: dict[str, Any], demo_controller: str,
                       vec_env: str = "auto", obs_noise: tuple[float, str, str | None] | None = None) -> Any:
    """The demonstration envs of a run: ``n_envs`` :func:`make_demo_env` envs, subprocesses as the training envs'.

    :param env_id: registered env id.
    :param n_envs: number of envs (the replay buffer's columns).
    :param env_kwargs: kwargs for ``gymnasium.make``.
    :param demo_controller: the demonstrator kind.
    :param vec_env: ``"dummy"``, ``"subproc"`` or ``"auto"`` (SubprocVecEnv for more than one env).
    :param obs_noise: the training envs' observation perturbation, or None (:func:`make_demo_env`).
    :return: the ``DummyVecEnv`` or ``SubprocVecEnv`` (not reset: each rollout resets with its own seeds).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    make_demonstrator(demo_controller)  # an unknown kind fails here, not in a worker
    use_subproc = vec_env == "subproc" or (vec_env == "auto" and n_envs > 1)
    fns = [functools.partial(make_demo_env, env_id, i, env_kwargs, demo_controller, use_subproc, obs_noise)
           for i in range(n_envs)]
    return SubprocVecEnv(fns) if use_subproc else DummyVecEnv(fns)
