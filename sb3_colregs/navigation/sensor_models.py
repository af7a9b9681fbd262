"""Sensor models of the fused observation: a marine radar, a forward camera and AIS (``docs/reference/sensing.md``).

Each model turns the true kinematics of the other vessels (``World.relative(ship)``) into :class:`Detections`:
noisy positions (north, east) with the covariance the fusion should use, from the generator the caller passes
(the env's ``np_random``), in a fixed order. The parameters and their sources:

- :class:`RadarModel` (5 km, the paper): polar noise σ_r = σ_r0 + k_r·r and σ_b (NTNU colav-simulator radar:
  8 m and 1°), both scaled up with the sea state; detection probability of a Swerling I target,
  P_D = P_FA^(1 / (1 + SNR)) (Skolnik, *Introduction to Radar Systems*, ch. 2), with SNR ∝ r⁻⁴ (the radar
  equation) set so that P_D = 0.9 at the full range in calm water and divided by 1 + CNR (the sea clutter to
  noise ratio of the sea state); sea-clutter false alarms, a Poisson number per sweep with mean λ_c of the sea
  state, uniform in bearing and in range out to the clutter range (so denser near the ship, as sea clutter is).
- :class:`CameraModel` (2 km, forward field of view, the paper): good bearing (σ 0.2°), poor range (10 % of the
  range: monocular ranging from the waterline), detection probability by sea state (spray, waves hiding hulls).
  It also classifies what it sees: its detections carry the vessel's length.
- :class:`AISModel` (ITU-R M.1371 Class A): position reports at the speed class's interval (10 s below 14 kn,
  6 s to 23 kn, 2 s above; a third of that while changing course; 3 min when not moving), with GNSS position noise
  (σ 5 m) and SOG/COG noise (σ 0.1 m/s per axis), the true length (static data). A report is time-stamped at its
  scheduled send time and goes through a :class:`~sb3_colregs.navigation.channel.Channel` (latency, loss); the
  receiver extrapolates it to the present with its reported velocity.

Faults for testing the fusion's fault detection (:meth:`SensorModel.inject`): ``"freeze"`` (the last output is
repeated), ``"drift"`` (a bias growing at a constant velocity), ``"loss"`` (no output at all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sb3_colregs.navigation.channel import Channel, ChannelConfig
from sb3_colregs.units import check_positive

__all__ = [
    "FAULTS",
    "AISConfig",
    "AISModel",
    "CameraConfig",
    "CameraModel",
    "Detections",
    "RadarConfig",
    "RadarModel",
    "SensorModel",
    "swerling1_pd",
]

#: Kinds of :meth:`SensorModel.inject`.
FAULTS: tuple[str, ...] = ("freeze", "drift", "loss")
_KNOT = 1852.0 / 3600.0
# Shared read-only empty outputs.
_EMPTY2, _EMPTY22, _EMPTY_I, _EMPTY1 = np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0, np.intp), np.zeros(0)
for _a in (_EMPTY2, _EMPTY22, _EMPTY_I, _EMPTY1):
    _a.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Detections:
    """One sensor's output at one time.

    :param source: ``"radar"``, ``"camera"`` or ``"ais"``.
    :param time: time the positions refer to, s.
    :param position: (k, 2) measured positions (north, east), m.
    :param cov: (k, 2, 2) their covariances, m².
    :param velocity: (k, 2) measured ground velocities (AIS), or None.
    :param vel_var: (k,) variance per axis of ``velocity``, (m/s)², or None.
    :param truth: (k,) index of the vessel among the others (``World.relative(ship).rows`` order), −1 for a false
        alarm: the simulation's label, used only for bookkeeping (the vessel's length and latched role).
    :param length: (k,) classified length, m (NaN when the sensor cannot tell).
    """

    source: str
    time: float
    position: np.ndarray
    cov: np.ndarray
    truth: np.ndarray
    length: np.ndarray
    velocity: np.ndarray | None = None
    vel_var: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.truth.size)


def swerling1_pd(snr: np.ndarray, p_fa: float) -> np.ndarray:
    """Detection probability of a Swerling I target with a square-law detector: P_FA^(1 / (1 + SNR)) (SNR linear)."""
    return np.power(p_fa, 1.0 / (1.0 + snr))


def _polar_cov(r: np.ndarray, b: np.ndarray, sr: np.ndarray, sb: np.ndarray) -> np.ndarray:
    """(k, 2, 2) Cartesian covariance of a polar fix (r, b) with σ_r, σ_b (first-order, J diag Jᵀ)."""
    c, s = np.cos(b), np.sin(b)
    vr, vt = sr * sr, (r * sb) ** 2  # along and across the line of sight
    cov = np.empty((r.size, 2, 2))
    cov[:, 0, 0] = vr * c * c + vt * s * s
    cov[:, 1, 1] = vr * s * s + vt * c * c
    cov[:, 0, 1] = cov[:, 1, 0] = (vr - vt) * c * s
    return cov


class SensorModel:
    """Fault injection shared by the models (module docstring)."""

    source = "sensor"

    def __init__(self) -> None:
        self.clear_fault()

    def inject(self, kind: str, *, time: float = 0.0, drift: tuple[float, float] = (0.0, 0.0)) -> None:
        """Inject a fault from ``time`` on.

        :param kind: ``"freeze"``, ``"drift"`` or ``"loss"``.
        :param time: s at which the fault starts.
        :param drift: (north, east) bias velocity of a ``"drift"`` fault, m/s.
        """
        if kind not in FAULTS:
            raise ValueError(f"fault kind must be one of {FAULTS}, got {kind!r}")
        self.fault, self._fault_time, self._drift = kind, float(time), np.asarray(drift, dtype=np.float64)

    def clear_fault(self) -> None:
        """Back to normal operation."""
        self.fault: str | None = None
        self._fault_time = 0.0
        self._drift = np.zeros(2)
        self._last: Detections | None = None

    def _apply_fault(self, det: Detections | None, time: float) -> Detections | None:
        if self.fault is None or time < self._fault_time:
            if det is not None:
                self._last = det
            return det
        if self.fault == "loss" or det is None:
            return None
        if self.fault == "freeze":
            last = self._last if self._last is not None else det
            self._last = last
            return Detections(self.source, time, last.position.copy(), last.cov, last.truth, last.length,
                              last.velocity, last.vel_var)
        bias = self._drift * (time - self._fault_time)
        return Detections(det.source, det.time, det.position + bias, det.cov, det.truth, det.length, det.velocity,
                          det.vel_var)


@dataclass(frozen=True)
class RadarConfig:
    """Options of :class:`RadarModel` (module docstring); the sea-state tuples are indexed by the Douglas code.

    :param max_range: m.
    :param period: s between sweeps.
    :param sigma_range: σ_r0, m (NTNU: 8 m).
    :param range_coef: k_r, σ_r growth per m of range.
    :param sigma_bearing: σ_b, rad (NTNU: 1°).
    :param p_fa: false-alarm probability per resolution cell of the detector.
    :param pd_at_max_range: P_D at ``max_range`` in calm water (sets the reference SNR).
    :param cnr: clutter-to-noise ratio per sea state (linear).
    :param noise_scale: factor on σ_r and σ_b per sea state.
    :param clutter_rate: mean false alarms per sweep per sea state.
    :param clutter_range: false alarms fall inside this range, m.
    :param min_range: nearer than this nothing is detected (the radar's blind zone), m.
    """

    max_range: float = 5000.0
    period: float = 2.0
    sigma_range: float = 8.0
    range_coef: float = 0.002
    sigma_bearing: float = math.radians(1.0)
    p_fa: float = 1e-6
    pd_at_max_range: float = 0.9
    cnr: tuple[float, ...] = (0.0, 0.5, 2.0, 5.0)
    noise_scale: tuple[float, ...] = (1.0, 1.1, 1.25, 1.5)
    clutter_rate: tuple[float, ...] = (0.0, 0.5, 2.0, 5.0)
    clutter_range: float = 2000.0
    min_range: float = 20.0

    def __post_init__(self) -> None:
        for name in ("max_range", "period", "sigma_range", "sigma_bearing", "clutter_range", "min_range"):
            check_positive(f"RadarConfig.{name}", getattr(self, name))
        if not (0.0 < self.p_fa < self.pd_at_max_range < 1.0):
            raise ValueError("RadarConfig.p_fa and pd_at_max_range must satisfy 0 < p_fa < pd_at_max_range < 1")
        for name in ("cnr", "noise_scale", "clutter_rate"):
            if len(getattr(self, name)) != 4 or min(getattr(self, name)) < 0:
                raise ValueError(f"RadarConfig.{name} must hold 4 numbers >= 0 (sea states 0–3)")

    @property
    def snr_ref(self) -> float:
        """SNR at ``max_range`` in calm water: P_D = P_FA^(1/(1+SNR)) solved for SNR."""
        return math.log(self.p_fa) / math.log(self.pd_at_max_range) - 1.0


class RadarModel(SensorModel):
    """Marine radar; see the module docstring.

    :param config: options.
    :param sea_state: Douglas code 0–3.
    """

    source = "radar"

    def __init__(self, config: RadarConfig | None = None, sea_state: int = 0) -> None:
        super().__init__()
        self.config = config or RadarConfig()
        cfg, ss = self.config, int(sea_state)
        self.sea_state = ss
        self._sr, self._sb = cfg.sigma_range * cfg.noise_scale[ss], cfg.sigma_bearing * cfg.noise_scale[ss]
        self._snr_ref = cfg.snr_ref / (1.0 + cfg.cnr[ss])
        self._clutter = cfg.clutter_rate[ss]
        self._next = 0.0

    def reset(self) -> None:
        """New episode (faults cleared): the next call sweeps."""
        self._next = 0.0
        self.clear_fault()

    def detection_probability(self, r: np.ndarray) -> np.ndarray:
        """P_D at ranges ``r`` (m) in this sea state (0 outside [min_range, max_range])."""
        cfg = self.config
        r = np.asarray(r, dtype=np.float64)
        snr = self._snr_ref * (cfg.max_range / np.maximum(r, 1e-9)) ** 4
        return np.where((r >= cfg.min_range) & (r <= cfg.max_range), swerling1_pd(snr, cfg.p_fa), 0.0)

    def sigmas(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(σ_r, σ_b) at ranges ``r``."""
        return self._sr + self.config.range_coef * self.config.noise_scale[self.sea_state] * r, np.full_like(
            r, self._sb)

    def sweep(self, time: float, own: np.ndarray, rel_pos: np.ndarray, rng: np.random.Generator
              ) -> Detections | None:
        """A sweep if one is due at ``time`` (else None, nothing drawn).

        :param time: s.
        :param own: (2,) own position, m.
        :param rel_pos: (m, 2) true positions of the other vessels, m.
        :param rng: the noise source.
        """
        if time + 1e-9 < self._next:
            return None
        self._next = time + self.config.period
        cfg = self.config
        d = rel_pos - own
        r = np.hypot(d[:, 0], d[:, 1])
        b = np.arctan2(d[:, 1], d[:, 0])
        hit = rng.random(r.size) < self.detection_probability(r)
        idx = np.flatnonzero(hit)
        n_clutter = int(rng.poisson(self._clutter)) if self._clutter > 0 else 0
        rr = np.concatenate((r[idx], rng.uniform(cfg.min_range, cfg.clutter_range, n_clutter)))
        bb = np.concatenate((b[idx], rng.uniform(-math.pi, math.pi, n_clutter)))
        sr, sb = self.sigmas(rr)
        noisy_r = rr + sr * rng.standard_normal(rr.size)
        noisy_b = bb + sb * rng.standard_normal(rr.size)
        pos = own + np.stack((noisy_r * np.cos(noisy_b), noisy_r * np.sin(noisy_b)), axis=-1)
        truth = np.concatenate((idx, np.full(n_clutter, -1))).astype(np.intp)
        # The covariance the receiver can compute: from the measured range, not the true one.
        cov = _polar_cov(noisy_r, noisy_b, *self.sigmas(np.abs(noisy_r)))
        det = Detections("radar", time, pos, cov, truth, np.full(truth.size, np.nan))
        return self._apply_fault(det, time)


@dataclass(frozen=True)
class CameraConfig:
    """Options of :class:`CameraModel`.

    :param max_range: m.
    :param half_fov: half the horizontal field of view about the bow, rad.
    :param period: s between frames.
    :param sigma_bearing: rad.
    :param range_frac: σ of the range as a fraction of the range.
    :param sigma_range_min: floor of that σ, m.
    :param p_detect: detection probability inside the field of view per sea state.
    :param length_frac: σ of the classified length as a fraction of it.
    """

    max_range: float = 2000.0
    half_fov: float = math.radians(35.0)
    period: float = 1.0
    sigma_bearing: float = math.radians(0.2)
    range_frac: float = 0.10
    sigma_range_min: float = 5.0
    p_detect: tuple[float, ...] = (0.95, 0.93, 0.90, 0.80)
    length_frac: float = 0.1

    def __post_init__(self) -> None:
        for name in ("max_range", "half_fov", "period", "sigma_bearing", "range_frac", "sigma_range_min"):
            check_positive(f"CameraConfig.{name}", getattr(self, name))
        if len(self.p_detect) != 4 or not all(0.0 <= p <= 1.0 for p in self.p_detect):
            raise ValueError("CameraConfig.p_detect must hold 4 probabilities (sea states 0–3)")


class CameraModel(SensorModel):
    """Forward camera; see the module docstring.

    :param config: options.
    :param sea_state: Douglas code 0–3.
    """

    source = "camera"

    def __init__(self, config: CameraConfig | None = None, sea_state: int = 0) -> None:
        super().__init__()
        self.config = config or CameraConfig()
        self._pd = self.config.p_detect[int(sea_state)]
        self._next = 0.0

    def reset(self) -> None:
        """New episode (faults cleared)."""
        self._next = 0.0
        self.clear_fault()

    def frame(self, time: float, own: np.ndarray, heading: float, rel_pos: np.ndarray, lengths: np.ndarray,
              rng: np.random.Generator) -> Detections | None:
        """A frame if one is due (else None, nothing drawn).

        :param time: s.
        :param own: (2,) own position, m.
        :param heading: own heading, rad.
        :param rel_pos: (m, 2) true positions of the other vessels, m.
        :param lengths: (m,) their lengths, m.
        :param rng: the noise source.
        """
        if time + 1e-9 < self._next:
            return None
        self._next = time + self.config.period
        cfg = self.config
        d = rel_pos - own
        r = np.hypot(d[:, 0], d[:, 1])
        b = np.arctan2(d[:, 1], d[:, 0])
        off = (b - heading + math.pi) % (2.0 * math.pi) - math.pi
        vis = np.flatnonzero((r <= cfg.max_range) & (np.abs(off) <= cfg.half_fov))
        if vis.size == 0:  # nothing in view: an empty frame (the heartbeat), no draws
            return self._apply_fault(Detections("camera", time, _EMPTY2, _EMPTY22, _EMPTY_I, _EMPTY1), time)
        idx = vis[rng.random(vis.size) < self._pd]
        rr, bb = r[idx], b[idx]
        sr = np.maximum(cfg.range_frac * rr, cfg.sigma_range_min)
        sb = np.full(rr.size, cfg.sigma_bearing)
        nr = rr + sr * rng.standard_normal(rr.size)
        nb = bb + sb * rng.standard_normal(rr.size)
        pos = own + np.stack((nr * np.cos(nb), nr * np.sin(nb)), axis=-1)
        length = lengths[idx] * (1.0 + cfg.length_frac * rng.standard_normal(idx.size))
        nr_abs = np.abs(nr)
        cov = _polar_cov(nr_abs, nb, np.maximum(cfg.range_frac * nr_abs, cfg.sigma_range_min), sb)
        det = Detections("camera", time, pos, cov, idx.astype(np.intp), length)
        return self._apply_fault(det, time)


@dataclass(frozen=True)
class AISConfig:
    """Options of :class:`AISModel` (ITU-R M.1371 Class A reporting intervals).

    :param sigma_position: GNSS position σ per axis, m.
    :param sigma_velocity: SOG/COG σ per velocity axis, m/s.
    :param turn_rate: |yaw rate| above which a vessel counts as changing course, rad/s.
    :param channel: the radio channel (latency, loss).
    """

    sigma_position: float = 5.0
    sigma_velocity: float = 0.1
    turn_rate: float = math.radians(0.5)
    channel: ChannelConfig = field(default_factory=ChannelConfig)

    def __post_init__(self) -> None:
        for name in ("sigma_position", "sigma_velocity", "turn_rate"):
            check_positive(f"AISConfig.{name}", getattr(self, name))
        if not isinstance(self.channel, ChannelConfig):
            raise ValueError("AISConfig.channel must be a ChannelConfig")


def report_interval(sog: np.ndarray, turning: np.ndarray) -> np.ndarray:
    """ITU-R M.1371 Class A reporting interval, s, for speeds over ground ``sog`` (m/s) and course changes.

    Not moving (< 0.1 m/s): 180 s; 0–14 kn: 10 s (3⅓ s changing course); 14–23 kn: 6 s (2 s); > 23 kn: 2 s.
    """
    sog = np.asarray(sog, dtype=np.float64)
    base = np.where(sog < 14 * _KNOT, 10.0, np.where(sog <= 23 * _KNOT, 6.0, 2.0))
    turn = np.where(sog < 14 * _KNOT, 10.0 / 3.0, 2.0)
    out = np.where(np.asarray(turning, dtype=bool), turn, base)
    return np.where(sog < 0.1, 180.0, out)


class AISModel(SensorModel):
    """AIS reports of the other vessels through a channel; see the module docstring.

    :param config: options.
    """

    source = "ais"

    def __init__(self, config: AISConfig | None = None) -> None:
        super().__init__()
        self.config = config or AISConfig()
        self.channel = Channel(self.config.channel)
        self._due: np.ndarray | None = None

    def reset(self) -> None:
        """New episode (faults cleared): report phases are drawn at the first :meth:`receive`."""
        self.channel.reset()
        self.clear_fault()
        self._due = None

    def receive(self, time: float, rel_pos: np.ndarray, rel_vel: np.ndarray, sog: np.ndarray, yaw_rate: np.ndarray,
                lengths: np.ndarray, rng: np.random.Generator) -> Detections | None:
        """Send the reports due by ``time`` and return those delivered by then, extrapolated to ``time``.

        :param time: s.
        :param rel_pos: (m, 2) true positions of the other vessels now, m.
        :param rel_vel: (m, 2) their ground velocities, m/s.
        :param sog: (m,) their speeds over ground, m/s.
        :param yaw_rate: (m,) their yaw rates, rad/s.
        :param lengths: (m,) their lengths, m.
        :param rng: the noise source.
        :return: the delivered reports (None when there are none).
        """
        cfg = self.config
        m = sog.size
        first = self._due is None or self._due.size != m
        ready = np.zeros(0, dtype=np.intp) if first else np.flatnonzero(self._due <= time + 1e-9)
        if first or ready.size:  # the intervals are needed only when some report is due
            interval = report_interval(sog, np.abs(yaw_rate) > cfg.turn_rate)
        if first:
            self._due = time + interval * rng.random(m)  # random phase of the first report
            ready = np.flatnonzero(self._due <= time + 1e-9)
        due = self._due
        for j in ready.tolist():
            t_send = float(due[j])
            # The state at the send time: back along the present velocity (the step is short, motion ~straight).
            pos = rel_pos[j] - rel_vel[j] * (time - t_send) + cfg.sigma_position * rng.standard_normal(2)
            vel = rel_vel[j] + cfg.sigma_velocity * rng.standard_normal(2)
            self.channel.send(t_send, (j, pos, vel, float(lengths[j])), rng)
            due[j] = t_send + float(interval[j])
        msgs = self.channel.receive(time) if len(self.channel) else []
        if not msgs:
            return self._apply_fault(None, time)
        if len(msgs) > 1:  # a receiver keeps the newest report per vessel (MMSI)
            newest: dict[int, Any] = {}
            for msg in msgs:
                j = msg.payload[0]
                if j not in newest or msg.sent > newest[j].sent:
                    newest[j] = msg
            msgs = list(newest.values())
        k = len(msgs)
        age = np.array([time - msg.sent for msg in msgs])
        truth = np.array([msg.payload[0] for msg in msgs], dtype=np.intp)
        vel = np.array([msg.payload[2] for msg in msgs])
        pos = np.array([msg.payload[1] for msg in msgs]) + vel * age[:, None]
        var = cfg.sigma_position**2 + (age * cfg.sigma_velocity) ** 2
        cov = np.zeros((k, 2, 2))
        cov[:, 0, 0] = cov[:, 1, 1] = var
        length = np.array([msg.payload[3] for msg in msgs])
        det = Detections("ais", time, pos, cov, truth, length, vel, np.full(k, cfg.sigma_velocity**2))
        return self._apply_fault(det, time)
