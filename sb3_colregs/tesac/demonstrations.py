"""Seeding the replay buffer with demonstration episodes (an optional exploration aid).

Why: the own-ship USV turns at up to 15°/s and its rudder saturates that rate from about 6°; with SAC's
uniform random warm-up actions (``learning_starts``) and a 10 s yaw time constant, the ship only ever spins in
place, and on 2 CPU cores the critic takes hours to discover that holding a small rudder makes progress. A few
episodes of a demonstrator in the replay buffer show it at once: by default the D* Lite route follower
(:class:`RouteFollower`: line-of-sight guidance on the coordinator's route and the baselines' damped heading
controller), or any :class:`Demonstrator` (the recipe's ``--demo-controller colregs`` is the rule-based COLREGs
expert), with Gaussian action noise. This is not in the paper, which does not say how exploration was
bootstrapped; it is off by default (``python -m sb3_colregs.train --demo-episodes N``), and the transitions are
ordinary replay transitions (they keep their true rewards and are replayed and prioritised like any other).
:func:`pretrain_actor` (``--bc-steps N``) additionally clones the demonstrated actions into the actor before SAC
starts.

Several envs (a replay buffer with ``n_envs`` columns). The buffer stores one transition of every env per slot, so
the demonstrations are laid out as ``n_envs`` columns of equal length, as if ``n_envs`` envs had run them side by
side: episode ``i`` (reset seed ``seed + i``) goes to column ``i % n_envs``; a column's noise comes from its own
generator, ``numpy.random.default_rng(seed + column)``, drawn in step order. A column whose episodes end before
the longest column's goes on with its next episodes (``seed + i`` for ``i >= n_episodes``, same column rule) and
the last of them is cut where the longest column ends, stored as a time-limit truncation (done, not terminal:
its value is bootstrapped). For one env this is exactly the sequential rollout of ``n_episodes`` episodes.

Where the demonstrator runs. A demonstrator reads the env object (the world, the route, the navigation stack),
not just the observation, so with a ``SubprocVecEnv`` it has to run in the worker process that holds the env:
:class:`DemonstrationCollector` wraps the env there and rolls out a whole column per
``VecEnv.env_method("demonstration_rollout", plans)`` call, all workers in parallel, and sends back the reset
window and the newest frame of each step (a k-th of the full windows, which the main process rebuilds: the
window slides by one frame per step). The collector envs are separate from the training envs, so the training
envs' episodes, random streams and monitor files are untouched, and the rollout depends only on the seeds:
``DummyVecEnv`` and ``SubprocVecEnv`` give the same buffer bit for bit. (Why not ``env_method`` on the training
envs: the demonstrations would become their episodes, in their monitor files and resume records; why not a
local env per column in the main process: it would run the demonstrations one column after another.)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.tesac.buffers import FrameReplayBuffer
from sb3_colregs.tesac.tesac import DEMO_ACTION_BOUND


class Demonstrator(Protocol):
    """What drives a demonstration episode (the evaluation harness's ``Controller`` interface fits)."""

    def reset(self, env: Any) -> None:
        """Called after each ``env.reset``.

        :param env: the env (possibly wrapped; ``env.unwrapped`` is the ColregsNav env).
        """

    def act(self, env: Any, obs: Any) -> np.ndarray:
        """The action of the current step.

        :param env: the env.
        :param obs: the last observation.
        :return: (2,) action in [-1, 1].
        """


def guidance_action(env: ColregsNavEnv, lookahead: float = 200.0, speed: float = 0.0) -> np.ndarray:
    """Route-following action: line-of-sight heading on the coordinator's route, steered by the damped
    heading → turn-rate → rudder cascade of the classical baselines.

    Heading command ``ψ_d = route course − atan(cte / lookahead)`` (cte + = starboard of the route, so steer to
    port), rudder from :class:`~sb3_colregs.navigation.steering.HeadingController`. The cascade feeds back the yaw
    rate; a proportional law on the heading error alone would limit-cycle on this plant (T ≈ 10 s of yaw lag,
    turn-rate cap from ~6° of rudder): the first version of this controller did, weaving ±15°/s at full rudder
    with a ~14 s period, and the policy cloned from it weaved too.

    :param env: a reset :class:`ColregsNavEnv` (uses ``env.guidance`` and the own ship's state).
    :param lookahead: LOS look-ahead distance in m (> 0).
    :param speed: speed action in [−1, 1] (0 = mid-range speed).
    :return: the action in [−1, 1]².
    """
    if not lookahead > 0:
        raise ValueError(f"lookahead must be > 0 (m), got {lookahead!r}")
    g = env.guidance
    fleet = env.world.fleet
    heading = float(fleet.heading[0])
    heading_cmd = heading + g.heading_error - math.atan2(g.cross_track_error, lookahead)
    params = env.own_params
    ctrl = HeadingController(params)
    rudder = float(ctrl.rudder(heading_cmd, heading, float(fleet.yaw_rate[0]), float(fleet.speed[0])))
    return np.array([np.clip(rudder / params.delta_max, -1.0, 1.0), speed], dtype=np.float32)


class RouteFollower:
    """The default demonstrator: :func:`guidance_action` (line of sight on the coordinator's route) every step.

    :param lookahead: LOS look-ahead distance in m (> 0).
    :param speed: speed action in [−1, 1].
    """

    name = "route"

    def __init__(self, lookahead: float = 200.0, speed: float = 0.0) -> None:
        self.lookahead = lookahead
        self.speed = speed

    def reset(self, env: Any) -> None:
        """Stateless: nothing to prepare.

        :param env: the env.
        """

    def act(self, env: Any, obs: Any) -> np.ndarray:
        """:func:`guidance_action` of the unwrapped env.

        :param env: the env.
        :param obs: unused (the route follower reads the env's guidance).
        :return: the action.
        """
        return guidance_action(env.unwrapped, self.lookahead, self.speed)


@dataclass(frozen=True)
class ColumnPlan:
    """What one column of the demonstrations rolls out (module docstring).

    :param first_seed: reset seed of the column's first episode; episode ``j`` uses ``first_seed + j * stride``.
    :param stride: seed step between the column's episodes (the number of columns).
    :param n_episodes: complete episodes to run, or None to run until ``max_steps``.
    :param max_steps: stop after this many steps, cutting the episode in progress (None: no limit).
    :param noise_state: ``bit_generator.state`` of the column's noise generator at the start.
    :param rudder_noise: σ of the Gaussian noise added to the rudder action.
    :param speed_noise: σ of the Gaussian noise added to the speed action.
    :param expert_prob: with a learner (:func:`rollout_column`), the probability that a step executes the
        demonstrator's action rather than the learner's (DAgger's β); 1 without a learner.
    """

    first_seed: int
    stride: int
    n_episodes: int | None
    max_steps: int | None
    noise_state: dict[str, Any]
    rudder_noise: float = 0.1
    speed_noise: float = 0.2
    expert_prob: float = 1.0

    def check(self, with_learner: bool) -> None:
        """Refuse a plan that cannot be rolled out (shared by the single-ship and the team rollouts).

        :param with_learner: a learner drives the steps the demonstrator does not.
        :raises ValueError: naming the field.
        """
        if self.n_episodes is None and self.max_steps is None:
            raise ValueError("ColumnPlan needs n_episodes or max_steps (or both)")
        if not 0.0 <= self.expert_prob <= 1.0:
            raise ValueError(f"ColumnPlan.expert_prob must be in [0, 1], got {self.expert_prob!r}")
        if not with_learner and self.expert_prob != 1.0:
            raise ValueError("ColumnPlan.expert_prob < 1 needs a learner to drive the other steps")


@dataclass
class EpisodeRecord:
    """One demonstration episode (or the cut start of one), compactly: the reset window and each step's newest
    frame, so that a ``SubprocVecEnv`` worker sends a k-th of the full windows.

    :param seed: its reset seed.
    :param reset_obs: the reset observation window, per key (k, ...).
    :param frames: the newest frame of each step's next observation, per key (T, ...).
    :param actions: the actions stepped, after noise and clipping (T, 2).
    :param labels: the demonstrator's own actions at each step, before noise, clipped to the action box (T, 2):
        the executed action's label for cloning, whichever policy drove the step (DAgger).
    :param learner_actions: with a learner, its action (before noise) at the steps it drove, NaN at the others
        (T, 2); None without a learner.
    :param rewards: (T,).
    :param terminated: (T,).
    :param truncated: (T,) the env's truncations; a cut step is marked here too (``cut``).
    :param infos: the step infos (with ``TimeLimit.truncated`` set for SB3's buffers).
    :param cut: the episode was cut by ``max_steps`` before it ended.
    """

    seed: int
    reset_obs: dict[str, np.ndarray]
    frames: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    infos: list[dict[str, Any]]
    cut: bool = False
    labels: np.ndarray | None = None
    learner_actions: np.ndarray | None = None

    @property
    def success(self) -> bool:
        """Whether the episode ended with ``info["is_success"]``."""
        return bool(self.infos and not self.cut and self.infos[-1].get("is_success", False))

    def transitions(self) -> Iterator[tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray, float, bool,
                                            dict[str, Any]]]:
        """Rebuild the full transitions: ``(obs, next_obs, action, reward, done, info)`` per step."""
        obs = self.reset_obs
        for t in range(len(self.actions)):
            # The env's window drops its oldest frame and appends the new one each step (the buffer checks it).
            nxt = {k: np.concatenate([w[1:], self.frames[k][t][None]]) for k, w in obs.items()}
            yield obs, nxt, self.actions[t], float(self.rewards[t]), bool(self.terminated[t] or self.truncated[t]), \
                self.infos[t]
            obs = nxt


@dataclass
class ColumnRollout:
    """What :func:`rollout_column` returns.

    :param episodes: the episodes in order (the last one possibly cut).
    :param noise_state: the noise generator's state at the end (a later plan continues from it).
    """

    episodes: list[EpisodeRecord] = field(default_factory=list)
    noise_state: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        """Steps over all its episodes."""
        return sum(len(e.actions) for e in self.episodes)


def rollout_column(env: gym.Env, demonstrator: Demonstrator, plan: ColumnPlan,
                   learner: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None) -> ColumnRollout:
    """Roll out one column of demonstrations in ``env`` (module docstring).

    :param env: a ColregsNav env (possibly wrapped; it must not reset itself, i.e. no auto-reset wrapper).
    :param demonstrator: drives the episodes (``reset(env)`` after each reset, ``act(env, obs)`` each step).
    :param plan: the seeds, the number of episodes or steps, the noise.
    :param learner: None, or a policy (observation → action in [-1, 1]²) that drives each step with probability
        ``1 − plan.expert_prob`` while the demonstrator still labels every step (DAgger, :mod:`.dagger`). Its
        draw comes from the column's noise generator, before the step's noise.
    :return: the episodes and the final noise state.
    """
    plan.check(learner is not None)
    rng = np.random.default_rng()
    rng.bit_generator.state = plan.noise_state
    sigma = [plan.rudder_noise, plan.speed_noise]
    out = ColumnRollout()
    steps, j = 0, 0
    while (plan.n_episodes is None or j < plan.n_episodes) and (plan.max_steps is None or steps < plan.max_steps):
        seed = plan.first_seed + j * plan.stride
        obs, _ = env.reset(seed=seed)
        demonstrator.reset(env)
        keys = list(obs)
        frames: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        actions, labels, proposals, rewards, terms, truncs, infos = [], [], [], [], [], [], []
        done = cut = False
        reset_obs = {k: np.array(v, copy=True) for k, v in obs.items()}
        while not done:
            label = np.asarray(demonstrator.act(env, obs), dtype=np.float64)
            labels.append(np.clip(label, -1.0, 1.0).astype(np.float32))
            action = label
            if learner is not None:
                if rng.random() >= plan.expert_prob:
                    action = np.asarray(learner(obs), dtype=np.float64).reshape(label.shape)
                    proposals.append(action.astype(np.float32))
                else:
                    proposals.append(np.full(label.shape, np.nan, dtype=np.float32))
            action = np.clip(action + rng.normal(0.0, sigma), -1.0, 1.0).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            steps += 1
            cut = not (terminated or truncated) and plan.max_steps is not None and steps >= plan.max_steps
            truncated = bool(truncated or cut)
            done = bool(terminated) or truncated
            for k in keys:
                frames[k].append(np.array(obs[k][-1], copy=True))
            actions.append(action)
            rewards.append(float(reward))
            terms.append(bool(terminated))
            truncs.append(truncated)
            infos.append(dict(info, **{"TimeLimit.truncated": truncated and not terminated}))
        out.episodes.append(EpisodeRecord(
            seed=seed, reset_obs=reset_obs, frames={k: np.stack(v) for k, v in frames.items()},
            actions=np.stack(actions), rewards=np.asarray(rewards, dtype=np.float64),
            terminated=np.asarray(terms), truncated=np.asarray(truncs), infos=infos, cut=cut,
            labels=np.stack(labels), learner_actions=np.stack(proposals) if learner is not None else None))
        j += 1
    out.noise_state = rng.bit_generator.state
    return out


class DemonstrationCollector(gym.Wrapper):
    """An env that rolls out demonstration columns where it lives (a ``SubprocVecEnv`` worker or this process).

    Built inside the worker by the VecEnv's env function, with a factory for its demonstrator, so that the
    demonstrator (which may hold a navigation stack and an MPC) never crosses a process boundary.

    :param env: the ColregsNav env (unwrapped or with wrappers that do not reset it by themselves).
    :param demonstrator_factory: builds the demonstrator (picklable when the VecEnv is a ``SubprocVecEnv``).
    :param column: this env's column of the replay buffer (its index in the VecEnv).
    """

    def __init__(self, env: gym.Env, demonstrator_factory: Callable[[], Demonstrator], column: int = 0) -> None:
        super().__init__(env)
        self.demonstrator = demonstrator_factory()
        self.column = int(column)

    def demonstration_rollout(self, plans: Sequence[ColumnPlan]) -> ColumnRollout:
        """Roll out ``plans[column]`` (every worker gets all plans from ``env_method`` and runs its own).

        :param plans: one plan per column.
        :return: the column's rollout.
        """
        return rollout_column(self.env, self.demonstrator, plans[self.column])


def column_noise_state(seed: int, column: int) -> dict[str, Any]:
    """The initial noise-generator state of a column: ``numpy.random.default_rng(seed + column)``.

    :param seed: the demonstrations' seed.
    :param column: the column.
    :return: the ``bit_generator.state``.
    """
    return np.random.default_rng(seed + column).bit_generator.state


def collect_demonstrations(
    env: Any, n_episodes: int, seed: int, rudder_noise: float = 0.1, speed_noise: float = 0.2,
    demonstrator: Demonstrator | None = None, *, learner: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None,
    expert_prob: float = 1.0, n_columns: int = 1,
) -> list[ColumnRollout]:
    """The demonstration columns of ``n_episodes`` episodes, all of the same length (module docstring).

    :param env: a VecEnv of :class:`DemonstrationCollector` envs (one column each), or one ColregsNav env (its
        ``n_columns`` columns rolled out here, one after the other, with ``demonstrator``).
    :param n_episodes: complete episodes (>= 1), episode ``i`` reset with ``seed + i``.
    :param seed: seed of the first episode and of the noise generators.
    :param rudder_noise: σ of the Gaussian rudder noise.
    :param speed_noise: σ of the Gaussian speed noise.
    :param demonstrator: for a single env (default :class:`RouteFollower`); a VecEnv's collectors have theirs.
    :param learner: a policy that drives a ``1 − expert_prob`` share of the steps (single env only: it lives in
        this process), see :func:`rollout_column`.
    :param expert_prob: DAgger's β (:class:`ColumnPlan`).
    :param n_columns: columns to lay out with a single env (the replay buffer's ``n_envs``).
    :return: one :class:`ColumnRollout` per column.
    """
    from stable_baselines3.common.vec_env import VecEnv

    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    if isinstance(env, VecEnv):
        if demonstrator is not None or learner is not None:
            raise ValueError("a VecEnv's DemonstrationCollector envs bring their own demonstrator and take no "
                             "learner; pass neither")
        n = env.num_envs

        def run(plans: list[ColumnPlan]) -> list[ColumnRollout]:
            return list(env.env_method("demonstration_rollout", plans))
    else:
        if n_columns < 1:
            raise ValueError(f"n_columns must be >= 1, got {n_columns}")
        n = n_columns
        local = demonstrator if demonstrator is not None else RouteFollower()

        def run(plans: list[ColumnPlan]) -> list[ColumnRollout]:
            return [rollout_column(env, local, plan, learner) for plan in plans]

    counts = [len(range(c, n_episodes, n)) for c in range(n)]
    plans = [ColumnPlan(seed + c, n, counts[c], None, column_noise_state(seed, c), rudder_noise, speed_noise,
                        expert_prob) for c in range(n)]
    columns = run(plans)
    rows = max(col.n_steps for col in columns)
    if any(col.n_steps < rows for col in columns):
        # Fill the shorter columns with their next episodes, cut at the longest column's end.
        fill = [ColumnPlan(seed + c + n * counts[c], n, None, rows - col.n_steps, col.noise_state, rudder_noise,
                           speed_noise, expert_prob) for c, col in enumerate(columns)]
        for col, extra in zip(columns, run(fill)):
            col.episodes.extend(extra.episodes)
            col.noise_state = extra.noise_state
    return columns


def seed_replay_buffer(
    model: Any, env: Any, n_episodes: int, seed: int, rudder_noise: float = 0.1,
    speed_noise: float = 0.2, demonstrator: Demonstrator | None = None, clean_labels: bool = False,
) -> dict[str, float]:
    """Add ``n_episodes`` noisy demonstration episodes to ``model.replay_buffer`` (module docstring), and a copy
    of them to ``model.demo_buffer`` (for TESAC's ``bc_alpha``).

    :param model: an SB3 off-policy model whose buffer takes windowed Dict observations.
    :param env: separate from the training envs: one ColregsNav env for a buffer with ``n_envs == 1``, or a VecEnv
        of :class:`DemonstrationCollector` envs, one per buffer column.
    :param n_episodes: complete episodes to add (>= 1); episode ``i`` is reset with ``seed + i``.
    :param seed: reset seed of the first episode and base seed of the noise generators.
    :param rudder_noise: σ of the Gaussian noise added to the rudder action.
    :param speed_noise: σ of the Gaussian noise added to the speed action.
    :param demonstrator: the demonstrator for a single env (default :class:`RouteFollower`).
    :param clean_labels: the copy in ``model.demo_buffer`` stores the demonstrator's actions before the noise
        (:attr:`EpisodeRecord.labels`) instead of the executed ones; the replay buffer always stores what was
        executed. Cloning then fits the demonstrator, not its exploration noise (``--bc-labels clean``).
    :return: ``{"episodes", "transitions", "success_rate", "extra_transitions"}``: ``transitions`` over all
        columns, ``extra_transitions`` of them from the episodes that fill the shorter columns, ``success_rate``
        over the ``n_episodes`` episodes.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    buffer = model.replay_buffer
    n = getattr(env, "num_envs", 1)
    if buffer is None or getattr(buffer, "n_envs", 1) != n:
        raise ValueError(f"seed_replay_buffer needs a model with a replay buffer of {n} env column(s), one per "
                         f"demonstration env, got {getattr(buffer, 'n_envs', None)}")
    columns = collect_demonstrations(env, n_episodes, seed, rudder_noise, speed_noise, demonstrator)
    rows = columns[0].n_steps
    store_demonstrations(model, columns, seed, clean_labels)
    own = [e for col in columns for e in col.episodes if e.seed < seed + n_episodes]
    own_steps = sum(len(e.actions) for e in own)
    return {"episodes": n_episodes, "transitions": rows * n, "success_rate": sum(e.success for e in own) / n_episodes,
            "extra_transitions": rows * n - own_steps}


def store_demonstrations(model: Any, columns: Sequence[ColumnRollout], seed: int, clean_labels: bool = False) -> Any:
    """Add equal-length demonstration columns to ``model.replay_buffer`` and to a new ``model.demo_buffer`` (a
    :class:`FrameReplayBuffer` holding exactly them, for TESAC's ``bc_alpha``), as :func:`seed_replay_buffer` does
    with the columns it collects (team demonstrations, :mod:`sb3_colregs.teams_training.demonstrations`, bring
    their own columns).

    :param model: an SB3 off-policy model whose replay buffer has ``len(columns)`` env columns.
    :param columns: from :func:`collect_demonstrations` (or any equal-length columns of :class:`EpisodeRecord`).
    :param seed: seed of the demo buffer's sampling.
    :param clean_labels: the demo buffer stores the labels (:attr:`EpisodeRecord.labels`) instead of the executed
        actions; the replay buffer always stores what was executed.
    :return: the demo buffer (also set as ``model.demo_buffer``).
    """
    buffer = model.replay_buffer
    n = len(columns)
    if buffer is None or getattr(buffer, "n_envs", 1) != n:
        raise ValueError(f"store_demonstrations needs a model with a replay buffer of {n} env column(s), one per "
                         f"demonstration column, got {getattr(buffer, 'n_envs', None)}")
    rows = columns[0].n_steps
    # A separate copy for an actor regulariser (TESAC's ``bc_alpha``): the main buffer overwrites it in time.
    demo = FrameReplayBuffer(rows * n, buffer.observation_space, buffer.action_space, device=buffer.device,
                             n_envs=n, seed=seed)
    if clean_labels:
        add_columns(model, columns, [buffer], labelled_buffers=[demo])
    else:
        add_columns(model, columns, [buffer, demo])
    model.demo_buffer = demo
    return demo


def add_columns(model: Any, columns: Sequence[ColumnRollout], buffers: Sequence[Any],
                labelled_buffers: Sequence[Any] = ()) -> int:
    """Add equal-length columns of episodes to buffers of ``len(columns)`` env columns, one row per step, in one
    pass over the rebuilt windows.

    :param model: the model (its policy scales the actions into the buffer's range).
    :param columns: from :func:`collect_demonstrations`.
    :param buffers: receive every row with the executed actions.
    :param labelled_buffers: receive every row with the demonstrator's labels as the actions
        (:attr:`EpisodeRecord.labels`).
    :return: the rows added.
    """
    rows = columns[0].n_steps
    if any(col.n_steps != rows for col in columns):
        raise ValueError(f"columns must have equal lengths, got {[col.n_steps for col in columns]}")
    if labelled_buffers and any(e.labels is None for col in columns for e in col.episodes):
        raise ValueError("labelled buffers need episodes recorded with labels")
    streams = [(t for episode in col.episodes for t in episode.transitions()) for col in columns]
    labels = [iter(np.concatenate([e.labels for e in col.episodes])) for col in columns] if labelled_buffers else []
    for _ in range(rows):
        steps = [next(s) for s in streams]
        obs = {k: np.stack([step[0][k] for step in steps]) for k in steps[0][0]}
        next_obs = {k: np.stack([step[1][k] for step in steps]) for k in steps[0][1]}
        rewards = np.array([step[3] for step in steps])
        dones = np.array([step[4] for step in steps])
        infos = [step[5] for step in steps]
        actions = model.policy.scale_action(np.stack([step[2] for step in steps]))
        for buffer in buffers:
            buffer.add(obs, next_obs, actions, rewards, dones, infos)
        if labelled_buffers:
            labelled = model.policy.scale_action(np.stack([next(it) for it in labels]))
            for buffer in labelled_buffers:
                buffer.add(obs, next_obs, labelled, rewards, dones, infos)
    return rows


#: Values of ``pretrain_actor(loss=...)``.
BC_LOSSES = ("nll", "mse")


def pretrain_actor(model: Any, n_steps: int, batch_size: int = 64, buffer: Any = None,
                   loss: str = "nll") -> list[float]:
    """Behaviour cloning of the actor on the replay buffer's transitions (run right after seeding, when the
    buffer holds only demonstrations): maximise the log-likelihood of the stored actions under the actor's
    squashed Gaussian, so both its mean and its spread are fitted to the demonstrations. (Fitting the mean
    alone leaves SAC's initial spread, σ ≈ 1 before the tanh, which saturates the rudder in every direction
    and undoes the cloning in the first rollouts.)

    ``loss="mse"`` fits the deterministic action ``tanh(μ)`` to the labels by mean squared error and the spread by
    the likelihood with ``μ`` and the trunk held fixed (only the log-std head learns from it). The likelihood
    couples the two through 1/σ²: on clean labels with one near-constant dimension (the expert's speed command) σ
    of that dimension collapses and its gradients swamp the small rudder corrections the expert makes when
    standing on; the squared error weighs every dimension alike.

    Only the actor and its own features extractor are trained; the critics learn from scratch once SAC starts.

    :param model: an SB3 SAC-family model.
    :param n_steps: gradient steps (>= 1).
    :param batch_size: minibatch size.
    :param buffer: the transitions to clone (default the replay buffer; DAgger clones its labelled dataset).
    :param loss: ``"nll"`` (default) or ``"mse"`` (above).
    :return: the loss of every step (the negative log-likelihood; for ``"mse"`` the squared error plus the
        spread's negative log-likelihood).
    """
    import torch as th
    from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN

    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    if loss not in BC_LOSSES:
        raise ValueError(f"loss must be one of {BC_LOSSES}, got {loss!r}")
    if loss == "mse" and model.actor.use_sde:
        raise ValueError("loss='mse' needs an actor without gSDE (use_sde=False)")
    buffer = model.replay_buffer if buffer is None else buffer
    if buffer is None or buffer.size() == 0:
        raise ValueError("pretrain_actor needs a seeded replay buffer (see seed_replay_buffer)")
    model.policy.set_training_mode(True)
    actor = model.actor
    losses = []
    for _ in range(n_steps):
        data = buffer.sample(batch_size, env=model._vec_normalize_env)
        # Clipped demonstration actions sit on ±1, where the inverse tanh diverges.
        labels = data.actions.clamp(-DEMO_ACTION_BOUND, DEMO_ACTION_BOUND)
        if loss == "mse":
            # SB3's get_action_dist_params with the spread head on a detached latent: a collapsing σ would
            # otherwise send 1/σ²-sized gradients through the shared trunk and wreck the mean.
            latent = actor.latent_pi(actor.extract_features(data.observations, actor.features_extractor))
            mean = actor.mu(latent)
            log_std = th.clamp(actor.log_std(latent.detach()), LOG_STD_MIN, LOG_STD_MAX)
            spread = actor.action_dist.proba_distribution(mean.detach(), log_std)
            value = th.nn.functional.mse_loss(th.tanh(mean), labels) - spread.log_prob(labels).mean()
        else:
            mean, log_std, _ = actor.get_action_dist_params(data.observations)
            value = -actor.action_dist.proba_distribution(mean, log_std).log_prob(labels).mean()
        actor.optimizer.zero_grad()
        value.backward()
        actor.optimizer.step()
        losses.append(float(value.item()))
    model.policy.set_training_mode(False)
    return losses


def pretrain_critic(model: Any, n_steps: int, batch_size: int = 64) -> list[float]:
    """Policy evaluation of the (cloned) actor on the replay buffer before SAC starts: SAC's critic update and
    target-network averaging, with the actor and the entropy coefficient frozen.

    Without it the first actor updates follow a random critic and undo the cloning within a few hundred steps.

    :param model: an SB3 SAC-family model.
    :param n_steps: gradient steps (>= 1).
    :param batch_size: minibatch size.
    :return: the critic loss of every step.
    """
    import torch as th
    from stable_baselines3.common.utils import polyak_update

    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    if model.replay_buffer is None or model.replay_buffer.size() == 0:
        raise ValueError("pretrain_critic needs a seeded replay buffer (see seed_replay_buffer)")
    model.policy.set_training_mode(True)
    ent_coef = th.exp(model.log_ent_coef.detach()) if model.log_ent_coef is not None else model.ent_coef_tensor
    losses = []
    for _ in range(n_steps):
        data = model.replay_buffer.sample(batch_size, env=model._vec_normalize_env)
        with th.no_grad():
            next_actions, next_log_prob = model.actor.action_log_prob(data.next_observations)
            next_q = th.cat(model.critic_target(data.next_observations, next_actions), dim=1)
            next_q = th.min(next_q, dim=1, keepdim=True)[0] - ent_coef * next_log_prob.reshape(-1, 1)
            target = data.rewards + (1 - data.dones) * model.gamma * next_q
        current = model.critic(data.observations, data.actions)
        loss = 0.5 * sum(th.nn.functional.mse_loss(q, target) for q in current)
        model.critic.optimizer.zero_grad()
        loss.backward()
        model.critic.optimizer.step()
        polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
        losses.append(float(loss.item()))
    model.policy.set_training_mode(False)
    return losses
