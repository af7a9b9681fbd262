"""A safety fallback: when what the agent sees becomes unreliable, a safe behaviour takes over (paper Sec. 5.6).

:class:`SafetyFallback` wraps any :class:`~sb3_colregs.control.base.Controller` (the primary, e.g. a TE-SAC
model on the fused observation). Every step it reads the env's sensing health
(:meth:`~sb3_colregs.envs.nav.ColregsNavEnv.sensing_health`: the lowest of the radar's and camera's health and of
the confidences of the confirmed tracks inside the COLREGs range; 1 with the ground-truth observation) and

- hands control to the safe behaviour when the health falls below ``engage``;
- hands it back once the health has been at least ``release`` (> ``engage``) for ``recover_steps`` steps in a
  row and the fallback has driven for at least ``min_steps`` steps (hysteresis: no chattering at the threshold).

The safe behaviour is the rule-based COLREGs expert (``load_controller("colregs")``, the default) or
:class:`HoldCourse` (slow down and hold the course). In this simulation the expert reads the world's true
state: it stands for a navigator who keeps a proper look-out by other means (Rule 5); :class:`HoldCourse` needs
no sensing at all. Each switch is logged in :attr:`SafetyFallback.log` (time, mode, health) and the mode of the
last step in :attr:`SafetyFallback.active`; the evaluation harness can put :meth:`SafetyFallback.info` into its
records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_colregs.control.base import ClassicalController, Controller
from sb3_colregs.navigation.manoeuvre import Manoeuvre
from sb3_colregs.navigation.steering import HeadingController

__all__ = ["FallbackConfig", "HoldCourse", "SafetyFallback"]


@dataclass(frozen=True)
class FallbackConfig:
    """Options of :class:`SafetyFallback`.

    :param engage: health below which the fallback takes over, in (0, 1).
    :param release: health at or above which control may return, in [engage, 1].
    :param recover_steps: consecutive healthy steps before control returns.
    :param min_steps: steps the fallback drives at least once engaged.
    """

    engage: float = 0.5
    release: float = 0.8
    recover_steps: int = 5
    min_steps: int = 10

    def __post_init__(self) -> None:
        if not 0.0 < self.engage < 1.0:
            raise ValueError(f"FallbackConfig.engage must be in (0, 1), got {self.engage!r}")
        if not self.engage <= self.release <= 1.0:
            raise ValueError(f"FallbackConfig.release must be in [engage, 1], got {self.release!r}")
        for name in ("recover_steps", "min_steps"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"FallbackConfig.{name} must be an int >= 1, got {v!r}")


class HoldCourse(ClassicalController):
    """Slow down and hold the heading the ship had when it took over.

    :param speed_fraction: commanded speed as a fraction of the cruise speed, in (0, 1].
    """

    name = "hold_course"

    def __init__(self, speed_fraction: float = 0.5) -> None:
        if not (isinstance(speed_fraction, (int, float)) and 0.0 < speed_fraction <= 1.0):
            raise ValueError(f"speed_fraction: must be in (0, 1], got {speed_fraction!r}")
        super().__init__()
        self.speed_fraction = float(speed_fraction)
        self.course: float | None = None

    def setup(self, params: Any, dt: float) -> None:
        self.params = params
        self.hc = HeadingController(params)
        self.course = None

    def commands(self, world: Any, route: np.ndarray, along_track: float,
                 manoeuvre: Manoeuvre | None = None) -> tuple[float, float]:
        fleet = world.fleet
        psi = float(fleet.heading[0])
        if self.course is None:
            self.course = psi
        rudder = float(self.hc.rudder(self.course, psi, float(fleet.yaw_rate[0]), float(fleet.speed[0])))
        speed = max(self.speed_fraction * self.cruise_speed, float(self.params.U_min))
        return rudder, speed


class SafetyFallback(Controller):
    """Primary controller with a safe behaviour under poor sensing; see the module docstring.

    :param primary: the controller used while the sensing is healthy.
    :param safe: the safe behaviour: a controller, ``"colregs"`` (the default) or ``"hold_course"``.
    :param config: thresholds (defaults if None).
    """

    def __init__(self, primary: Controller, safe: Controller | str = "colregs",
                 config: FallbackConfig | None = None) -> None:
        if not isinstance(primary, Controller):
            raise ValueError(f"primary: must be a Controller, got {type(primary).__name__}")
        if isinstance(safe, str):
            if safe == "colregs":
                from sb3_colregs.control.colregs_expert import ColregsExpert

                safe = ColregsExpert()
            elif safe == "hold_course":
                safe = HoldCourse()
            else:
                raise ValueError(f"safe: must be a Controller, 'colregs' or 'hold_course', got {safe!r}")
        if not isinstance(safe, Controller):
            raise ValueError(f"safe: must be a Controller, got {type(safe).__name__}")
        self.primary, self.safe = primary, safe
        self.config = config if config is not None else FallbackConfig()
        if not isinstance(self.config, FallbackConfig):
            raise ValueError(f"config: must be a FallbackConfig, got {type(self.config).__name__}")
        self.name = f"{primary.name}+fallback"
        self._reset_state()

    def _reset_state(self) -> None:
        self.active = False
        self.health = 1.0
        self._steps_active = 0
        self._healthy = 0
        #: (time s, "fallback" | "primary", health) at every switch.
        self.log: list[tuple[float, str, float]] = []
        self.steps_in_fallback = 0

    def reset(self, env: Any) -> None:
        self._reset_state()
        self.primary.reset(env)
        self.safe.reset(env)

    def info(self) -> dict[str, Any]:
        """The fallback's state for an ``info`` dict: mode of the last step, health, switches."""
        return {"fallback": self.active, "health": self.health, "switches": list(self.log),
                "steps_in_fallback": self.steps_in_fallback}

    def act(self, env: Any, obs: Any) -> np.ndarray:
        u = env.unwrapped
        health = float(u.sensing_health()) if hasattr(u, "sensing_health") else 1.0
        self.health = health if math.isfinite(health) else 0.0
        cfg = self.config
        time = float(u.world.time)
        if not self.active and self.health < cfg.engage:
            self.active, self._steps_active, self._healthy = True, 0, 0
            self.log.append((time, "fallback", self.health))
            if isinstance(self.safe, HoldCourse):
                self.safe.course = None  # hold the course the ship has now
        elif self.active:
            self._healthy = self._healthy + 1 if self.health >= cfg.release else 0
            if self._steps_active >= cfg.min_steps and self._healthy >= cfg.recover_steps:
                self.active = False
                self.log.append((time, "primary", self.health))
        if self.active:
            self._steps_active += 1
            self.steps_in_fallback += 1
            return self.safe.act(env, obs)
        return self.primary.act(env, obs)
