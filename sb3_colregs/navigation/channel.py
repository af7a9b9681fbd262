"""A communication channel with latency and packet loss (AIS reports, team messages).

:class:`Channel` is standalone: anything that sends messages between ships (the AIS of
:mod:`sb3_colregs.navigation.sensor_models`, the team messages of the multi-ship tasks) can put them through one.
A message is sent at a time ``t_send`` (any float: finer than the decision step) and is delivered at
``t_send + latency`` (plus an optional uniform jitter), unless the loss process drops it. Messages carry their
send time, so the receiver can extrapolate a report to the present.

Loss models (``docs/reference/sensing.md`` "Communication"):

- ``"bernoulli"``: each message is lost independently with probability ``loss``;
- ``"gilbert_elliott"``: a two-state Markov chain (Gilbert 1960, Elliott 1963), stepped once per message: in the
  good state G no message is lost, in the bad state B every message is lost (the simplified Gilbert channel). With
  transition probabilities p = P(G→B) and r = P(B→G) the stationary loss rate is π_B = p / (p + r) and a burst
  of consecutive losses has a geometric length of mean 1 / r. The channel is parametrised by the loss rate and
  the mean burst length b: r = 1 / b, p = r·loss / (1 − loss). Loss 0 never enters B.

All randomness comes from the generator passed to :meth:`Channel.send` (the env's ``np_random``); a channel with
no loss and no jitter draws nothing.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["LOSS_MODELS", "Channel", "ChannelConfig", "Message"]

#: Values of ``ChannelConfig.loss_model``.
LOSS_MODELS: tuple[str, ...] = ("bernoulli", "gilbert_elliott")


@dataclass(frozen=True)
class ChannelConfig:
    """Options of a :class:`Channel`.

    :param latency: s from sending to delivery (the paper's 0.1 / 0.2 s), >= 0.
    :param loss: long-run fraction of messages lost, in [0, 1).
    :param loss_model: ``"bernoulli"`` or ``"gilbert_elliott"`` (module docstring).
    :param burst_length: mean number of consecutive losses of the Gilbert–Elliott channel, >= 1.
    :param jitter: extra delay drawn uniformly in [0, jitter] s per message, >= 0.
    """

    latency: float = 0.0
    loss: float = 0.0
    loss_model: str = "bernoulli"
    burst_length: float = 3.0
    jitter: float = 0.0

    def __post_init__(self) -> None:
        for name in ("latency", "jitter"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"ChannelConfig.{name} must be a finite number >= 0 (s), got {v!r}")
        if not (isinstance(self.loss, (int, float)) and 0.0 <= self.loss < 1.0):
            raise ValueError(f"ChannelConfig.loss must be a number in [0, 1), got {self.loss!r}")
        if self.loss_model not in LOSS_MODELS:
            raise ValueError(f"ChannelConfig.loss_model must be one of {LOSS_MODELS}, got {self.loss_model!r}")
        if not (isinstance(self.burst_length, (int, float)) and math.isfinite(self.burst_length)
                and self.burst_length >= 1.0):
            raise ValueError(f"ChannelConfig.burst_length must be a number >= 1 (messages), got {self.burst_length!r}")
        if self.loss_model == "gilbert_elliott" and self.transitions[0] > 1.0:
            raise ValueError(f"ChannelConfig.burst_length {self.burst_length!r} is too short for loss {self.loss!r}: "
                             "P(G→B) = loss / (burst_length (1 − loss)) would exceed 1")

    @property
    def transitions(self) -> tuple[float, float]:
        """(p, r) = (P(G→B), P(B→G)) of the Gilbert–Elliott chain for ``loss`` and ``burst_length``."""
        r = 1.0 / self.burst_length
        return r * self.loss / (1.0 - self.loss), r


@dataclass(frozen=True)
class Message:
    """One delivered message.

    :param sent: send time, s.
    :param delivered: delivery time, s.
    :param payload: what was sent.
    """

    sent: float
    delivered: float
    payload: Any


class Channel:
    """Latency and loss between a sender and its receivers; see the module docstring.

    :param config: the options (defaults: a perfect channel).
    """

    def __init__(self, config: ChannelConfig | None = None) -> None:
        self.config = config if config is not None else ChannelConfig()
        if not isinstance(self.config, ChannelConfig):
            raise ValueError(f"config must be a ChannelConfig, got {type(self.config).__name__}")
        self._p, self._r = self.config.transitions
        self.reset()

    def reset(self) -> None:
        """Empty the queue; the Gilbert–Elliott chain starts in the good state."""
        self._queue: list[tuple[float, int, float, Any]] = []
        self._count = 0
        self.bad = False
        self.sent = 0
        self.lost = 0

    @property
    def perfect(self) -> bool:
        """No latency, jitter or loss: every message arrives at once."""
        c = self.config
        return c.latency == 0.0 and c.jitter == 0.0 and c.loss == 0.0

    def _lose(self, rng: np.random.Generator) -> bool:
        cfg = self.config
        if cfg.loss == 0.0:
            return False
        if cfg.loss_model == "bernoulli":
            return bool(rng.random() < cfg.loss)
        # One chain step per message, then the state decides (B loses everything).
        u = rng.random()
        self.bad = bool(u >= self._r) if self.bad else bool(u < self._p)
        return self.bad

    def send(self, time: float, payload: Any, rng: np.random.Generator) -> bool:
        """Send ``payload`` at ``time``.

        :param time: send time, s.
        :param payload: anything.
        :param rng: the source of the loss and jitter draws.
        :return: False if the message was lost.
        """
        self.sent += 1
        if self._lose(rng):
            self.lost += 1
            return False
        cfg = self.config
        delay = cfg.latency + (float(rng.uniform(0.0, cfg.jitter)) if cfg.jitter > 0.0 else 0.0)
        heapq.heappush(self._queue, (time + delay, self._count, time, payload))
        self._count += 1
        return True

    def receive(self, time: float) -> list[Message]:
        """The messages delivered up to ``time`` (inclusive, 1 ns of slack), in delivery order."""
        out: list[Message] = []
        q = self._queue
        while q and q[0][0] <= time + 1e-9:
            delivered, _, sent, payload = heapq.heappop(q)
            out.append(Message(sent, delivered, payload))
        return out

    def __len__(self) -> int:
        """Messages in flight."""
        return len(self._queue)
