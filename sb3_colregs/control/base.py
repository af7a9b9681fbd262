"""The Controller interface of the evaluation harness, the classical-controller base and the SB3-model controller.

A :class:`Controller` drives a :class:`~sb3_colregs.envs.nav.ColregsNavEnv` (or a wrapper of it): the
harness calls :meth:`Controller.reset` after every ``env.reset`` and :meth:`Controller.act` once per step,
and times each ``act`` call (the decision time of the paper's Table 5).

- :class:`SB3Controller` wraps any Stable-Baselines3 model with a deterministic ``predict``: a TE-SAC model
  trained on the Dict observation, or a plain SAC model trained behind ``FlattenObservation`` (the Dict
  observation is flattened here, with ``gymnasium.spaces.flatten``, exactly as that wrapper does).
- :class:`ClassicalController` is the base of the model-based baselines (ORCA, DWA): they read the world,
  the D* Lite guidance and the own-ship parameters from ``env.unwrapped``, compute a rudder command (rad) and
  a speed command (m/s), and return ``env.unwrapped.commands_to_action(rudder, speed)``.
- :func:`~sb3_colregs.control.factory.load_controller` builds any of them by name.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_colregs.navigation.manoeuvre import Manoeuvre


class Controller(ABC):
    """Maps the env's state to an action in [-1, 1]²; see the module docstring."""

    #: Short name used in tables and file names.
    name: str = "controller"

    def reset(self, env: Any) -> None:  # noqa: B027 (optional hook: stateless controllers need nothing)
        """Called after each ``env.reset``.

        :param env: the environment (possibly wrapped).
        """

    @abstractmethod
    def act(self, env: Any, obs: Any) -> np.ndarray:
        """The action for the current step.

        :param env: the environment (possibly wrapped).
        :param obs: the last observation returned by the env.
        :return: (2,) float32 action in [-1, 1].
        """


class ClassicalController(Controller):
    """Base of the baselines that compute rudder and speed commands from the world and the global route.

    Subclasses implement :meth:`commands`. The cruise speed is the scenario's initial own speed unless
    ``cruise_speed`` is given.

    :param cruise_speed: preferred speed through water (m/s, > 0) or None for the scenario's.
    """

    def __init__(self, cruise_speed: float | None = None) -> None:
        if cruise_speed is not None and not (math.isfinite(cruise_speed) and cruise_speed > 0):
            raise ValueError(f"cruise_speed: must be a finite number > 0 (m/s) or None, got {cruise_speed!r}")
        self.cruise_speed_override = cruise_speed
        self.cruise_speed = 0.0

    def reset(self, env: Any) -> None:
        u = env.unwrapped
        world = u.world
        spec_speed = float(world.spec.own_ship.speed)
        params = u.own_params
        if self.cruise_speed_override is not None:
            self.cruise_speed = float(self.cruise_speed_override)
        else:
            self.cruise_speed = spec_speed if spec_speed > 0 else 0.5 * params.U_max
        self.setup(params, float(u.dt))

    def setup(self, params: Any, dt: float) -> None:
        """Per-episode preparation from the own ship's parameters (called by :meth:`reset`).

        :param params: own-ship :class:`~sb3_colregs.world.vessel.VesselParams`.
        :param dt: decision period (s).
        """

    @abstractmethod
    def commands(self, world: Any, route: np.ndarray, along_track: float,
                 manoeuvre: Manoeuvre | None = None) -> tuple[float, float]:
        """Rudder command (rad) and speed command through water (m/s) for the world's current state.

        :param world: the :class:`~sb3_colregs.world.world.World` (read only).
        :param route: (k, 2) the global route (``Coordinator.route``).
        :param along_track: the own ship's progress along it (m).
        :param manoeuvre: the navigation stack's active COLREGs manoeuvre (role-aware coordination): while one is
            active its course over ground and speed replace the route's line of sight as the preferred motion,
            and the controller's own avoidance stays the safety layer. None: follow the route.
        """

    def act(self, env: Any, obs: Any) -> np.ndarray:
        u = env.unwrapped
        rudder, speed = self.commands(u.world, u.coordinator.route, float(u.guidance.along_track),
                                      u.navigation.manoeuvre)
        return u.commands_to_action(rudder, speed)


class SB3Controller(Controller):
    """Deterministic policy of a Stable-Baselines3 model.

    :param model: an SB3 model (anything with ``predict`` and ``observation_space``).
    :param env: the env it will drive; its observation space must equal the model's, or flatten to it (a model
        trained behind ``FlattenObservation``). A Dict env may have keys the model does not know (the ``confidence``
        of ``observation="fused"``): they are dropped before ``predict``.
    :param name: name in tables (default the model's class name in lower case).
    :raises ValueError: the spaces do not match, or the model was trained on another action interface
        (:func:`~sb3_colregs.envs.nav.model_action_interface`; absent: the rudder).
    """

    def __init__(self, model: Any, env: Any, name: str | None = None) -> None:
        self.model = model
        self.name = name or type(model).__name__.lower()
        env_space = env.observation_space
        model_space = model.observation_space
        self._flatten = False
        #: Keys of a Dict observation the model reads (None: pass the observation as it is).
        self._keys: tuple[str, ...] | None = None
        if (isinstance(env_space, spaces.Dict) and isinstance(model_space, spaces.Dict)
                and set(model_space.spaces) < set(env_space.spaces)):
            self._keys = tuple(model_space.spaces)
            env_space = spaces.Dict({k: env_space[k] for k in self._keys})
        elif (isinstance(env_space, spaces.Dict) and isinstance(model_space, spaces.Box)
              and "confidence" in env_space.spaces
              and model_space.shape == spaces.flatten_space(_without(env_space, "confidence")).shape):
            env_space = _without(env_space, "confidence")  # a flat model trained on the ground-truth layout
            self._keys = tuple(env_space.spaces)
        self._env_space = env_space
        if _same_space(model_space, env_space):
            pass
        elif isinstance(env_space, spaces.Dict) and isinstance(model_space, spaces.Box) and (
            model_space.shape == spaces.flatten_space(env_space).shape
        ):
            self._flatten = True
        else:
            raise ValueError(
                f"{self.name}: the model's observation space {model_space} does not match the env's "
                f"{env_space} (nor its flattened form {_flat_shape(env_space)}); was it trained on another env "
                "or another NavConfig (window, max_vessels, n_lookahead, n_sectors)?"
            )
        from sb3_colregs.envs.nav import NavConfig, action_interface, model_action_interface

        trained = model_action_interface(model)
        config = getattr(env.unwrapped, "config", None)
        driven = action_interface(config) if isinstance(config, NavConfig) else {"action": "rudder"}
        if trained != driven:
            opts = " ".join(f"--opt {k}={v}" for k, v in trained.items())
            raise ValueError(f"{self.name}: the model was trained with the action interface {trained}, the env has "
                             f"{driven} (its actions would be read as other commands); make the env with those "
                             f"options ({opts})")
        a_model, a_env = model.action_space, env.action_space
        if getattr(a_model, "shape", None) != getattr(a_env, "shape", None):
            raise ValueError(f"{self.name}: the model's action space {a_model} does not match the env's {a_env}")

    def act(self, env: Any, obs: Any) -> np.ndarray:
        if self._keys is not None:
            obs = {k: obs[k] for k in self._keys}
        if self._flatten:
            obs = spaces.flatten(self._env_space, obs)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32).reshape(-1)


def _without(space: spaces.Dict, key: str) -> spaces.Dict:
    return spaces.Dict({k: v for k, v in space.spaces.items() if k != key})


def _flat_shape(space: spaces.Space) -> Any:
    try:
        return spaces.flatten_space(space).shape
    except (NotImplementedError, TypeError, ValueError):
        return None


def _same_space(a: spaces.Space, b: spaces.Space) -> bool:
    """Equal spaces, comparing Dict entries by shape (bounds of float boxes may differ in dtype rounding)."""
    if isinstance(a, spaces.Dict) and isinstance(b, spaces.Dict):
        return set(a.spaces) == set(b.spaces) and all(_same_space(a[k], b[k]) for k in a.spaces)
    if isinstance(a, spaces.Box) and isinstance(b, spaces.Box):
        return a.shape == b.shape
    return a == b
