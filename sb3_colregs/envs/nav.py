"""The ColregsNav Gymnasium environments (Chen et al. 2025, Sec. 3.1, 3.3.1, 3.4.1, 3.5)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_colregs.envs.metrics import EpisodeMetrics, episode_metrics
from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.envs.reward import (
    RewardConfig,
    RoleReference,
    compliance_from_references,
    efficiency_term,
    safety_term,
    total_reward,
)
from sb3_colregs.envs.rule_reward import VerdictLedger, shaping
from sb3_colregs.navigation import COORDINATIONS, NavigationConfig, NavigationStack, SensingConfig
from sb3_colregs.navigation.channel import LOSS_MODELS
from sb3_colregs.navigation.sensor_models import RadarConfig
from sb3_colregs.navigation.steering import HeadingController, course_over_ground
from sb3_colregs.planning.coordinator import Coordinator, CoordinatorConfig, Guidance, UnreachableGoalError
from sb3_colregs.scenarios import GENERATORS, generate
from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.spec import ScenarioSpec
from sb3_colregs.world.world import World, WorldConfig

_FILE_SUFFIXES = (".yaml", ".yml", ".json")
#: Values of ``NavConfig.observation``.
OBSERVATIONS: tuple[str, ...] = ("ground_truth", "fused")
#: Values of ``NavConfig.action``.
ACTION_INTERFACES: tuple[str, ...] = ("rudder", "course")
#: Values of ``NavConfig.course_reference``.
COURSE_REFERENCES: tuple[str, ...] = ("route", "nominal")
#: Values of ``NavConfig.course_scale``.
COURSE_SCALES: tuple[str, ...] = ("linear", "square")
#: Length (m) a fused node gets when neither the camera nor AIS has classified its vessel.
UNKNOWN_LENGTH = 20.0


@dataclass(frozen=True)
class NavConfig:
    """Options of :class:`ColregsNavEnv` (SI units).

    :param dt: decision period in s (the world integrates exactly inside it).
    :param window: k, frames per observation (paper: 10).
    :param max_vessels: N_max, own ship included; the nearest N_max − 1 targets in sensor range are observed.
    :param n_lookahead: look-ahead waypoints of the global route in the ``ego`` vector.
    :param n_sectors: land-range sectors around the bow.
    :param land_range: maximum land range in m.
    :param sensor_range: radar range in m (paper: 5 km).
    :param goal_radius: the goal counts as reached inside this distance, m.
    :param time_limit_factor: time limit = factor × route length / cruise speed + margin (when the scenario
        gives none).
    :param time_limit_margin: s added to the time limit.
    :param risk_replan_time: s that some target's DCPA must stay below ``reward.d_safe`` (closing, inside the
        COLREGs range) before the env asks the coordinator for a replan around the EKF-predicted target tracks
        (at most once per target until it is past: a replan costs 0.1–1 s of planner time).
    :param radar_period: s between radar fixes fed to the EKF target tracker (targets inside 1.2 × the COLREGs
        detection range only: farther ones cannot trigger a risk replan).
    :param radar_std: σ of the radar position fixes in m (NTNU colav-simulator radar: 8 m,
        ``docs/reference/vessels.md``).
    :param prediction_horizon: s of EKF prediction turned into planner costs.
    :param current_aware_planning: plan in travel time through the current (when the scenario has one).
    :param coordination: ``"role_agnostic"`` (the paper's replan around predicted targets whatever the role) or
        ``"role_aware"`` (COLREGs manoeuvres per latched role, :mod:`sb3_colregs.navigation.coordination`).
    :param observe_manoeuvre: append the role-aware stack's active manoeuvre to ``ego``
        (:data:`~sb3_colregs.envs.observation.MANOEUVRE_FEATURES`); needs ``coordination="role_aware"``. Off by
        default so that the observation space of every existing checkpoint stays as it was.
    :param coordinator: settings of the global–local coordinator.
    :param reward: reward constants.
    :param world: world options (COLREGs thresholds, collision margins).
    :param observation: ``"ground_truth"`` (the default: the vessels' true states inside ``sensor_range``) or
        ``"fused"`` (the vessel nodes from the confirmed tracks of the radar/camera/AIS fusion,
        :mod:`sb3_colregs.navigation.sensing`, with an extra ``confidence`` key).
    :param sea_state: Douglas sea state 0–3: wave-induced yaw and surge of every vessel
        (:mod:`sb3_colregs.world.waves`), the noise of the EKF's radar fixes (× 1, 1.1, 1.25, 1.5) and, with
        ``observation="fused"``, the sensors' noise, detection and clutter; 0 (the default) is today's calm world.
    :param latency_s: s of AIS (and team message) latency, finer than ``dt`` (fused observation only).
    :param packet_loss: fraction of AIS messages lost, in [0, 1) (fused observation only).
    :param packet_loss_model: ``"bernoulli"`` or ``"gilbert_elliott"`` (bursty, :mod:`sb3_colregs.navigation.channel`).
    :param burst_length: mean burst of consecutive losses of the Gilbert–Elliott channel, messages.
    :param action: what the first action component commands: ``"rudder"`` (the default, ``docs/design.md``:
        rudder angle / δ_max) or ``"course"``: a course over ground ``course_range`` × a from a reference
        course (``course_reference``), made good by the env's
        :class:`~sb3_colregs.navigation.steering.HeadingController` as the COLREGs expert steers. A course is
        held by a constant action, where a held rudder turns the ship: a small error of a learned action is a
        small course error instead of a drift.
    :param course_range: rad of course offset at |a| = 1 with ``action="course"``, in (0, π]; 120° by default:
        the COLREGs expert's courses lie up to 82° from the route's in the crossing (giving way) and 108° in Imazu
        cases 4 and 13 (the stand-on action of Rule 17(a)(ii)).
    :param course_reference: ``"route"`` (the default): the course of the D* Lite route's present segment (whose
        difference from the heading is in ``ego``), so the policy itself makes every COLREGs alteration;
        ``"nominal"``: the navigation stack's nominal course
        (:meth:`~sb3_colregs.navigation.NavigationStack.nominal`: the active COLREGs manoeuvre's, else the line
        of sight), so a zero action is the role-aware stack's own behaviour and the policy learns a residual.
    :param course_scale: how the first action maps to the course offset: ``"linear"`` (``course_range`` × a) or
        ``"square"`` (``course_range`` × a·|a|): the same range, with a resolution near the reference course that
        grows with the offset, so that an action error of 0.03 near the route course is a 0.1° course error
        instead of 3.6° (Rule 17's stand-on tolerance is 2°) and still about 4° in a 35° give-way alteration.
    """

    dt: float = 1.0
    window: int = 10
    max_vessels: int = 8
    n_lookahead: int = 3
    n_sectors: int = 12
    land_range: float = 2000.0
    sensor_range: float = 5000.0
    goal_radius: float = 50.0
    time_limit_factor: float = 2.0
    time_limit_margin: float = 300.0
    risk_replan_time: float = 30.0
    radar_period: float = 2.0
    radar_std: float = 8.0
    prediction_horizon: float = 120.0
    current_aware_planning: bool = True
    coordination: str = "role_agnostic"
    observe_manoeuvre: bool = False
    manoeuvre_error_scale: float | None = None
    coordinator: CoordinatorConfig = field(
        default_factory=lambda: CoordinatorConfig(n_lookahead=3, planner="two_level")
    )
    reward: RewardConfig = field(default_factory=RewardConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    observation: str = "ground_truth"
    sea_state: int = 0
    latency_s: float = 0.0
    packet_loss: float = 0.0
    packet_loss_model: str = "bernoulli"
    burst_length: float = 3.0
    action: str = "rudder"
    course_range: float = 2 * math.pi / 3
    course_reference: str = "route"
    course_scale: str = "linear"

    def __post_init__(self) -> None:
        for name in ("dt", "land_range", "sensor_range", "goal_radius", "time_limit_factor", "risk_replan_time",
                     "radar_period", "radar_std", "prediction_horizon"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"NavConfig.{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.time_limit_margin) and self.time_limit_margin >= 0):
            raise ValueError(f"NavConfig.time_limit_margin must be >= 0, got {self.time_limit_margin!r}")
        for name, low in (("window", 1), ("max_vessels", 2), ("n_lookahead", 1), ("n_sectors", 1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= low):
                raise ValueError(f"NavConfig.{name} must be an int >= {low}, got {value!r}")
        if self.coordination not in COORDINATIONS:
            raise ValueError(f"NavConfig.coordination must be one of {COORDINATIONS}, got {self.coordination!r}")
        if not isinstance(self.observe_manoeuvre, bool):
            raise ValueError(f"NavConfig.observe_manoeuvre must be a bool, got {self.observe_manoeuvre!r}")
        if self.observe_manoeuvre and self.coordination != "role_aware":
            raise ValueError("NavConfig.observe_manoeuvre needs coordination='role_aware' (the role-agnostic stack "
                             f"has no manoeuvre), got coordination={self.coordination!r}")
        if self.manoeuvre_error_scale is not None:
            scale = self.manoeuvre_error_scale
            if not (isinstance(scale, (int, float)) and not isinstance(scale, bool) and math.isfinite(scale)
                    and scale > 0):
                raise ValueError(f"NavConfig.manoeuvre_error_scale must be a finite number > 0 or None, got "
                                 f"{scale!r}")
            if not self.observe_manoeuvre:
                raise ValueError("NavConfig.manoeuvre_error_scale needs observe_manoeuvre=True")
        for name, cls in (("coordinator", CoordinatorConfig), ("reward", RewardConfig), ("world", WorldConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"NavConfig.{name} must be a {cls.__name__}")
        if not self.world.record:
            raise ValueError("NavConfig.world.record must be True: episode metrics need the trajectory")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"NavConfig.observation must be one of {OBSERVATIONS}, got {self.observation!r}")
        if isinstance(self.sea_state, bool) or self.sea_state not in (0, 1, 2, 3):
            raise ValueError(f"NavConfig.sea_state must be an int in 0..3 (Douglas code), got {self.sea_state!r}")
        if not (isinstance(self.latency_s, (int, float)) and math.isfinite(self.latency_s) and self.latency_s >= 0):
            raise ValueError(f"NavConfig.latency_s must be a finite number >= 0, got {self.latency_s!r}")
        if not (isinstance(self.packet_loss, (int, float)) and 0.0 <= self.packet_loss < 1.0):
            raise ValueError(f"NavConfig.packet_loss must be a number in [0, 1), got {self.packet_loss!r}")
        if self.packet_loss_model not in LOSS_MODELS:
            raise ValueError(f"NavConfig.packet_loss_model must be one of {LOSS_MODELS}, got "
                             f"{self.packet_loss_model!r}")
        if self.world.sea_state not in (0, self.sea_state):
            # One sea state per env: the world's waves and the sensors' noise must not silently disagree.
            raise ValueError(f"NavConfig.sea_state ({self.sea_state!r}) and NavConfig.world.sea_state "
                             f"({self.world.sea_state!r}) disagree: set the sea state once, as NavConfig.sea_state")
        if self.action not in ACTION_INTERFACES:
            raise ValueError(f"NavConfig.action must be one of {ACTION_INTERFACES}, got {self.action!r}")
        if not (isinstance(self.course_range, (int, float)) and not isinstance(self.course_range, bool)
                and 0.0 < self.course_range <= math.pi):
            raise ValueError(f"NavConfig.course_range must be a number in (0, pi] (rad), got {self.course_range!r}")
        if self.course_scale not in COURSE_SCALES:
            raise ValueError(f"NavConfig.course_scale must be one of {COURSE_SCALES}, got {self.course_scale!r}")
        if self.course_reference not in COURSE_REFERENCES:
            raise ValueError(f"NavConfig.course_reference must be one of {COURSE_REFERENCES}, got "
                             f"{self.course_reference!r}")
        if self.observation == "fused":
            self.sensing()  # a channel that cannot exist (burst too short for the loss) fails here

    def sensing(self) -> SensingConfig | None:
        """The own ship's sensing (``observation="fused"``), else None."""
        if self.observation != "fused":
            return None
        try:
            return SensingConfig.with_channel(self.sea_state, self.latency_s, self.packet_loss,
                                              self.packet_loss_model, self.burst_length)
        except ValueError as exc:
            raise ValueError(f"NavConfig.burst_length / packet_loss: {exc}") from exc

    def world_config(self) -> WorldConfig:
        """``world`` with this config's ``sea_state``."""
        return self.world if self.world.sea_state == self.sea_state else replace(self.world, sea_state=self.sea_state)

    def navigation(self) -> NavigationConfig:
        """The own ship's :class:`~sb3_colregs.navigation.NavigationConfig` implied by these options.

        The risk replan uses the reward's safe distance and the COLREGs range; only targets inside
        1.2 × that range are tracked, since farther ones cannot trigger it.
        """
        r_colregs = self.world.colregs.r_colregs
        return NavigationConfig(
            # The EKF's radar fixes get the sea state's noise factor too (1 in calm water: unchanged).
            dt=self.dt, radar_period=self.radar_period,
            radar_std=self.radar_std * RadarConfig().noise_scale[self.sea_state],
            radar_range=min(self.sensor_range, 1.2 * r_colregs), risk_replan_time=self.risk_replan_time,
            risk_dcpa=self.reward.d_safe, r_colregs=r_colregs, prediction_horizon=self.prediction_horizon,
            current_aware_planning=self.current_aware_planning, coordination=self.coordination,
            coordinator=self.coordinator, sensing=self.sensing(),
        )


#: The NavConfig fields that say how an action is read (what a checkpoint records, ``action_interface``).
ACTION_INTERFACE_FIELDS: tuple[str, ...] = ("action", "course_range", "course_reference", "course_scale")


def action_interface(config: NavConfig) -> dict[str, Any]:
    """How the env reads an action: ``{"action": "rudder"}``, or with ``action="course"`` also its range (rad),
    reference and scale. Training stores it on the model (``nav_action_interface``, saved in the zip), and
    evaluation refuses a model on an env that reads actions otherwise.

    :param config: the env's options.
    """
    if config.action == "rudder":
        return {"action": "rudder"}
    return {name: getattr(config, name) for name in ACTION_INTERFACE_FIELDS}


def model_action_interface(model: Any) -> dict[str, Any]:
    """The action interface a model was trained with (``nav_action_interface``); a model without one (trained
    before the option existed, or outside ``sb3_colregs.train``) commands the rudder."""
    recorded = getattr(model, "nav_action_interface", None)
    return dict(recorded) if isinstance(recorded, Mapping) else {"action": "rudder"}


class ColregsNavEnv(gym.Env):
    """COLREGs-compliant navigation of an own ship (a Viknes 830 USV by default) among islands and traffic.

    ## Description

    Each episode generates a scenario from the env's seeded generator (or loads a fixed one), plans a global
    route with the enhanced D* Lite (current-aware, smoothed to the ship's turning radius), and then steps at
    the decision period ``dt`` (1 s): the agent commands rudder and speed; the targets follow their
    behaviours (constant course, waypoints, COLREGs give-way, erratic); the world integrates the Nomoto
    dynamics exactly and updates CPA, the latched COLREGs roles and the events. The global–local coordinator
    runs inside the env: a sustained cross-track error inflates the route's cells and replans; a sustained
    small DCPA replans around the EKF-predicted target tracks. Frame: NED, x north, y east, headings
    clockwise from north.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: ``[rudder command / δ_max, speed command]``, the speed command mapped
    linearly from [−1, 1] to [U_min, U_max] of the own ship. With ``action="course"`` the first component is a
    course over ground instead, ``course_range`` × a (× a·|a| with ``course_scale="square"``) from the route
    segment's course (or, with ``course_reference="nominal"``, from the navigation stack's nominal course), which
    the env's heading controller makes good. Out-of-range values are clipped; a NaN or infinite action raises
    ``ValueError`` and leaves the env unchanged.

    ## Observation Space

    ``Dict`` with a window of k frames (oldest first; at reset k copies of the first frame):
    ``nodes`` (k, N_max, 10), ``mask`` (k, N_max), ``rules`` (k, N_max, 6), ``ego`` (k, F_ego), float32 — see
    :mod:`sb3_colregs.envs.observation` and :mod:`sb3_colregs.envs.graph_features`. Pairwise edge features are
    derived from the nodes (:func:`~sb3_colregs.envs.graph_features.edge_features`). With ``observation="fused"``
    the target nodes come from the confirmed tracks of the radar/camera/AIS fusion instead of the true states, and
    a fifth key ``confidence`` (k, N_max) holds each node's track confidence (own ship 1, padding 0).

    ## Rewards

    ``α·safety + β·compliance + γ·efficiency`` (α 1.5, β 1.0, γ 0.3): see :mod:`sb3_colregs.envs.reward`;
    ``info["reward_terms"]`` holds the three unweighted terms every step. With ``RewardConfig(compliance="rules")``
    the compliance term is potential-based shaping plus the COLREGs scorer's verdict of each encounter, paid once
    (:mod:`sb3_colregs.envs.rule_reward`; ``info["verdicts"]`` lists the encounters paid so far at the episode's
    end).

    ## Starting State

    The scenario's own-ship start (heading, speed) and targets, from the generator and the reset seed.

    ## Episode End

    Terminated: goal reached (``goal_radius``), collision with a vessel (hull circles touch), grounding, or leaving
    the area (the last three with the collision penalty). Truncated: the time limit (the scenario's, else
    ``time_limit_factor`` × route length / cruise speed + ``time_limit_margin``). At the last step
    ``info["episode_metrics"]`` holds success, collision, grounding, timeout, path length, mean |curvature|,
    realised minimum range, minimum DCPA per target, energy, the compliance rate and the per-encounter results
    (:mod:`sb3_colregs.envs.metrics`), and ``info["is_success"]`` is set (for SB3's ``EvalCallback``).

    ## Arguments

    ``gymnasium.make("ColregsNav-v0", scenario="random", scenario_kwargs=None, case=None, config=None,
    render_mode=None, **config_overrides)``: ``scenario`` is a generator name (``static``, ``dynamic``,
    ``crossing``, ``imazu``, ``random``), a scenario file (YAML/JSON) or a ``ScenarioSpec``;
    ``scenario_kwargs`` go to the generator; ``case`` (1–22) selects an Imazu problem (random per episode
    when omitted); ``config`` is a :class:`NavConfig` and keyword overrides replace its fields.
    ``ColregsStatic-v0``, ``ColregsDynamic-v0``, ``ColregsCrossing-v0`` and ``ColregsImazu-v0`` preset
    ``scenario``. The sensing options ``observation`` (``"ground_truth"`` / ``"fused"``), ``sea_state`` (0–3),
    ``latency_s``, ``packet_loss``, ``packet_loss_model`` and ``burst_length`` are :class:`NavConfig` fields like
    the others; their defaults are the calm, ground-truth env. With ``observation="fused"`` every ``info`` has
    ``info["sensing"]`` (health, per-source health, lowest track confidence, number of tracks) and
    :meth:`sensing_health` gives the health the safety fallback reads.

    ## Version History

    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Path | ScenarioSpec = "random",
        scenario_kwargs: dict[str, Any] | None = None,
        case: int | None = None,
        config: NavConfig | None = None,
        render_mode: str | None = None,
        **config_overrides: Any,
    ) -> None:
        super().__init__()
        base = config if config is not None else NavConfig()
        if not isinstance(base, NavConfig):
            raise ValueError(f"config must be a NavConfig, got {type(base).__name__}")
        unknown = sorted(set(config_overrides) - set(NavConfig.__dataclass_fields__))
        if unknown:
            raise ValueError(f"unknown ColregsNavEnv option(s) {unknown}; NavConfig fields: "
                             f"{sorted(NavConfig.__dataclass_fields__)}")
        for name in ("reward", "coordinator", "world"):
            # A mapping (e.g. from --env-kwargs JSON) replaces those fields of the base config's section.
            if isinstance(config_overrides.get(name), Mapping):
                config_overrides[name] = _section(getattr(base, name), name, config_overrides[name])
        self.config = replace(base, **config_overrides) if config_overrides else base
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._scenario_kwargs: dict[str, Any] = {}
        self._fixed_spec: ScenarioSpec | None = None
        self._generator = ""
        self.set_scenario(scenario, scenario_kwargs, case)
        cfg = self.config
        self._fused = cfg.observation == "fused"
        if not self._fused and (cfg.latency_s > 0 or cfg.packet_loss > 0):
            gym.logger.warn("latency_s and packet_loss act on the AIS of the fused observation; with "
                            "observation='ground_truth' they change nothing (pass observation='fused')")
        self._builder = ObservationBuilder(cfg.window, cfg.max_vessels, cfg.n_lookahead, cfg.n_sectors,
                                           cfg.land_range, cfg.sensor_range, cfg.observe_manoeuvre,
                                           confidence=self._fused, manoeuvre_error_scale=cfg.manoeuvre_error_scale)
        self._world_config = cfg.world_config()
        #: Build the step's frame with the scalar builder (False: the numpy reference, for the tests).
        self._fast_frames = True
        self._open_sea = (float(cfg.land_range),) * cfg.n_sectors  # the land ranges without islands
        self.observation_space = self._builder.observation_space
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.world: World | None = None
        self.navigation = NavigationStack(self.config.navigation())
        self.guidance: Guidance | None = None
        self._renderer: Any = None

    # ------------------------------------------------------------------ scenarios
    def set_scenario(
        self, scenario: str | Path | ScenarioSpec, scenario_kwargs: dict[str, Any] | None = None,
        case: int | None = None,
    ) -> None:
        """Choose what the next resets generate (used by the curriculum through ``env_method``).

        :param scenario: generator name, scenario file path or ``ScenarioSpec``.
        :param scenario_kwargs: generator options.
        :param case: Imazu case 1–22 (only with ``scenario="imazu"``).
        """
        kwargs = dict(scenario_kwargs or {})
        if case is not None:
            if scenario != "imazu":
                raise ValueError(f"case is only valid with scenario='imazu', got scenario={scenario!r}")
            if isinstance(case, bool) or not (isinstance(case, (int, np.integer)) and 1 <= int(case) <= 22):
                raise ValueError(f"case must be an int in 1..22, got {case!r}")
            kwargs["case"] = int(case)
        if isinstance(scenario, ScenarioSpec):
            self._fixed_spec, self._generator = scenario, ""
        elif isinstance(scenario, str) and scenario in GENERATORS:
            # Validate the options now (a bad keyword must fail at construction, not at the first reset).
            generate(scenario, np.random.default_rng(0), **kwargs)
            self._fixed_spec, self._generator = None, scenario
        elif isinstance(scenario, (str, Path)) and (Path(scenario).suffix in _FILE_SUFFIXES or Path(scenario).exists()):
            self._fixed_spec, self._generator = ScenarioSpec.load(scenario), ""
        else:
            raise ValueError(f"scenario must be a generator name {sorted(GENERATORS)}, a YAML/JSON scenario file or "
                             f"a ScenarioSpec, got {scenario!r}")
        self._scenario_kwargs = kwargs

    def _next_spec(self) -> ScenarioSpec:
        if self._fixed_spec is not None:
            return self._fixed_spec
        return generate(self._generator, self.np_random, **self._scenario_kwargs)

    # ------------------------------------------------------------------ actions
    @property
    def own_params(self) -> Any:
        """:class:`~sb3_colregs.world.vessel.VesselParams` of the own ship."""
        return self._require_world().params[0]

    @property
    def dt(self) -> float:
        """Decision period in s."""
        return self.config.dt

    def action_to_commands(self, action: np.ndarray) -> tuple[float, float]:
        """Map an action in [−1, 1]² to (rudder command in rad, speed command in m/s) in the present state."""
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self._commands(float(a[0]), float(a[1]))

    def _commands(self, steer: float, speed: float) -> tuple[float, float]:
        """:meth:`action_to_commands` of an action already clipped to [−1, 1]², as two floats."""
        p = self.own_params
        if self.config.action == "course":
            scaled = steer * abs(steer) if self.config.course_scale == "square" else steer
            rudder = self._course_rudder(self.course_reference() + scaled * self.config.course_range)
        else:
            rudder = steer * p.delta_max
        return rudder, p.U_min + 0.5 * (speed + 1.0) * (p.U_max - p.U_min)

    def _speed_action(self, speed: float) -> float:
        p = self.own_params
        span = p.U_max - p.U_min
        return 2.0 * (speed - p.U_min) / span - 1.0 if span > 0 else 0.0

    def _course_rudder(self, course: float) -> float:
        """The rudder command (rad) of the course loop for a course over ground to make good."""
        world = self._require_world()
        fleet = world.fleet
        v = world.velocity[0]
        return self._heading_controller.course_rudder(course, float(fleet.heading[0]), float(fleet.yaw_rate[0]),
                                                      float(fleet.speed[0]), float(v[0]), float(v[1]))

    def course_reference(self) -> float:
        """The course (rad) that a zero first action makes good with ``action="course"`` in the present state:
        the route segment's course, or the stack's nominal course (``NavConfig.course_reference``)."""
        world = self._require_world()
        if self.config.course_reference == "route":
            return float(self.navigation.guidance.course)
        fleet = world.fleet
        v = world.velocity[0]
        cog = course_over_ground(float(fleet.heading[0]), float(v[0]), float(v[1]))
        return self.navigation.nominal(fleet.position[0], cog)[0]

    def commands_to_action(self, rudder: float, speed: float) -> np.ndarray:
        """Inverse of :meth:`action_to_commands` (clipped to the action box); rudder interface only.

        :raises ValueError: with ``action="course"``, where a rudder command is not an action (use
            :meth:`course_to_action`).
        """
        if self.config.action != "rudder":
            raise ValueError(f"commands_to_action: this env's action interface is {self.config.action!r}: its "
                             "first action component is a course, not a rudder command; a controller that commands "
                             "the rudder (ORCA, DWA, the route follower, hold-course) drives the env made with "
                             "action='rudder', the COLREGs expert drives both (course_to_action)")
        p = self.own_params
        return np.clip(np.array([rudder / p.delta_max, self._speed_action(speed)], dtype=np.float32), -1.0, 1.0)

    def course_to_action(self, course: float, speed: float) -> np.ndarray:
        """The action of a course over ground (rad) and a speed command (m/s) with ``action="course"`` (clipped to
        the action box: a course farther than ``course_range`` from :meth:`course_reference` saturates).

        :raises ValueError: with ``action="rudder"``.
        """
        if self.config.action != "course":
            raise ValueError(f"course_to_action: this env's action interface is {self.config.action!r} (make it "
                             "with action='course' to command courses)")
        offset = float(wrap_to_pi(course - self.course_reference())) / self.config.course_range
        if self.config.course_scale == "square":
            offset = math.copysign(math.sqrt(min(abs(offset), 1.0)), offset)
        return np.clip(np.array([offset, self._speed_action(speed)], dtype=np.float32), -1.0, 1.0)

    def _require_world(self) -> World:
        if self.world is None:
            raise RuntimeError("ColregsNavEnv: call reset() first")
        return self.world

    @property
    def coordinator(self) -> Coordinator | None:
        """The own ship's global–local coordinator (route, replan log), None before the first reset."""
        return self.navigation.coordinator

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        cfg = self.config
        spec = self._next_spec()
        world = World(spec, self.np_random, self._world_config)
        cruise = spec.own_ship.speed if spec.own_ship.speed > 0 else 0.5 * world.params[0].U_max
        try:
            guidance = self.navigation.reset(world, self.np_random, cruise_speed=cruise)
        except UnreachableGoalError as exc:
            msg = f"scenario {spec.name!r} (seed {seed}): no route from the start to the goal: {exc}"
            raise ValueError(msg) from exc
        self.world, self.scenario_spec, self.guidance = world, spec, guidance
        route_length = _polyline_length(self.navigation.route)
        self.time_limit = spec.time_limit or cfg.time_limit_factor * route_length / cruise + cfg.time_limit_margin
        self._speed_cmd_frac = float(np.clip(np.float32(self._speed_action(spec.own_ship.speed)), -1.0, 1.0))
        self._heading_controller = HeadingController(world.params[0])
        obs = self._builder.reset(self._frame())
        self._reference = RoleReference(world.n_targets)
        self._reference.update(world.roles, float(world.fleet.cog[0]), float(world.fleet.speed[0]))
        self._potential = 0.0  # no role is latched before the first step's update has run
        rc = cfg.reward
        self._ledger = VerdictLedger(cfg.world.colregs, rc.c_verdict, rc.c_rule_score, rc.verdict_delay)
        self._ledger.reset(world.n_targets)
        cruise_power = float(world.energy.power(np.array([cruise]), np.zeros(1))[0])
        self._cruise_step_energy = max(cruise_power * cfg.dt, 1e-9)
        self._episode_return = 0.0
        self._episode_over = False
        return obs, {"scenario": spec.name, "time_limit": self.time_limit, "route_length_m": route_length}

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray):
        world = self._require_world()
        if self._episode_over:
            # Gymnasium leaves stepping past the end undefined; here it would pay the goal bonus again and flip
            # ``terminated`` back to False, so it is an error, like stepping before reset.
            raise RuntimeError("ColregsNavEnv: the episode has ended (terminated or truncated); call reset()")
        rudder, speed = _checked_action_values(action)
        prev_goal, prev_speed = world.goal_distance, float(world.fleet.speed[0])
        prev_energy = float(world.energy.energy_j[0])
        world.step(*self._commands(rudder, speed), self.config.dt)
        self._step_energy = float(world.energy.energy_j[0]) - prev_energy
        self._speed_cmd_frac = speed
        self.guidance = self.navigation.update(world)
        self._reference.update(world.roles, float(world.fleet.cog[0]), float(world.fleet.speed[0]))
        success = world.goal_distance <= self.config.goal_radius
        terminated = bool(success or world.collision or world.grounded or world.out_of_area)
        truncated = bool(not terminated and world.time >= self.time_limit)
        reward, terms = self._reward(success, prev_goal, prev_speed, terminated, terminated or truncated)
        self._episode_return += reward
        near_miss = world.n_targets > 0 and float(world.ranges.min()) < self.config.world.colregs.r_min
        info: dict[str, Any] = {
            "reward_terms": terms,
            "replanned": bool(self.guidance.replanned),
            "roles": world.roles.copy(),
            "near_miss": bool(near_miss),
            "out_of_area": bool(world.out_of_area),
        }
        if self._fused:
            info["sensing"] = self._sensing_info()
        obs = self._push_frame()
        self._episode_over = terminated or truncated
        if terminated or truncated:
            if self.config.reward.compliance == "rules":
                info["verdicts"] = list(self._ledger.paid)
            info["episode_metrics"] = self._episode_metrics(bool(success), truncated).to_dict()
            info["is_success"] = bool(success)
        return obs, float(reward), terminated, truncated, info

    # ------------------------------------------------------------------ internals
    def _reward(self, success: bool, prev_goal: float, prev_speed: float, terminal: bool, done: bool
                ) -> tuple[float, dict[str, float]]:
        """The weighted reward and its three unweighted terms after a step (``terminal``: terminated; ``done``:
        terminated or truncated)."""
        world, cfg = self.world, self.config
        rc, fleet, p = cfg.reward, world.fleet, world.params[0]
        collided = world.collision or world.grounded
        dcpa, roles = world.dcpa, world.roles
        r_colregs = cfg.world.colregs.r_colregs
        # Leaving the area is a failed mission, penalised like a collision: without it, driving off the chart
        # would end a stream of negative rewards for free (an exploit SAC finds early in training).
        if collided or world.out_of_area:
            safety = -rc.c_collision  # safety_term's first case
        elif any(t > 0 and r < r_colregs and d <= rc.d_safe
                 for t, r, d in zip(world.tcpa.tolist(), world.ranges.tolist(), dcpa.tolist())):
            safety = safety_term(rc, False, dcpa, (world.tcpa > 0) & (world.ranges < r_colregs))
        else:
            safety = 0.0  # safety_term without a closing target inside d_safe (most steps), without its numpy calls
        # compliance_term on the role references' changes, in floats (bit for bit; 0.0 without a latched role)
        compliance = compliance_from_references(rc, roles, self._reference, float(fleet.cog[0]),
                                                float(fleet.speed[0]), dcpa, world.ranges)
        if rc.compliance == "rules":
            potential, compliance = compliance, shaping(compliance, self._potential, rc.shaping_gamma, terminal)
            self._potential = potential
            compliance += self._ledger.update(world, done)
        accel = abs(float(fleet.speed[0]) - prev_speed) / cfg.dt
        efficiency = efficiency_term(rc, prev_goal - world.goal_distance, self.guidance.cross_track_error,
                                     float(fleet.rudder[0]) / p.delta_max, min(accel / p.accel_max, 1.0), success,
                                     self._step_energy / self._cruise_step_energy)
        reward = total_reward(rc, safety, compliance, efficiency)
        return reward, {"safety": safety, "compliance": compliance, "efficiency": efficiency}

    def _episode_metrics(self, success: bool, truncated: bool) -> EpisodeMetrics:
        world = self.world
        return episode_metrics(
            world.trajectory(), success=success, collision=bool(world.collision), grounding=bool(world.grounded),
            timeout=truncated, energy_mj=world.energy_mj, colregs_config=self.config.world.colregs,
            out_of_area=bool(world.out_of_area and not (success or world.collision or world.grounded)),
            scenario=self.scenario_spec.name, episode_return=self._episode_return,
            n_replans=self.navigation.n_replans,
            compliance=self._ledger.final if self.config.reward.compliance == "rules" else None,
        )

    def _frame(self) -> dict[str, np.ndarray]:
        """The present frame from the numpy reference builder (at reset; the oracle of :meth:`_push_frame`)."""
        return self._builder.frame(*self._frame_inputs(reference=True))

    def _push_frame(self) -> dict[str, np.ndarray]:
        """Slide the observation window by the present frame: the scalar builder writing straight into the
        window (bit for bit ``push(_frame())``, ``tests/test_frame_rows.py``), or the numpy reference with
        ``_fast_frames = False``."""
        if not self._fast_frames:
            return self._builder.push(self._frame())
        inputs = self._frame_inputs(reference=False)
        if self._fused:
            return self._builder.push_state(*inputs)
        return self._builder.push_state(*inputs, ranges=self.world.ranges)

    def _frame_inputs(self, reference: bool) -> tuple[Any, ...]:
        """The arguments of ``ObservationBuilder.frame`` / ``push_state`` now; the ego vector from the numpy
        reference (``reference``) or its scalar twin."""
        world, cfg, g = self.world, self.config, self.guidance
        fleet = world.fleet
        p = world.params[0]
        pos = fleet.position
        heading = fleet.heading
        own = pos[0]
        if world.chart.islands:
            land: Any = world.chart.sector_ranges(own, float(heading[0]), cfg.n_sectors, cfg.land_range)
        else:
            land = np.full(cfg.n_sectors, cfg.land_range) if reference else self._open_sea
        if world.current.is_zero:
            current: Any = np.zeros(2) if reference else (0.0, 0.0)
        else:
            current = world.current.velocity(own[None])[0]
        b = self._builder
        ego = (b.ego_vector if reference else b.ego_values)(
            own_position=own, own_heading=float(heading[0]), sog=float(fleet.sog[0]),
            yaw_rate_frac=float(fleet.yaw_rate[0]) / p.r_max, rudder_frac=float(fleet.rudder[0]) / p.delta_max,
            speed_cmd_frac=self._speed_cmd_frac, cte=g.cross_track_error, heading_error=g.heading_error,
            waypoints=g.waypoints[: cfg.n_lookahead], goal=world.goal, land_ranges=land, current=current,
            time_left_frac=max(0.0, 1.0 - world.time / self.time_limit),
            manoeuvre=self._manoeuvre_features() if cfg.observe_manoeuvre else None,
        )
        if self._fused:
            return self._fused_inputs(ego)
        return pos, heading, world.velocity, fleet.sog, world.lengths, world.roles, ego

    def _manoeuvre_features(self) -> tuple[float, float] | None:
        m = self.navigation.manoeuvre
        if m is None:
            return None
        fleet = self._require_world().fleet
        return float(wrap_to_pi(m.course - float(fleet.cog[0]))), float(m.speed_factor)

    def _fused_inputs(self, ego: Any) -> tuple[Any, ...]:
        """The frame's inputs with the vessel nodes from the confirmed tracks (own ship from its own navigation)."""
        world, fleet = self.world, self.world.fleet
        tr = self.navigation.tracks
        k = 0 if tr is None else len(tr)
        pos = np.empty((k + 1, 2))
        vel = np.empty((k + 1, 2))
        pos[0] = fleet.position[0]
        vel[0] = world.velocity[0]
        heading = np.empty(k + 1)
        heading[0] = fleet.heading[0]
        length = np.empty(k + 1)
        length[0] = world.lengths[0]
        roles = np.zeros(k, dtype=np.int64)
        conf = np.zeros(k)
        if k:
            pos[1:], vel[1:] = tr.position, tr.velocity
            heading[1:] = np.arctan2(tr.velocity[:, 1], tr.velocity[:, 0])  # course over ground for the heading
            length[1:] = np.where(np.isnan(tr.length), UNKNOWN_LENGTH, tr.length)
            # The latched roles are the world's (its role tracker runs on the true states): a track inherits the
            # role of the vessel it follows, a false-alarm track none.
            real = tr.truth >= 0
            roles[real] = np.asarray(world.roles)[tr.truth[real]]
            conf = tr.confidence
        sog = np.hypot(vel[:, 0], vel[:, 1])
        return pos, heading, vel, sog, length, roles, ego, conf

    def sensing_health(self) -> float:
        """Health of what the agent sees, in [0, 1]: 1 with the ground-truth observation; with the fused one the
        lowest of the sources' health (radar, camera: :meth:`~sb3_colregs.navigation.fusion.TrackFusion.health`)
        and of the confidences of the confirmed tracks inside the COLREGs range."""
        if not self._fused or self.navigation.sensing is None:
            return 1.0
        return float(self._sensing_info()["health"])

    def _sensing_info(self) -> dict[str, Any]:
        suite = self.navigation.sensing
        sources = suite.health
        beat = [v for name, v in sources.items() if name in ("radar", "camera")]
        tr = self.navigation.tracks
        conf = 1.0
        if tr is not None and len(tr):
            near = np.hypot(*(tr.position - self.world.fleet.position[0]).T) <= self.config.world.colregs.r_colregs
            if near.any():
                conf = float(tr.confidence[near].min())
        health = min([conf, *beat])
        return {"health": health, "sources": sources, "min_confidence": conf, "n_tracks": 0 if tr is None else len(tr)}

    # ------------------------------------------------------------------ render
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        world = self._require_world()
        if self._renderer is None:
            from sb3_colregs.envs.render import Renderer

            self._renderer = Renderer(self.render_mode)
        traj = world.trajectory()
        return self._renderer.draw(
            area=world.chart.area, islands=list(world.chart.islands), route=self.coordinator.route, goal=world.goal,
            tracks=traj.position, heading=world.fleet.heading, length=world.lengths,
            title=f"{self.scenario_spec.name}  t = {world.time:.0f} s",
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _checked_action_values(action: np.ndarray) -> tuple[float, float]:
    """:func:`_checked_action` as two floats; a float32/float64 array of shape (2,) (what SB3 and the tests pass)
    takes a path without numpy calls (~1 µs instead of ~9 µs), anything else the full check."""
    if type(action) is np.ndarray and action.shape == (2,) and action.dtype.char in "fd":
        a0, a1 = action.tolist()  # exact: float32 and float64 values are doubles
        if math.isfinite(a0) and math.isfinite(a1):
            # np.clip's values (-0.0 included) without the ufunc call.
            a0 = -1.0 if a0 < -1.0 else (1.0 if a0 > 1.0 else a0)
            return a0, (-1.0 if a1 < -1.0 else (1.0 if a1 > 1.0 else a1))
    a = _checked_action(action)
    return float(a[0]), float(a[1])


def _checked_action(action: np.ndarray) -> np.ndarray:
    """The action as float64 clipped to [-1, 1]; a wrong type or shape or a non-finite value raises ``ValueError``."""
    raw = np.asarray(action)
    # Real numbers only: numpy would silently read "0.5" as 0.5, True as 1.0 and drop an imaginary part; a sequence
    # that mixes bools with numbers becomes a number array, so the items of anything but an array are checked too.
    if raw.dtype.kind not in "fiu" or (not isinstance(action, np.ndarray) and any(
            isinstance(x, (bool, np.bool_)) for x in np.asarray(action, dtype=object).ravel().tolist())):
        raise ValueError(f"action must be real numbers (float or int), got dtype {raw.dtype} ({action!r})")
    with np.errstate(over="ignore"):  # a longdouble beyond float64 becomes inf, refused below
        a = raw.astype(np.float64)
    if a.shape != (2,):
        raise ValueError(f"action must have shape (2,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.tolist()}; the env state is unchanged")
    return np.clip(a, -1.0, 1.0)


def _section(current: Any, name: str, values: Mapping[str, Any]) -> Any:
    """``current`` (a config dataclass) with the fields in ``values`` replaced; unknown names are an error."""
    known = current.__dataclass_fields__
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown {name} option(s) {unknown}; {type(current).__name__} fields: {sorted(known)}")
    return replace(current, **values)


def _polyline_length(points: np.ndarray) -> float:
    seg = np.diff(points, axis=0)
    return float(np.hypot(seg[:, 0], seg[:, 1]).sum())
