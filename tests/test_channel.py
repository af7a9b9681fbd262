"""The communication channel: loss rate, Gilbert–Elliott burst lengths and delays against their closed forms."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sb3_colregs.navigation.channel import Channel, ChannelConfig

N = 20_000
Z = 4.0  # tolerance in standard deviations (a false failure about once in 16 000 runs)


def _losses(cfg: ChannelConfig, n: int = N, seed: int = 0) -> np.ndarray:
    ch, rng = Channel(cfg), np.random.default_rng(seed)
    return np.array([not ch.send(float(i), i, rng) for i in range(n)])


def _bursts(lost: np.ndarray) -> np.ndarray:
    """Lengths of the runs of consecutive losses."""
    edges = np.diff(np.concatenate(([0], lost.astype(int), [0])))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


@pytest.mark.parametrize("loss", [0.05, 0.10])
def test_bernoulli_loss_rate_within_binomial_tolerance(loss: float) -> None:
    lost = _losses(ChannelConfig(loss=loss))
    assert abs(lost.mean() - loss) < Z * math.sqrt(loss * (1 - loss) / N)
    # Independent losses: bursts are geometric with P(continue) = loss, mean 1 / (1 − loss).
    b = _bursts(lost)
    assert abs(b.mean() - 1 / (1 - loss)) < Z * math.sqrt(loss) / (1 - loss) / math.sqrt(b.size)


@pytest.mark.parametrize(("loss", "burst"), [(0.05, 3.0), (0.10, 5.0)])
def test_gilbert_elliott_loss_rate_and_burst_length(loss: float, burst: float) -> None:
    cfg = ChannelConfig(loss=loss, loss_model="gilbert_elliott", burst_length=burst)
    p, r = cfg.transitions
    assert p / (p + r) == pytest.approx(loss) and 1 / r == pytest.approx(burst)
    lost = _losses(cfg)
    # The loss indicator is a two-state Markov chain with eigenvalue ρ = 1 − p − r: the variance of its mean is
    # π(1 − π)(1 + ρ) / ((1 − ρ) n) asymptotically.
    rho = 1 - p - r
    sd = math.sqrt(loss * (1 - loss) * (1 + rho) / (1 - rho) / N)
    assert abs(lost.mean() - loss) < Z * sd
    b = _bursts(lost)
    # Burst lengths are geometric with P(end) = r: mean 1/r, variance (1 − r)/r².
    assert abs(b.mean() - burst) < Z * math.sqrt((1 - r) / r**2 / b.size)


def test_latency_and_jitter_delays() -> None:
    ch, rng = Channel(ChannelConfig(latency=0.1, jitter=0.05)), np.random.default_rng(1)
    t_send = np.arange(2000) * 0.37
    for t in t_send:
        ch.send(float(t), None, rng)
    assert ch.receive(0.0999) == []  # nothing arrives before the latency
    msgs = ch.receive(1e9)
    delay = np.array([m.delivered - m.sent for m in msgs])
    assert np.all((delay >= 0.1 - 1e-12) & (delay <= 0.15 + 1e-12))
    # Uniform jitter on [0, 0.05]: mean 0.125, σ of the mean 0.05 / sqrt(12 n).
    assert abs(delay.mean() - 0.125) < Z * 0.05 / math.sqrt(12 * delay.size)
    assert len(msgs) == t_send.size  # no loss configured
    assert all(a.delivered <= b.delivered for a, b in itertools.pairwise(msgs))  # in delivery order


def test_constant_latency_delivers_by_send_time_finer_than_a_step() -> None:
    ch, rng = Channel(ChannelConfig(latency=0.2)), np.random.default_rng(0)
    ch.send(0.9, "a", rng)
    ch.send(0.7, "b", rng)
    assert [m.payload for m in ch.receive(1.0)] == ["b"]  # 0.7 + 0.2 <= 1.0 < 0.9 + 0.2
    (m,) = ch.receive(2.0)
    assert (m.payload, m.sent, m.delivered) == ("a", 0.9, pytest.approx(1.1))


def test_perfect_channel_draws_nothing() -> None:
    rng = np.random.default_rng(3)
    state = rng.bit_generator.state
    ch = Channel()
    assert ch.perfect and ch.send(1.0, 1, rng) and [m.payload for m in ch.receive(1.0)] == [1]
    assert rng.bit_generator.state == state


@pytest.mark.parametrize("kwargs", [dict(loss=1.0), dict(latency=-0.1), dict(loss_model="x"), dict(burst_length=0.5),
                                    dict(loss=0.8, loss_model="gilbert_elliott", burst_length=1.0)])
def test_bad_config_raises(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="ChannelConfig"):
        ChannelConfig(**kwargs)
