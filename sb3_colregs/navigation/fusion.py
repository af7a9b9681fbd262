"""Multi-sensor track fusion: radar, camera and AIS detections into confirmed tracks (paper Sec. 3.1).

:class:`TrackFusion` keeps constant-velocity Kalman tracks, state ``[n, e, v_n, v_e]`` with continuous white-noise
acceleration (Bar-Shalom, Li & Kirubarajan 2001, Sec. 6.2.2; the model of :mod:`sb3_colregs.planning.ekf`). Each
:meth:`~TrackFusion.step` is one scan:

1. *predict* every track to the scan time;
2. for each source in turn (the order the detections are given): *gated association* — the Mahalanobis
   distance d² = yᵀ S⁻¹ y of every (track, detection) pair, pairs beyond the χ²(2) gate of probability ``gate``
   forbidden, the assignment of least total d² by ``scipy.optimize.linear_sum_assignment``; *update* the assigned
   tracks (position, and velocity for AIS) with the source's covariance divided by its weight; detections left
   over start tentative tracks (only from a source whose health is at least ``init_health``, and not just beyond
   the gate of a confirmed track: ``exclusion_nis``);
3. *track management*: two tracks that pass a χ²(4) test on their state difference (``merge``) are one vessel
   and are merged (the estimates fused); M-of-N: a tentative track is confirmed once it was updated in
   ``confirm_m`` of its last ``confirm_n`` scans and dropped if it is not confirmed after ``confirm_n`` scans (a
   source with identities, ``confirm_sources``, AIS, confirms at once); a confirmed track is dropped after
   ``delete_after`` s without an update (25 s: an AIS-only track outlives one lost 10 s report).

*Consistency checks and confidence weights.* For every assigned detection the normalised innovation squared
(NIS) against the track, computed with the source's nominal covariance (and for a detection left unassigned
near a confirmed track that the source missed, its NIS to that track, capped at ``exclusion_nis``), is averaged
per source (exponential
memory ``nis_memory``). For a consistent source its mean is 2 (the χ²(2) mean); a source that disagrees with the
tracks, which the other sources hold, has a large NIS: its health is min(1, ``healthy_nis`` / mean NIS) and its
covariance is divided by max(health, ``health_floor``) (down-weighted). *Fault detection*: a source whose
output repeats exactly ``freeze_repeats`` times in a row is frozen (health 0 until its output changes
again); a source with a heartbeat (radar, camera: ``heartbeat``) that has not reported for ``heartbeat_periods``
of its periods is lost (health 0). A drifting source shows as a growing NIS.

*Track confidence*: exp(−age / ``confidence_time``) · min(1, ``confidence_sigma`` / σ_pos), age the time since
the last update, σ_pos the track's RMS position σ per axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import chi2

from sb3_colregs.navigation.sensor_models import Detections
from sb3_colregs.units import check_positive

__all__ = ["FusionConfig", "SourceHealth", "TrackFusion", "Tracks"]

_BIG = 1e12


@dataclass(frozen=True)
class FusionConfig:
    """Options of :class:`TrackFusion` (module docstring).

    :param gate: probability mass of the χ²(2) association gate.
    :param confirm_m: M of the M-of-N confirmation.
    :param confirm_n: N of the M-of-N confirmation.
    :param delete_after: s without an update before a confirmed track is dropped.
    :param accel_std: σ of the white-noise acceleration, m/s² (spectral density accel_std², m²/s³).
    :param init_speed_std: σ per axis of a new track's velocity without a velocity measurement, m/s.
    :param nis_memory: weight of a new NIS in the per-source mean.
    :param healthy_nis: mean NIS up to which a source has full health.
    :param health_floor: lowest weight a source's covariance is divided by.
    :param init_health: a source below this health starts no tracks.
    :param merge: probability mass of the χ²(4) test under which two tracks are one vessel (merged).
    :param exclusion_nis: a detection left unassigned whose NIS to a confirmed track is below this (but beyond the
        gate) starts no track: it counts, capped at this value, as an inconsistency of its source.
    :param freeze_repeats: exact repeats in a row that mark a source frozen.
    :param confirm_sources: sources whose reports carry an identity (AIS: the MMSI): a track they start or update
        is confirmed at once.
    :param heartbeat: (source, period in s) of the sources that report even when they see nothing.
    :param heartbeat_periods: periods of silence after which such a source is lost.
    :param confidence_time: s, the track confidence's time constant.
    :param confidence_sigma: m, σ_pos at and below which the confidence is not reduced.
    """

    gate: float = 0.999
    confirm_m: int = 3
    confirm_n: int = 5
    delete_after: float = 25.0
    accel_std: float = 0.1
    init_speed_std: float = 5.0
    nis_memory: float = 0.1
    healthy_nis: float = 4.0
    health_floor: float = 0.01
    init_health: float = 0.3
    merge: float = 0.99
    exclusion_nis: float = 100.0
    freeze_repeats: int = 3
    confirm_sources: tuple[str, ...] = ("ais",)
    heartbeat: tuple[tuple[str, float], ...] = (("radar", 2.0), ("camera", 1.0))
    heartbeat_periods: float = 3.0
    confidence_time: float = 10.0
    confidence_sigma: float = 25.0

    def __post_init__(self) -> None:
        if not 0.0 < self.merge < 1.0:
            raise ValueError(f"FusionConfig.merge must be a probability in (0, 1), got {self.merge!r}")
        if not 0.0 < self.gate < 1.0:
            raise ValueError(f"FusionConfig.gate must be a probability in (0, 1), got {self.gate!r}")
        if not (isinstance(self.confirm_m, int) and isinstance(self.confirm_n, int)
                and 1 <= self.confirm_m <= self.confirm_n <= 30):
            raise ValueError("FusionConfig.confirm_m, confirm_n must be ints with 1 <= M <= N <= 30")
        for name in ("delete_after", "accel_std", "init_speed_std", "nis_memory", "healthy_nis", "health_floor",
                     "exclusion_nis", "heartbeat_periods", "confidence_time", "confidence_sigma"):
            check_positive(f"FusionConfig.{name}", getattr(self, name))
        if not (isinstance(self.freeze_repeats, int) and self.freeze_repeats >= 2):
            raise ValueError(f"FusionConfig.freeze_repeats must be an int >= 2, got {self.freeze_repeats!r}")


@dataclass
class SourceHealth:
    """What the fusion knows about one source.

    :param mean_nis: exponentially weighted mean NIS of its assigned detections (2 when consistent).
    :param last_report: time of its last output, s.
    :param repeats: exact repeats in a row of its assigned detections.
    :param period: heartbeat period, s (None: no heartbeat, e.g. AIS).
    """

    mean_nis: float = 2.0
    last_report: float = 0.0
    repeats: int = 0
    period: float | None = None

    def frozen(self, limit: int) -> bool:
        return self.repeats >= limit


@dataclass(frozen=True, eq=False)
class Tracks:
    """The confirmed tracks at one time (fresh arrays).

    :param ids: (k,) track ids.
    :param position: (k, 2) estimated positions, m.
    :param velocity: (k, 2) estimated ground velocities, m/s.
    :param confidence: (k,) track confidence in [0, 1].
    :param truth: (k,) simulation label of the last detection assigned (−1: a false alarm).
    :param length: (k,) length classified by the camera or sent by AIS, NaN if neither saw it.
    :param sigma: (k,) RMS position σ per axis, m.
    """

    ids: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    confidence: np.ndarray
    truth: np.ndarray
    length: np.ndarray
    sigma: np.ndarray

    def __len__(self) -> int:
        return int(self.ids.size)


class TrackFusion:
    """Tracks fused from several sources; see the module docstring.

    :param config: options (defaults if None).
    """

    def __init__(self, config: FusionConfig | None = None) -> None:
        self.config = config if config is not None else FusionConfig()
        if not isinstance(self.config, FusionConfig):
            raise ValueError(f"config must be a FusionConfig, got {type(self.config).__name__}")
        self._gate = float(chi2.ppf(self.config.gate, 2))
        self._merge = float(chi2.ppf(self.config.merge, 4))
        self._dt = -1.0
        self._popcount = np.array([bin(i).count("1") for i in range(1 << self.config.confirm_n)], dtype=np.int64)
        self._window = (1 << self.config.confirm_n) - 1
        self.reset()

    def reset(self, time: float = 0.0) -> None:
        """Drop every track; all sources healthy."""
        self.time = float(time)
        self.x = np.zeros((0, 4))
        self.P = np.zeros((0, 4, 4))
        self.ids = np.zeros(0, dtype=np.intp)
        self.hits = np.zeros(0, dtype=np.int64)  # bit i: updated i scans ago
        self.scans = np.zeros(0, dtype=np.int64)
        self.confirmed = np.zeros(0, dtype=bool)
        self.last_update = np.zeros(0)
        self.truth = np.zeros(0, dtype=np.intp)
        self.length = np.zeros(0)
        self.length_exact = np.zeros(0, dtype=bool)
        self._last_z: dict[str, np.ndarray] = {}
        self._next_id = 0
        self.sources: dict[str, SourceHealth] = {
            name: SourceHealth(last_report=self.time, period=p) for name, p in self.config.heartbeat
        }

    def __len__(self) -> int:
        """Tracks, tentative ones included."""
        return int(self.ids.size)

    # ------------------------------------------------------------------ health
    def health(self, source: str) -> float:
        """Health of ``source`` in [0, 1] at the last scan (1 for a source never seen)."""
        s = self.sources.get(source)
        if s is None:
            return 1.0
        cfg = self.config
        if s.frozen(cfg.freeze_repeats):
            return 0.0
        if s.period is not None and self.time - s.last_report > cfg.heartbeat_periods * s.period + 1e-9:
            return 0.0
        return min(1.0, cfg.healthy_nis / max(s.mean_nis, 1e-9))

    @property
    def healths(self) -> dict[str, float]:
        """Health of every source seen so far or expected (heartbeat)."""
        return {name: self.health(name) for name in self.sources}

    # ------------------------------------------------------------------ scan
    def step(self, time: float, detections: list[Detections]) -> None:
        """One scan at ``time`` (module docstring): predict, associate and update per source, manage tracks.

        :param time: s (not before the last scan).
        :param detections: the sources' outputs of this scan (a lost or idle source simply gives none).
        """
        self._predict(float(time))
        hit = np.zeros(len(self), dtype=bool)
        for det in detections:
            hit = self._update(det, hit)
        self.hits = ((self.hits << 1) | hit) & self._window
        if len(self) > 1:
            self._merge_duplicates()
        self.scans += 1
        cfg = self.config
        ones = self._popcount[self.hits]
        self.confirmed |= ones >= cfg.confirm_m
        keep = np.where(self.confirmed, self.time - self.last_update <= cfg.delete_after + 1e-9,
                        self.scans < cfg.confirm_n)
        if not keep.all():
            self._select(keep)

    def _merge_duplicates(self) -> None:
        """Two tracks whose states (position and velocity) pass the χ²(4) test on P1 + P2 follow one vessel (e.g.
        one started by the camera's poor range, one by the radar): keep the confirmed, then the more precise one,
        with the two estimates fused."""
        d = self.x[:, None, :] - self.x[None, :, :]
        s = self.P[:, None] + self.P[None, :]
        d2 = np.einsum("ijk,ijk->ij", d, np.linalg.solve(s, d[..., None])[..., 0])
        pair = np.triu(d2 < self._merge, k=1)
        if not pair.any():
            return
        keep = np.ones(len(self), dtype=bool)
        rank = np.lexsort((self.sigma(), ~self.confirmed))  # best first: confirmed, then smaller σ
        order = np.empty(len(self), dtype=np.intp)
        order[rank] = np.arange(len(self))
        for i, j in zip(*np.nonzero(pair)):
            if not (keep[i] and keep[j]):
                continue
            win, lose = (i, j) if order[i] < order[j] else (j, i)
            keep[lose] = False
            # The kept track takes both estimates, fused as independent ones: P = (P1⁻¹ + P2⁻¹)⁻¹.
            i1, i2 = np.linalg.inv(self.P[win]), np.linalg.inv(self.P[lose])
            p = np.linalg.inv(i1 + i2)
            self.x[win] = p @ (i1 @ self.x[win] + i2 @ self.x[lose])
            self.P[win] = 0.5 * (p + p.T)
            self.confirmed[win] |= self.confirmed[lose]
            self.hits[win] |= self.hits[lose]
            self.last_update[win] = max(self.last_update[win], self.last_update[lose])
            if (self.length_exact[lose] and not self.length_exact[win]) or np.isnan(self.length[win]):
                self.length[win], self.length_exact[win] = self.length[lose], self.length_exact[lose]
        self._select(keep)

    def _select(self, keep: np.ndarray) -> None:
        for name in ("x", "P", "ids", "hits", "scans", "confirmed", "last_update", "truth", "length", "length_exact"):
            setattr(self, name, getattr(self, name)[keep])

    def _predict(self, time: float) -> None:
        dt = time - self.time
        if dt < -1e-9:
            raise ValueError(f"time must not go back: {time} < {self.time}")
        self.time = time
        if dt <= 0.0 or not len(self):
            return
        if dt != self._dt:  # the decision period is constant: build F and Q once
            q = self.config.accel_std ** 2
            f = np.eye(4)
            f[0, 2] = f[1, 3] = dt
            qm = np.zeros((4, 4))
            qm[0, 0] = qm[1, 1] = q * dt**3 / 3.0
            qm[2, 2] = qm[3, 3] = q * dt
            qm[0, 2] = qm[2, 0] = qm[1, 3] = qm[3, 1] = q * dt**2 / 2.0
            self._dt, self._f, self._ft, self._q = dt, f, f.T.copy(), qm
        self.x = self.x @ self._ft
        self.P = self._f @ self.P @ self._ft + self._q

    def _update(self, det: Detections, hit: np.ndarray) -> np.ndarray:
        cfg = self.config
        src = self.sources.setdefault(det.source, SourceHealth(last_report=self.time))
        src.last_report = self.time
        k = len(det)
        if k == 0:
            return hit
        self._check_freeze(det, src)
        health = self.health(det.source)
        weight = max(health, cfg.health_floor)
        z = det.position
        cost = np.full((len(self), k), _BIG)
        nis = np.zeros((len(self), k))
        if len(self):
            y = z[None, :, :] - self.x[:, None, :2]
            p = self.P[:, None, :2, :2]
            s_eff = p + det.cov[None] / weight
            s_nom = p + det.cov[None]
            d2 = _mahalanobis(y, s_eff)
            nis = _mahalanobis(y, s_nom)
            cost = np.where(d2 <= self._gate, d2, _BIG)
        rows, cols = linear_sum_assignment(cost) if len(self) else (np.zeros(0, np.intp), np.zeros(0, np.intp))
        ok = cost[rows, cols] < _BIG
        rows, cols = rows[ok], cols[ok]
        taken = np.zeros(k, dtype=bool)
        taken[cols] = True
        free = np.flatnonzero(~taken)
        # Unassigned detections just beyond the gate of a confirmed track: the source disagrees with the track
        # (a drift, say); they count as inconsistent and start no duplicate of it.
        near = np.zeros(free.size, dtype=bool)
        seen_nis = nis[rows, cols]
        # Only tracks this source missed: sea clutter next to a track that got its own detection is no disagreement.
        missed = self.confirmed.copy()
        missed[rows] = False
        if free.size and missed.any():
            closest = nis[missed][:, free].min(axis=0)
            near = closest < cfg.exclusion_nis
            seen_nis = np.concatenate((seen_nis, closest[near]))
        if seen_nis.size:
            src.mean_nis = (1.0 - cfg.nis_memory) * src.mean_nis + cfg.nis_memory * float(seen_nis.mean())
        if rows.size:
            self._kalman(rows, det, cols, weight)
            hit[rows] = True
            if det.source in cfg.confirm_sources:
                self.confirmed[rows] = True
            self.last_update[rows] = self.time
            self.truth[rows] = det.truth[cols]
            # AIS static data (a source with velocities) beats a camera's classification.
            exact = det.velocity is not None
            known = ~np.isnan(det.length[cols]) & (exact | ~self.length_exact[rows])
            self.length[rows[known]] = det.length[cols][known]
            self.length_exact[rows[known]] |= exact
        free = free[~near]
        if free.size and self.health(det.source) >= cfg.init_health:
            self._start(det, free)
            if det.source in cfg.confirm_sources:
                self.confirmed[-free.size:] = True
            hit = np.concatenate((hit, np.ones(free.size, dtype=bool)))
        return hit

    def _check_freeze(self, det: Detections, src: SourceHealth) -> None:
        """A source whose whole output repeats exactly is stuck (a healthy noisy sensor never repeats a fix)."""
        last = self._last_z.get(det.source)
        src.repeats = src.repeats + 1 if last is not None and np.array_equal(last, det.position) else 0
        self._last_z[det.source] = det.position

    def _kalman(self, rows: np.ndarray, det: Detections, cols: np.ndarray, weight: float) -> None:
        x, p = self.x[rows], self.P[rows]
        if det.velocity is not None:  # position and velocity (AIS): a 4 × 4 innovation covariance
            n = rows.size
            y = np.concatenate((det.position[cols], det.velocity[cols]), axis=1) - x
            r = np.zeros((n, 4, 4))
            r[:, :2, :2] = det.cov[cols]
            r[:, 2, 2] = r[:, 3, 3] = det.vel_var[cols] if det.vel_var is not None else 0.01
            gain = p @ np.linalg.inv(p + r / weight)
            ph = p
        else:  # position only: the 2 × 2 inverse in closed form
            y = det.position[cols] - x[:, :2]
            s = p[:, :2, :2] + det.cov[cols] / weight
            a, b, c, d = s[:, 0, 0], s[:, 0, 1], s[:, 1, 0], s[:, 1, 1]
            inv = np.empty_like(s)
            det_s = a * d - b * c
            inv[:, 0, 0], inv[:, 0, 1], inv[:, 1, 0], inv[:, 1, 1] = d / det_s, -b / det_s, -c / det_s, a / det_s
            gain = p[:, :, :2] @ inv
            ph = p[:, :2, :]
        self.x[rows] = x + (gain @ y[:, :, None])[:, :, 0]
        pn = p - gain @ ph  # (I − K H) P
        self.P[rows] = 0.5 * (pn + np.swapaxes(pn, 1, 2))

    def _start(self, det: Detections, idx: np.ndarray) -> None:
        cfg = self.config
        m = idx.size
        x = np.zeros((m, 4))
        x[:, :2] = det.position[idx]
        p = np.zeros((m, 4, 4))
        p[:, :2, :2] = det.cov[idx]
        if det.velocity is not None:
            x[:, 2:] = det.velocity[idx]
            vv = det.vel_var[idx] if det.vel_var is not None else np.full(m, 0.01)
            p[:, 2, 2] = p[:, 3, 3] = vv
        else:
            p[:, 2, 2] = p[:, 3, 3] = cfg.init_speed_std**2
        self.x = np.concatenate((self.x, x))
        self.P = np.concatenate((self.P, p))
        self.ids = np.concatenate((self.ids, np.arange(self._next_id, self._next_id + m)))
        self._next_id += m
        self.hits = np.concatenate((self.hits, np.zeros(m, dtype=np.int64)))
        self.scans = np.concatenate((self.scans, np.zeros(m, dtype=np.int64)))
        self.confirmed = np.concatenate((self.confirmed, np.zeros(m, dtype=bool)))
        self.last_update = np.concatenate((self.last_update, np.full(m, self.time)))
        self.truth = np.concatenate((self.truth, det.truth[idx]))
        self.length = np.concatenate((self.length, det.length[idx]))
        self.length_exact = np.concatenate((self.length_exact, np.full(m, det.velocity is not None)))

    # ------------------------------------------------------------------ output
    def sigma(self) -> np.ndarray:
        """(T,) RMS position σ per axis of every track, m."""
        return np.sqrt(0.5 * (self.P[:, 0, 0] + self.P[:, 1, 1]))

    def confidence(self) -> np.ndarray:
        """(T,) confidence of every track (module docstring)."""
        cfg = self.config
        age = self.time - self.last_update
        return np.exp(-age / cfg.confidence_time) * np.minimum(1.0, cfg.confidence_sigma / np.maximum(self.sigma(),
                                                                                                     1e-9))

    def tracks(self) -> Tracks:
        """The confirmed tracks now."""
        c = self.confirmed
        return Tracks(self.ids[c].copy(), self.x[c, :2].copy(), self.x[c, 2:].copy(), self.confidence()[c],
                      self.truth[c].copy(), self.length[c].copy(), self.sigma()[c])


def _mahalanobis(y: np.ndarray, s: np.ndarray) -> np.ndarray:
    """yᵀ S⁻¹ y for (..., 2) y and (..., 2, 2) S, in closed form."""
    a, b, c, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 0], s[..., 1, 1]
    det = a * d - b * c
    y0, y1 = y[..., 0], y[..., 1]
    return (d * y0 * y0 - (b + c) * y0 * y1 + a * y1 * y1) / np.where(det > 0, det, math.inf)
