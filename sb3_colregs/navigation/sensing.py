"""The sensing of one ship: radar, camera and AIS through a channel, fused into tracks (``observation="fused"``).

:class:`SensorSuite` runs the models of :mod:`sb3_colregs.navigation.sensor_models` on the world's truth once per
decision step, in a fixed order (radar, camera, AIS: the draws of a seeded episode repeat), and feeds their
detections to a :class:`~sb3_colregs.navigation.fusion.TrackFusion`. The sensor noise, detection and clutter
follow the world's sea state; the AIS reports pass through the channel's latency and loss.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sb3_colregs.navigation.channel import ChannelConfig
from sb3_colregs.navigation.fusion import FusionConfig, TrackFusion, Tracks
from sb3_colregs.navigation.sensor_models import (
    AISConfig,
    AISModel,
    CameraConfig,
    CameraModel,
    Detections,
    RadarConfig,
    RadarModel,
)

__all__ = ["SensingConfig", "SensorSuite"]


@dataclass(frozen=True)
class SensingConfig:
    """Options of a :class:`SensorSuite`.

    :param radar: radar model options (``None``: no radar).
    :param camera: camera model options (``None``: no camera).
    :param ais: AIS options, its channel included (``None``: no AIS).
    :param fusion: fusion options.
    :param sea_state: Douglas code 0–3 of the sensor noise, detection and clutter.
    """

    radar: RadarConfig | None = field(default_factory=RadarConfig)
    camera: CameraConfig | None = field(default_factory=CameraConfig)
    ais: AISConfig | None = field(default_factory=AISConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    sea_state: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.sea_state, bool) or self.sea_state not in (0, 1, 2, 3):
            raise ValueError(f"SensingConfig.sea_state must be an int in 0..3, got {self.sea_state!r}")
        for name, cls in (("radar", RadarConfig), ("camera", CameraConfig), ("ais", AISConfig)):
            v = getattr(self, name)
            if v is not None and not isinstance(v, cls):
                raise ValueError(f"SensingConfig.{name} must be a {cls.__name__} or None")
        if not isinstance(self.fusion, FusionConfig):
            raise ValueError("SensingConfig.fusion must be a FusionConfig")

    @classmethod
    def with_channel(cls, sea_state: int = 0, latency: float = 0.0, loss: float = 0.0,
                     loss_model: str = "bernoulli", burst_length: float = 3.0) -> SensingConfig:
        """The default suite with the given sea state and AIS channel."""
        ch = ChannelConfig(latency=latency, loss=loss, loss_model=loss_model, burst_length=burst_length)
        return cls(ais=replace(AISConfig(), channel=ch), sea_state=sea_state)


class SensorSuite:
    """Radar, camera, AIS and their fusion for one ship; see the module docstring.

    :param config: options (defaults if None).
    """

    def __init__(self, config: SensingConfig | None = None) -> None:
        self.config = config if config is not None else SensingConfig()
        if not isinstance(self.config, SensingConfig):
            raise ValueError(f"config must be a SensingConfig, got {type(self.config).__name__}")
        cfg = self.config
        self.radar = RadarModel(cfg.radar, cfg.sea_state) if cfg.radar is not None else None
        self.camera = CameraModel(cfg.camera, cfg.sea_state) if cfg.camera is not None else None
        self.ais = AISModel(cfg.ais) if cfg.ais is not None else None
        beats = tuple((name, c.period) for name, c in (("radar", cfg.radar), ("camera", cfg.camera)) if c is not None)
        self.fusion = TrackFusion(replace(cfg.fusion, heartbeat=beats))
        self.last: list[Detections] = []

    def reset(self, time: float = 0.0) -> None:
        """New episode: sensors healthy, no tracks."""
        for s in (self.radar, self.camera, self.ais):
            if s is not None:
                s.reset()
        self.fusion.reset(time)

    def update(self, world: Any, rel: Any, ship: int, rng: np.random.Generator) -> Tracks:
        """Sense the other vessels of ``world`` from fleet row ``ship`` and fuse.

        :param world: the :class:`~sb3_colregs.world.world.World`.
        :param rel: ``world.relative(ship)``.
        :param ship: the observer's fleet row.
        :param rng: the noise source (the env's ``np_random``).
        :return: the confirmed tracks.
        """
        t = float(world.time)
        fleet = world.fleet
        own = fleet.position[ship]
        dets: list[Detections] = []
        lengths = np.asarray(world.lengths)[rel.rows]
        pos = np.asarray(rel.position, dtype=np.float64).reshape(-1, 2)
        # Radar and camera report even with nothing around: their silence is what marks them lost.
        if self.radar is not None:
            d = self.radar.sweep(t, own, pos, rng)
            if d is not None:
                dets.append(d)
        if self.camera is not None:
            d = self.camera.frame(t, own, float(fleet.heading[ship]), pos, lengths, rng)
            if d is not None:
                dets.append(d)
        if rel.rows.size:
            if self.ais is not None:
                v = rel.velocity
                d = self.ais.receive(t, rel.position, v, np.hypot(v[:, 0], v[:, 1]), fleet.yaw_rate[rel.rows],
                                     lengths, rng)
                if d is not None:
                    dets.append(d)
        self.last = dets
        self.fusion.step(t, dets)
        return self.fusion.tracks()

    @property
    def health(self) -> dict[str, float]:
        """Health of each source (:meth:`TrackFusion.health`)."""
        return self.fusion.healths
