"""``ColregsTeamEnv``: the team tasks as a PettingZoo ``ParallelEnv`` (Chen et al. 2025, Sec. 4.1).

Built on the single-ship env's pieces: the :class:`~sb3_colregs.world.world.World` with several controlled ships,
its chart, dynamics and events; one :class:`~sb3_colregs.navigation.NavigationStack` per observing ship; the graph
observation window of :class:`~sb3_colregs.envs.observation.ObservationBuilder`; the reward terms of
:mod:`sb3_colregs.envs.reward`; COLREGs roles (:class:`~sb3_colregs.colregs.RoleTracker`) and scoring
(:func:`~sb3_colregs.colregs.score_episode`) towards the neutral vessels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from sb3_colregs.colregs import RoleTracker, score_episode
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.envs.graph_features import N_NODE_FEATURES, POS_SCALE, VEL_SCALE
from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.envs.reward import (
    RewardConfig,
    RoleReference,
    compliance_term,
    efficiency_term,
    safety_term,
    total_reward,
)
from sb3_colregs.navigation import COORDINATIONS, NavigationConfig, NavigationStack
from sb3_colregs.planning.coordinator import CoordinatorConfig, UnreachableGoalError
from sb3_colregs.teams.heuristics import make_heuristic
from sb3_colregs.teams.metrics import LOST_STATUSES, TeamEpisodeMetrics, team_episode_metrics
from sb3_colregs.teams.rules import apply_events, judge
from sb3_colregs.teams.tasks import SIDES, TaskParams, TeamLayout, check_task, generate_layout, role_names
from sb3_colregs.teams.view import TeamView
from sb3_colregs.units import check_positive
from sb3_colregs.world.energy import EnergyMeter
from sb3_colregs.world.world import World, WorldConfig

__all__ = ["KINDS", "OBSERVATION_LAYOUTS", "OUTCOMES", "STATUSES", "TASK_FEATURES", "ColregsTeamEnv", "TeamConfig",
           "split_observation"]

#: Columns of the ``kind`` observation key: the node's relation to the observing ship (one-hot over the first
#: five) plus a flag for a team ship out of play.
KINDS: tuple[str, ...] = ("self", "teammate", "opponent", "neutral", "escorted", "out_of_play")
#: Columns of the ``task`` observation key (body frame of the observer, positions / POS_SCALE, velocities /
#: VEL_SCALE; the features a task does not have are 0).
TASK_FEATURES: tuple[str, ...] = (
    "zone_x", "zone_y", "zone_radius", "zone_edge",  # area defense: zone centre, radius, signed distance to edge
    "escorted_x", "escorted_y", "escorted_vx", "escorted_vy",  # escort: the escorted ship
    "escorted_goal_x", "escorted_goal_y",  # escort: its destination
    "escape_x", "escape_y", "escape_radius",  # pursuit–evasion: arena centre and escape distance
    "is_blue", "active", "team_active", "opponents_active", "time_left",
)
#: Values of ``TeamConfig.observation``.
OBSERVATION_LAYOUTS: tuple[str, ...] = ("packed", "keys")
#: Episode outcomes (from a team's point of view).
OUTCOMES: tuple[str, ...] = ("win", "loss", "draw")
#: Status of a team ship; every status but ``"active"`` is out of play for the rest of the episode.
STATUSES: tuple[str, ...] = ("active", "captured", "collided", "grounded", "out_of_area", "escaped")


@dataclass(frozen=True)
class TeamConfig:
    """Options of :class:`ColregsTeamEnv` shared by every task (SI units).

    :param dt: decision period, s.
    :param window: k, frames per observation.
    :param max_vessels: N_max of the graph window, the observer included.
    :param n_lookahead: route look-ahead waypoints in ``ego``.
    :param n_sectors: land-range sectors in ``ego``.
    :param land_range: maximum land range, m.
    :param sensor_range: vessels farther than this are not observed, m.
    :param observation: ``"packed"`` (kinds appended to the node columns, task features to the ego vector) or
        ``"keys"`` (separate ``kind`` and ``task`` keys); see :class:`ColregsTeamEnv`, "Observation Space".
    :param time_limit: episode time limit (when the layout's scenario gives none), s; a time-out is a draw.
    :param capture_radius: a red ship this close to an active blue ship is captured, m.
    :param strike_radius: escort: a red ship this close to the escorted ship has struck it, m.
    :param arrival_radius: escort: the escorted ship has arrived inside this distance of its destination, m.
    :param r_win: terminal reward of a win (every agent of the team).
    :param r_loss: terminal penalty of a loss.
    :param c_capture: reward per opponent put out of play, penalty per own ship lost (every agent of the team).
    :param risk_replan_time: as ``NavConfig.risk_replan_time``, s.
    :param radar_period: s between radar sweeps of a navigation stack.
    :param radar_std: radar σ, m.
    :param prediction_horizon: EKF prediction put into the planner costs, s.
    :param coordination: the navigation stacks' coordination (``"role_agnostic"`` or ``"role_aware"``).
    :param coordinator: the navigation stacks' coordinator settings (a longer cross-track time than the
        single-ship env's: a team ship leaves its route by design).
    :param reward: the paper's reward constants (``compliance="paper"`` only).
    :param world: world options.
    """

    dt: float = 1.0
    window: int = 10
    max_vessels: int = 12
    n_lookahead: int = 3
    n_sectors: int = 12
    land_range: float = 2000.0
    sensor_range: float = 5000.0
    observation: str = "packed"
    time_limit: float = 600.0
    capture_radius: float = 150.0
    strike_radius: float = 100.0
    arrival_radius: float = 100.0
    r_win: float = 100.0
    r_loss: float = 100.0
    c_capture: float = 10.0
    risk_replan_time: float = 30.0
    radar_period: float = 2.0
    radar_std: float = 8.0
    prediction_horizon: float = 120.0
    coordination: str = "role_agnostic"
    coordinator: CoordinatorConfig = field(
        default_factory=lambda: CoordinatorConfig(n_lookahead=3, planner="two_level", cte_time=120.0,
                                                  replan_cooldown=60.0))
    reward: RewardConfig = field(default_factory=RewardConfig)
    world: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self) -> None:
        for name in ("dt", "land_range", "sensor_range", "time_limit", "capture_radius", "strike_radius",
                     "arrival_radius", "risk_replan_time", "radar_period", "radar_std", "prediction_horizon"):
            check_positive(f"TeamConfig.{name}", getattr(self, name))
        for name in ("r_win", "r_loss", "c_capture"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"TeamConfig.{name}: must be a finite number >= 0, got {v!r}")
        for name, low in (("window", 1), ("max_vessels", 2), ("n_lookahead", 1), ("n_sectors", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"TeamConfig.{name}: must be an int >= {low}, got {v!r}")
        if self.observation not in OBSERVATION_LAYOUTS:
            raise ValueError(f"TeamConfig.observation: must be one of {OBSERVATION_LAYOUTS}, got {self.observation!r}")
        if self.coordination not in COORDINATIONS:
            raise ValueError(f"TeamConfig.coordination: must be one of {COORDINATIONS}, got {self.coordination!r}")
        for name, cls in (("coordinator", CoordinatorConfig), ("reward", RewardConfig), ("world", WorldConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"TeamConfig.{name}: must be a {cls.__name__}")
        if self.reward.compliance != "paper":
            raise ValueError("TeamConfig.reward.compliance: the team env pays the paper's per-step compliance term "
                             f"only (\"paper\"), got {self.reward.compliance!r}")
        if not self.world.record:
            raise ValueError("TeamConfig.world.record: must be True (the COLREGs scoring needs the trajectory)")

    def navigation(self) -> NavigationConfig:
        """The navigation stack options of every team ship (as ``NavConfig.navigation``)."""
        r_colregs = self.world.colregs.r_colregs
        return NavigationConfig(
            dt=self.dt, radar_period=self.radar_period, radar_std=self.radar_std,
            radar_range=min(self.sensor_range, 1.2 * r_colregs), risk_replan_time=self.risk_replan_time,
            risk_dcpa=self.reward.d_safe, r_colregs=r_colregs, prediction_horizon=self.prediction_horizon,
            current_aware_planning=True, coordination=self.coordination, coordinator=self.coordinator,
        )


class _Observer:
    """What one observing ship keeps: its navigation stack, observation window, roles towards the neutrals."""

    def __init__(self, row: int, nav: NavigationStack, builder: ObservationBuilder, tracker: RoleTracker,
                 reference: RoleReference, speed_cmd_frac: float) -> None:
        self.row = row
        self.nav = nav
        self.builder = builder
        self.tracker = tracker
        self.reference = reference
        self.roles = np.zeros(tracker.n_targets, dtype=np.int8)
        self.speed_cmd_frac = speed_cmd_frac
        self.guidance: Any = None
        self.last: dict[str, np.ndarray] = {}  # the latest observation window


class ColregsTeamEnv(ParallelEnv):
    """Team tasks among neutral traffic: escort, area defense (blockade), pursuit–evasion.

    ## Description

    Two teams of ships (``"blue"``: defenders / escorts / pursuers; ``"red"``: attackers / evaders) in one world
    with neutral vessels (and, in the escort task, the escorted ship on its route); layouts come from
    :func:`~sb3_colregs.teams.tasks.generate_layout` with the reset seed. The neutrals hold course by default;
    ``neutral_behaviours`` (a :class:`~sb3_colregs.teams.tasks.TaskParams` field, e.g. ``{"give_way": 0.5,
    "erratic": 0.25}``) mixes in the single-ship traffic behaviours: a ``give_way`` neutral keeps the COLREGs
    towards every other vessel, team ships included. The PettingZoo agents are the ships
    of the *learning team* (``learning_team``); the other team is driven inside the env by the *opponent*, a
    heuristic of :mod:`sb3_colregs.teams.heuristics` by name or any :class:`~sb3_colregs.teams.view.TeamPolicy`
    (:meth:`set_opponent`, or ``reset(options={"opponent": ...})``). Every ship is a Viknes 830 by default;
    speed caps per side (the capturing side is faster). Frame: NED, headings clockwise from north.

    ## Action Space

    Per agent ``Box(-1, 1, (2,), float32)``: ``[rudder / δ_max, speed]``, the speed mapped linearly from [−1, 1] to
    [U_min, the ship's speed cap]. A ship out of play ignores its action. An agent missing from the action dict
    keeps rudder 0 and its last speed command.

    ## Observation Space

    Per agent the single-ship env's ``Dict`` window of k frames (``nodes``, ``mask``, ``rules``, ``ego``; row 0 is
    the agent, then the nearest N_max − 1 vessels in sensor range) with the team facts added: per node its
    :data:`KINDS` (self, teammate, opponent, neutral, escorted: one-hot; and an out-of-play flag), per frame the
    :data:`TASK_FEATURES` (zone, escorted ship, escape circle relative to the agent, team status, time left). With
    ``TeamConfig.observation="packed"`` (the default) they are appended as columns: ``nodes`` (k, N_max, 10 + 6)
    = ``NODE_FEATURES`` + :data:`KINDS`, ``ego`` (k, F_ego + 18) = the ego columns + :data:`TASK_FEATURES`, so the
    unchanged :class:`~sb3_colregs.nn.TEFeaturesExtractor` reads them (it takes any node and ego width); with
    ``"keys"`` they are two extra keys ``kind`` (k, N_max, 6) and ``task`` (k, 18) and ``nodes`` / ``ego`` keep
    the single-ship widths (an extractor that ignores unknown keys then ignores them).
    :func:`split_observation` gives the four parts of either layout. ``rules`` holds the agent's latched COLREGs
    role towards each *neutral* (none towards the teams' ships). ``ego``'s route entries come from the agent's
    navigation stack, whose goal is its station (:mod:`sb3_colregs.teams.tasks`).

    ## Rules

    Judged after every world step (:mod:`sb3_colregs.teams.rules`, in this order): a team ship that touches any
    vessel, grounds or leaves the chart is out of play (it stops and stays afloat as an obstacle); an active red
    ship within ``capture_radius`` of an active blue ship is captured; then the task events — breach of the zone,
    strike on the escorted ship (``strike_radius``, or a hull touching it), its arrival (``arrival_radius``), an
    evader's escape. Outcome for blue (red's is the mirror), the first that applies: a team whose ship touched a
    *neutral* this step has not won — it loses (both: draw); the escorted ship touched by a neutral — draw; breach /
    strike / escape — loss; both teams out of play — draw; every red ship out of play or arrival — win; every blue
    ship out of play — loss; time limit — draw (truncation).

    ## Rewards

    Per agent ``α·safety + β·compliance + γ·efficiency + objective``: the paper's safety term (−C_coll on the step
    the ship goes out of play by a collision, grounding or leaving the chart; the DCPA penalty towards *neutrals*
    at risk), the paper's compliance term for its latched roles towards neutrals, the efficiency term with the
    task progress in place of the goal progress (distance to the nearest active opponent for blue; to the zone
    edge, the escorted ship or the escape circle for red), no path term, the control effort and energy; the
    shared *objective*: ``c_capture`` per opponent ship put out of play this step, ``−c_capture`` per own ship lost
    (not for an evader's escape), and ``±r_win / r_loss`` at the end. Ships out of play get the shared terms
    only. ``info[agent]["reward_terms"]`` has the four unweighted terms.

    ## Episode End

    Every agent terminates together when an outcome is decided, or is truncated together at the time limit; at
    that step ``info[agent]`` has ``outcome`` (the agent's team's), ``reason`` and ``episode_metrics``
    (:class:`~sb3_colregs.teams.metrics.TeamEpisodeMetrics` as a dict). Agents never leave before the end
    (SuperSuit's vector conversion needs a fixed agent set): ``info[agent]["active"]`` tells whether a ship is in
    play.

    ## Arguments

    ``make_team_env(task, learning_team="blue", opponent=None, config=None, layout=None, **kwargs)``: ``task`` one
    of ``"escort"``, ``"area_defense"``, ``"pursuit_evasion"``; ``learning_team`` ``"blue"``/``"red"`` or a role
    name (``"defenders"``, ``"attackers"``, ...); ``opponent`` a heuristic name or a team policy (default
    ``"direct_rush"`` against blue, ``"intercept"`` against red); ``layout`` a fixed
    :class:`~sb3_colregs.teams.tasks.TeamLayout` for every episode; ``kwargs`` are :class:`TeamConfig` fields
    or :class:`~sb3_colregs.teams.tasks.TaskParams` fields (team sizes by their task's names: ``n_defenders``,
    ``n_attackers``, ``n_escorts``, ``n_pursuers``, ``n_evaders``).

    ## Version History

    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"name": "colregs_team_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(
        self,
        task: str,
        learning_team: str = "blue",
        opponent: Any = None,
        config: TeamConfig | None = None,
        layout: TeamLayout | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__()
        self.render_mode = None  # no live rendering; ``sb3_colregs.teams.plot`` pictures a finished episode
        self.task = check_task(task)
        base = config if config is not None else TeamConfig()
        if not isinstance(base, TeamConfig):
            raise ValueError(f"config: must be a TeamConfig, got {type(base).__name__}")
        names = {f.name for f in fields(TeamConfig)}
        overrides = {k: v for k, v in kwargs.items() if k in names}
        self.config = replace(base, **overrides) if overrides else base
        params = TaskParams.for_task(task, **{k: v for k, v in kwargs.items() if k not in names})
        if layout is not None:
            self._check_layout(layout, params, sizes=False)
            params = replace(params, n_blue=layout.n_blue, n_red=layout.n_red)
        self.params = params
        self._fixed_layout = layout
        self.learning_team = self._side(learning_team)
        self.opponent_team = "red" if self.learning_team == "blue" else "blue"
        roles = role_names(task)
        self.side_agents: dict[str, tuple[str, ...]] = {
            "blue": tuple(f"{roles['blue']}_{i}" for i in range(params.n_blue)),
            "red": tuple(f"{roles['red']}_{i}" for i in range(params.n_red)),
        }
        self.possible_agents = list(self.side_agents[self.learning_team])
        self.agents: list[str] = []
        cfg = self.config
        self._template = ObservationBuilder(cfg.window, cfg.max_vessels, cfg.n_lookahead, cfg.n_sectors,
                                            cfg.land_range, cfg.sensor_range)
        base_space = self._template.observation_space
        k, n = cfg.window, cfg.max_vessels
        if cfg.observation == "keys":
            self._obs_space = spaces.Dict({
                **base_space.spaces,
                "kind": spaces.Box(0.0, 1.0, (k, n, len(KINDS)), np.float32),
                "task": spaces.Box(-np.inf, np.inf, (k, len(TASK_FEATURES)), np.float32),
            })
        else:
            f_ego = self._template.ego_dim + len(TASK_FEATURES)
            self._obs_space = spaces.Dict({
                **base_space.spaces,
                "nodes": spaces.Box(-np.inf, np.inf, (k, n, N_NODE_FEATURES + len(KINDS)), np.float32),
                "ego": spaces.Box(-np.inf, np.inf, (k, f_ego), np.float32),
            })
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        n_vessels = layout.n_vessels if layout is not None else (
            params.n_blue + params.n_red + (task == "escort") + params.n_neutrals)
        #: The global state of :meth:`state` (a centralised critic's input): per vessel in fleet order its position
        #: relative to the area centre / POS_SCALE (north, east), ground velocity / VEL_SCALE and an in-play flag
        #: (1 for the escorted ship and the neutrals), then the fraction of the time limit left.
        self.state_space = spaces.Box(-np.inf, np.inf, (5 * n_vessels + 1,), np.float32)
        self._rng = np.random.default_rng()
        self.world: World | None = None
        self.layout: TeamLayout | None = None
        self.opponent: Any = None
        default = "direct_rush" if self.opponent_team == "red" else "intercept"
        self.set_opponent(default if opponent is None else opponent)

    # ------------------------------------------------------------------ PettingZoo API
    def observation_space(self, agent: str) -> spaces.Dict:
        # One space object for every agent and call: PettingZoo seeds and compares them by identity.
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def set_opponent(self, opponent: Any) -> None:
        """The policy of the other team from the next reset on: a heuristic name or a team policy object.

        :raises ValueError: for an unknown name or an object without ``act``.
        """
        if isinstance(opponent, str):
            opponent = make_heuristic(opponent)
        if not callable(getattr(opponent, "act", None)):
            raise ValueError(f"opponent: must be a heuristic name or an object with act(view, rng), got {opponent!r}")
        check = getattr(opponent, "check", None)
        if callable(check):
            check(_probe_view(self.task, self.opponent_team))
        self.opponent = opponent

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = dict(options or {})
        if options.get("opponent") is not None:
            self.set_opponent(options["opponent"])
        layout = options.get("layout") or self._fixed_layout
        if layout is not None:
            self._check_layout(layout, self.params)
        else:
            layout = generate_layout(self.params, self._rng)
        cfg = self.config
        rng = self._rng
        # A give-way neutral keeps the rules towards every vessel (team ships, escorted ship, other neutrals), not
        # only towards row 0 as in the single-ship world.
        world = World(layout.spec, rng, cfg.world, controlled=layout.team_rows,
                      give_way_to=tuple(range(layout.n_vessels)))
        self.world, self.layout = world, layout
        self.time_limit = float(layout.spec.time_limit or cfg.time_limit)
        n_team = layout.n_blue + layout.n_red
        self._status = ["active"] * n_team
        self._team_collisions = np.zeros(n_team, dtype=np.int64)
        self._neutral_collisions = np.zeros(n_team, dtype=np.int64)
        self._energy = EnergyMeter([world.params[r] for r in layout.team_rows])
        self._rudder_cmd = np.zeros(n_team)
        self._speed_cmd = world.fleet.speed[:n_team].copy()
        self._neutral_rows = np.array(layout.neutrals, dtype=np.intp)
        self._observers: dict[int, _Observer] = {}
        rows = list(layout.side_rows(self.learning_team))
        if getattr(self.opponent, "needs_observations", False):
            rows += list(layout.side_rows(self.opponent_team))
        for r in sorted(rows):
            self._observers[r] = self._new_observer(world, layout, r)
        self._returns = dict.fromkeys(self.possible_agents, 0.0)
        self._outcome: str | None = None
        self._reason = ""
        self._prev_team_pos = world.fleet.position.copy()
        self.agents = list(self.possible_agents)
        reset = getattr(self.opponent, "reset", None)
        if callable(reset):
            reset(self.team_view(self.opponent_team, observations=False), rng)
        self._push_frames(first=True)
        obs = self._observations(self.learning_team)
        infos = {a: {"active": True, "status": "active", "scenario": layout.spec.name, "time_limit": self.time_limit}
                 for a in self.agents}
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        world, layout = self._require()
        if not self.agents:
            raise RuntimeError("ColregsTeamEnv: the episode has ended; call reset()")
        unknown = sorted(set(actions) - set(self.possible_agents))
        if unknown:
            raise ValueError(f"actions: unknown agent(s) {unknown}; agents: {self.possible_agents}")
        cfg = self.config
        learn_rows = layout.side_rows(self.learning_team)
        opp_rows = layout.side_rows(self.opponent_team)
        # Every learning action is checked before anything changes: a bad one leaves the env as it was.
        checked = {agent: _checked_action(a, agent) for agent, a in actions.items()}
        opp_actions = self.opponent.act(self.team_view(self.opponent_team), self._rng)
        if not isinstance(opp_actions, dict):
            raise ValueError(f"opponent: act(view, rng) must return a dict agent -> action, got "
                             f"{type(opp_actions).__name__}")
        opp_agents = set(self.side_agents[self.opponent_team])
        checked.update({agent: _checked_action(a, agent) for agent, a in opp_actions.items() if agent in opp_agents})
        before = list(self._status)
        for side, rows in ((self.learning_team, learn_rows), (self.opponent_team, opp_rows)):
            for agent, r in zip(self.side_agents[side], rows):
                self._command(r, checked.get(agent))
        fleet = world.fleet
        prev_speed = fleet.speed[:len(before)].copy()
        self._prev_team_pos = fleet.position.copy()
        world.step(self._rudder_cmd.copy(), self._speed_cmd.copy(), cfg.dt)
        step_energy = self._energy.update(fleet.speed[:len(before)].copy(), fleet.rudder[:len(before)].copy(),
                                          cfg.dt)
        events = apply_events(world, layout, self._status, self._team_collisions, self._neutral_collisions,
                              capture_radius=cfg.capture_radius, strike_radius=cfg.strike_radius,
                              arrival_radius=cfg.arrival_radius, collision_margin=cfg.world.collision_margin)
        self._outcome, self._reason = judge(events, not self._active_mask("blue").any(),
                                            not self._active_mask("red").any(),
                                            world.time >= self.time_limit - 1e-9)
        self._push_frames(first=False)
        obs = self._observations(self.learning_team)
        rewards, infos = self._rewards(world, layout, before, prev_speed, step_energy)
        done = self._outcome is not None
        truncated = done and self._reason == "time_limit"
        terms = {a: bool(done and not truncated) for a in self.agents}
        truncs = {a: bool(truncated) for a in self.agents}
        if done:
            metrics = self.episode_metrics()
            for a in self.agents:
                infos[a]["outcome"] = self.outcome(self.learning_team)
                infos[a]["reason"] = self._reason
                infos[a]["episode_metrics"] = metrics.to_dict()
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def close(self) -> None:
        pass

    def state(self) -> np.ndarray:
        """The global state (:attr:`state_space`), e.g. for a centralised critic (MAPPO, QMIX)."""
        world, layout = self._require()
        n = world.n
        if 5 * n + 1 != self.state_space.shape[0]:
            raise RuntimeError(f"state: this episode has {n} vessels, the state space was sized for "
                               f"{(self.state_space.shape[0] - 1) // 5}")
        n0, n1, e0, e1 = layout.spec.area
        centre = np.array([0.5 * (n0 + n1), 0.5 * (e0 + e1)])
        active = np.ones(n)
        active[: len(self._status)] = [s == "active" for s in self._status]
        out = np.concatenate(((world.fleet.position - centre) / POS_SCALE, world.velocity / VEL_SCALE,
                              active[:, None]), axis=1).ravel()
        return np.append(out, max(0.0, 1.0 - world.time / self.time_limit)).astype(np.float32)

    # ------------------------------------------------------------------ public helpers
    def team_view(self, side: str, observations: bool | None = None) -> TeamView:
        """The ground-truth :class:`~sb3_colregs.teams.view.TeamView` of ``side`` now.

        :param side: ``"blue"`` or ``"red"``.
        :param observations: attach the side's graph-window observations (default: when that side's ships are
            observed, i.e. the learning team, or an opponent with ``needs_observations``).
        """
        world, layout = self._require()
        side = self._side(side)
        rows = np.array(layout.side_rows(side))
        other = np.array(layout.side_rows("red" if side == "blue" else "blue"))
        fleet, vel = world.fleet, world.velocity
        obs = None
        if observations is None:
            observations = all(int(r) in self._observers for r in rows)
        if observations:
            obs = self._observations(side)
        esc = layout.escorted
        return TeamView(
            task=self.task, side=side, agents=self.side_agents[side], time=float(world.time), dt=self.config.dt,
            time_limit=self.time_limit, position=fleet.position[rows].copy(), velocity=vel[rows].copy(),
            heading=fleet.heading[rows].copy(), yaw_rate=fleet.yaw_rate[rows].copy(),
            water_speed=fleet.speed[rows].copy(), active=self._active_mask(side),
            params=tuple(world.params[r] for r in rows), max_speed=layout.max_speed[rows].copy(),
            opp_position=fleet.position[other].copy(), opp_velocity=vel[other].copy(),
            opp_active=self._active_mask("red" if side == "blue" else "blue"),
            neutral_position=fleet.position[self._neutral_rows].copy(),
            neutral_velocity=vel[self._neutral_rows].copy(),
            capture_radius=self.config.capture_radius, strike_radius=self.config.strike_radius,
            zone_centre=None if layout.zone_centre is None else layout.zone_centre.copy(),
            zone_radius=layout.zone_radius,
            escorted_position=None if esc is None else fleet.position[esc].copy(),
            escorted_velocity=None if esc is None else vel[esc].copy(),
            escorted_goal=None if layout.escorted_goal is None else layout.escorted_goal.copy(),
            escape_centre=None if layout.escape_centre is None else layout.escape_centre.copy(),
            escape_radius=layout.escape_radius, observations=obs, chart=world.chart,
        )

    def outcome(self, side: str | None = None) -> str | None:
        """The episode's outcome for ``side`` (default the learning team): win / loss / draw, None while running."""
        side = self._side(side or self.learning_team)
        if self._outcome is None or side == "blue" or self._outcome == "draw":
            return self._outcome
        return "loss" if self._outcome == "win" else "win"

    @property
    def reason(self) -> str:
        """Why the episode ended (``""`` while it runs), e.g. ``"zone_breached"``, ``"time_limit"``."""
        return self._reason

    @property
    def status(self) -> dict[str, str]:
        """Status (:data:`STATUSES`) of every team ship by agent name, both teams."""
        layout = self._require()[1]
        names = self.side_agents["blue"] + self.side_agents["red"]
        return {names[r]: self._status[r] for r in layout.team_rows}

    def episode_metrics(self) -> TeamEpisodeMetrics:
        """The metrics of the episode so far, from the learning team's point of view."""
        world, layout = self._require()
        rows = layout.side_rows(self.learning_team)
        traj = world.trajectory()
        scores = [score_episode(_sub_trajectory(traj, [r, *layout.neutrals]), self.config.world.colregs)
                  for r in rows]
        opp = layout.side_rows(self.opponent_team)
        return team_episode_metrics(
            task=self.task, learning_team=self.learning_team, outcome=self.outcome(self.learning_team),
            reason=self._reason, duration_s=float(world.time), agents=self.side_agents[self.learning_team],
            status=[self._status[r] for r in rows], opponent_status=[self._status[r] for r in opp],
            team_collisions=self._team_collisions[list(rows)].tolist(),
            neutral_collisions=self._neutral_collisions[list(rows)].tolist(),
            opponent_neutral_collisions=int(self._neutral_collisions[list(opp)].sum()),
            energy_mj=(self._energy.energy_j[list(rows)] / 1e6).tolist(), compliance=scores,
            returns=[self._returns[a] for a in self.side_agents[self.learning_team]],
        )

    # ------------------------------------------------------------------ internals: setup
    def _require(self) -> tuple[World, TeamLayout]:
        if self.world is None or self.layout is None:
            raise RuntimeError("ColregsTeamEnv: call reset() first")
        return self.world, self.layout

    def _side(self, side: str) -> str:
        if side in SIDES:
            return side
        roles = role_names(self.task)
        for s, role in roles.items():
            if side in (role, role + "s"):
                return s
        raise ValueError(f"learning_team: must be 'blue', 'red' or a role of {self.task} "
                         f"({', '.join(r + 's' for r in roles.values())}), got {side!r}")

    def _check_layout(self, layout: Any, params: TaskParams, sizes: bool = True) -> None:
        if not isinstance(layout, TeamLayout):
            raise ValueError(f"layout: must be a TeamLayout, got {type(layout).__name__}")
        if layout.task != self.task:
            raise ValueError(f"layout: is a {layout.task!r} layout, the env's task is {self.task!r}")
        if sizes and (layout.n_blue, layout.n_red) != (params.n_blue, params.n_red):
            raise ValueError(f"layout: has {layout.n_blue} v {layout.n_red} ships, the env {params.n_blue} v "
                             f"{params.n_red} (the agent set is fixed)")

    def _new_observer(self, world: World, layout: TeamLayout, r: int) -> _Observer:
        cfg = self.config
        nav = NavigationStack(cfg.navigation())
        try:
            guidance = nav.reset(world, self._rng, ship=r, goal=layout.stations[r],
                                 cruise_speed=float(layout.max_speed[r]))
        except UnreachableGoalError as exc:
            raise ValueError(f"layout {layout.spec.name!r}: no route from team ship {r} to its station: {exc}") \
                from exc
        builder = ObservationBuilder(cfg.window, cfg.max_vessels, cfg.n_lookahead, cfg.n_sectors, cfg.land_range,
                                     cfg.sensor_range)
        lengths = world.lengths
        nr = self._neutral_rows
        tracker = RoleTracker(len(nr), cfg.world.colregs, own_length=float(lengths[r]), ts_length=lengths[nr])
        p = world.params[r]
        span = float(layout.max_speed[r]) - p.U_min
        frac = float(np.clip(2.0 * (float(world.fleet.speed[r]) - p.U_min) / span - 1.0, -1, 1)) if span > 0 else -1.0
        obs = _Observer(r, nav, builder, tracker, RoleReference(len(nr)), frac)
        obs.guidance = guidance
        obs.roles = self._roles(world, obs)
        obs.reference.update(obs.roles, float(world.fleet.cog[r]), float(world.fleet.speed[r]))
        return obs

    # ------------------------------------------------------------------ internals: stepping
    def _active_mask(self, side: str) -> np.ndarray:
        layout = self._require()[1]
        return np.array([self._status[r] == "active" for r in layout.side_rows(side)])

    def _command(self, r: int, a: np.ndarray | None) -> None:
        """Rudder and speed commands of team ship ``r`` from a checked action (None: rudder 0, last speed)."""
        world, layout = self._require()
        p = world.params[r]
        if self._status[r] != "active":
            self._rudder_cmd[r], self._speed_cmd[r] = 0.0, p.U_min
            return
        if a is None:
            self._rudder_cmd[r] = 0.0
            return
        self._rudder_cmd[r] = float(a[0]) * p.delta_max
        self._speed_cmd[r] = p.U_min + 0.5 * (float(a[1]) + 1.0) * (float(layout.max_speed[r]) - p.U_min)
        if r in self._observers:
            self._observers[r].speed_cmd_frac = float(a[1])

    def _objective_distance(self, pos: np.ndarray, r: int, active: dict[str, np.ndarray]) -> float:
        """The task distance of team ship ``r`` whose decrease the efficiency term pays (class docstring)."""
        layout = self._require()[1]
        if r < layout.n_blue:
            red = np.array(layout.red)[active["red"]]
            return float(np.min(np.hypot(*(pos[red] - pos[r]).T))) if len(red) else 0.0
        if self.task == "area_defense":
            return max(0.0, float(np.hypot(*(pos[r] - layout.zone_centre))) - float(layout.zone_radius))
        if self.task == "escort":
            return float(np.hypot(*(pos[r] - pos[layout.escorted])))
        return max(0.0, float(layout.escape_radius) - float(np.hypot(*(pos[r] - layout.escape_centre))))

    def _rewards(self, world: World, layout: TeamLayout, before: list[str], prev_speed: np.ndarray,
                 step_energy: np.ndarray) -> tuple[dict, dict]:
        cfg, rc = self.config, self.config.reward
        fleet = world.fleet
        own = self.learning_team
        rows = layout.side_rows(own)
        opp = layout.side_rows(self.opponent_team)
        removed = sum(before[r] == "active" and self._status[r] in LOST_STATUSES for r in opp)
        lost = sum(before[r] == "active" and self._status[r] in LOST_STATUSES for r in rows)
        shared = cfg.c_capture * (removed - lost)
        result = self.outcome(own)
        if result == "win":
            shared += cfg.r_win
        elif result == "loss":
            shared -= cfg.r_loss
        active_now = {s: self._active_mask(s) for s in SIDES}
        nr = self._neutral_rows
        r_colregs = cfg.world.colregs.r_colregs
        rewards, infos = {}, {}
        for agent, r in zip(self.side_agents[own], rows):
            safety = compliance = efficiency = 0.0
            if before[r] == "active":
                ob = self._observers[r]
                p = world.params[r]
                rel = world.relative(r)
                keep = np.isin(rel.rows, nr)
                dcpa, ranges = rel.dcpa[keep], rel.ranges[keep]
                at_risk = (rel.tcpa[keep] > 0) & (ranges < r_colregs)
                collided = self._status[r] in ("collided", "grounded", "out_of_area")
                safety = safety_term(rc, collided, dcpa, at_risk)
                course_change, speed_change = ob.reference.changes(float(fleet.cog[r]), float(fleet.speed[r]))
                compliance = compliance_term(rc, ob.roles, course_change, speed_change, dcpa, ranges)
                progress = (self._objective_distance(self._prev_team_pos, r, active_now)
                            - self._objective_distance(fleet.position, r, active_now))
                accel = abs(float(fleet.speed[r]) - float(prev_speed[r])) / cfg.dt
                cruise = float(self._energy.power(np.array([float(layout.max_speed[r])]), np.zeros(1))[0]) * cfg.dt
                efficiency = efficiency_term(rc, progress, 0.0, float(fleet.rudder[r]) / p.delta_max,
                                             min(accel / p.accel_max, 1.0), False,
                                             float(step_energy[r]) / max(cruise, 1e-9))
            reward = total_reward(rc, safety, compliance, efficiency) + shared
            self._returns[agent] += reward
            rewards[agent] = float(reward)
            infos[agent] = {"active": self._status[r] == "active", "status": self._status[r],
                            "reward_terms": {"safety": safety, "compliance": compliance, "efficiency": efficiency,
                                             "objective": shared}}
        return rewards, infos

    # ------------------------------------------------------------------ internals: observations
    def _roles(self, world: World, ob: _Observer) -> np.ndarray:
        nr = self._neutral_rows
        if not len(nr):
            return np.zeros(0, dtype=np.int8)
        vel = world.velocity
        cog = np.arctan2(vel[:, 1], vel[:, 0])
        sog = np.hypot(vel[:, 0], vel[:, 1])
        r = ob.row
        return ob.tracker.update(world.fleet.position[r], float(cog[r]), float(sog[r]), world.fleet.position[nr],
                                 cog[nr], sog[nr])

    def _push_frames(self, first: bool) -> None:
        world = self.world
        for r, ob in self._observers.items():
            if not first:
                ob.guidance = ob.nav.update(world)
                ob.roles = self._roles(world, ob)
                ob.reference.update(ob.roles, float(world.fleet.cog[r]), float(world.fleet.speed[r]))
            frame = self._frame(ob)
            ob.last = ob.builder.reset(frame) if first else ob.builder.push(frame)

    def _observations(self, side: str) -> dict[str, dict[str, np.ndarray]]:
        layout = self._require()[1]
        out = {}
        for agent, r in zip(self.side_agents[side], layout.side_rows(side)):
            ob = self._observers.get(r)
            if ob is None:
                raise RuntimeError(f"no observations of the {side} side: its policy has no needs_observations")
            out[agent] = {k: v.copy() for k, v in ob.last.items()}
        return out

    def _frame(self, ob: _Observer) -> dict[str, np.ndarray]:
        world, layout = self._require()
        cfg = self.config
        r = ob.row
        fleet = world.fleet
        n = world.n
        order = np.array([r] + [k for k in range(n) if k != r], dtype=np.intp)
        pos = fleet.position[order]
        heading = fleet.heading[order]
        roles = np.zeros(n - 1, dtype=np.int8)
        nr = self._neutral_rows
        if len(nr):
            where = {int(row): i for i, row in enumerate(order[1:])}
            roles[[where[int(x)] for x in nr]] = ob.roles
        p = world.params[r]
        g = ob.guidance
        own = pos[0]
        hdg = float(heading[0])
        land = (world.chart.sector_ranges(own, hdg, cfg.n_sectors, cfg.land_range)
                if world.chart.islands else np.full(cfg.n_sectors, cfg.land_range))
        current = world.current.velocity(own[None])[0] if not world.current.is_zero else np.zeros(2)
        b = ob.builder
        ego = b.ego_vector(
            own_position=own, own_heading=hdg, sog=float(fleet.sog[r]),
            yaw_rate_frac=float(fleet.yaw_rate[r]) / p.r_max,
            rudder_frac=float(fleet.rudder[r]) / p.delta_max, speed_cmd_frac=ob.speed_cmd_frac,
            cte=g.cross_track_error, heading_error=g.heading_error, waypoints=g.waypoints[: cfg.n_lookahead],
            goal=layout.stations[r], land_ranges=land, current=current,
            time_left_frac=max(0.0, 1.0 - world.time / self.time_limit),
        )
        frame = b.frame(pos, heading, world.velocity[order], fleet.sog[order], world.lengths[order], roles, ego)
        kind = self._kinds(order, b.visible(pos), r)
        task = self._task_features(r, own, hdg)
        if cfg.observation == "keys":
            frame["kind"], frame["task"] = kind, task
        else:
            frame["nodes"] = np.concatenate((frame["nodes"], kind), axis=-1)
            frame["ego"] = np.concatenate((frame["ego"], task))
        return frame

    def _kinds(self, order: np.ndarray, seen: np.ndarray, r: int) -> np.ndarray:
        layout = self._require()[1]
        out = np.zeros((self.config.max_vessels, len(KINDS)), np.float32)
        out[0, 0] = 1.0
        blue_self = r < layout.n_blue
        n_team = layout.n_blue + layout.n_red
        for k, idx in enumerate(seen, start=1):
            row = int(order[idx])
            if row < n_team:
                same = (row < layout.n_blue) == blue_self
                out[k, 1 if same else 2] = 1.0
                out[k, 5] = float(self._status[row] != "active")
            elif layout.escorted is not None and row == layout.escorted:
                out[k, 4] = 1.0
            else:
                out[k, 3] = 1.0
        out[0, 5] = float(self._status[r] != "active")
        return out

    def _task_features(self, r: int, own: np.ndarray, heading: float) -> np.ndarray:
        world, layout = self._require()
        c, s = math.cos(heading), math.sin(heading)

        def body(v: np.ndarray, scale: float) -> tuple[float, float]:
            return (float(v[0]) * c + float(v[1]) * s) / scale, (float(v[1]) * c - float(v[0]) * s) / scale

        f = np.zeros(len(TASK_FEATURES))
        if layout.zone_centre is not None:
            d = layout.zone_centre - own
            f[0], f[1] = body(d, POS_SCALE)
            f[2] = float(layout.zone_radius) / POS_SCALE
            f[3] = (float(np.hypot(*d)) - float(layout.zone_radius)) / POS_SCALE
        if layout.escorted is not None:
            e = layout.escorted
            f[4], f[5] = body(world.fleet.position[e] - own, POS_SCALE)
            f[6], f[7] = body(world.velocity[e], VEL_SCALE)
            f[8], f[9] = body(layout.escorted_goal - own, POS_SCALE)
        if layout.escape_centre is not None:
            f[10], f[11] = body(layout.escape_centre - own, POS_SCALE)
            f[12] = float(layout.escape_radius) / POS_SCALE
        side = "blue" if r < layout.n_blue else "red"
        other = "red" if side == "blue" else "blue"
        f[13] = float(side == "blue")
        f[14] = float(self._status[r] == "active")
        f[15] = float(self._active_mask(side).mean())
        f[16] = float(self._active_mask(other).mean())
        f[17] = max(0.0, 1.0 - world.time / self.time_limit)
        return f.astype(np.float32)


def _sub_trajectory(traj: Trajectory, rows: list[int]) -> Trajectory:
    """The trajectory of ``rows`` only (row 0 of the result = ``rows[0]``: the ship that is scored)."""
    idx = np.array(rows, dtype=np.intp)
    names = [traj.names[i] for i in idx] if traj.names else []
    return Trajectory(time=traj.time, position=traj.position[:, idx], heading=traj.heading[:, idx],
                      course=traj.course[:, idx], speed=traj.speed[:, idx], length=traj.length[idx], names=names)


def _checked_action(action: Any, agent: str) -> np.ndarray:
    """The action as float64 clipped to [-1, 1]; a wrong shape or a non-finite value raises ``ValueError``."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"actions[{agent!r}]: must be 2 real numbers, got {action!r}") from exc
    if a.shape != (2,):
        raise ValueError(f"actions[{agent!r}]: must have shape (2,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"actions[{agent!r}]: must be finite, got {a.tolist()}")
    return np.clip(a, -1.0, 1.0)


def _probe_view(task: str, side: str) -> TeamView:
    """An empty view of ``side`` in ``task`` (to check that a heuristic plays it)."""
    z2, z1 = np.zeros((0, 2)), np.zeros(0)
    return TeamView(task=task, side=side, agents=(), time=0.0, dt=1.0, time_limit=1.0, position=z2, velocity=z2,
                    heading=z1, yaw_rate=z1, water_speed=z1, active=z1.astype(bool), params=(), max_speed=z1,
                    opp_position=z2, opp_velocity=z2, opp_active=z1.astype(bool), neutral_position=z2,
                    neutral_velocity=z2, capture_radius=1.0, strike_radius=1.0)


def split_observation(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The parts of one team observation in either layout: ``nodes`` (..., 10), ``mask``, ``rules``, ``ego`` (the
    single-ship widths), ``kind`` (..., N_max, 6) and ``task`` (..., 18) (views of a packed observation).

    :param obs: an agent's observation (``"packed"`` or ``"keys"``), batched or not.
    """
    if "kind" in obs:
        return dict(obs)
    out = dict(obs)
    out["nodes"], out["kind"] = obs["nodes"][..., :N_NODE_FEATURES], obs["nodes"][..., N_NODE_FEATURES:]
    n_task = len(TASK_FEATURES)
    out["ego"], out["task"] = obs["ego"][..., :-n_task], obs["ego"][..., -n_task:]
    return out
