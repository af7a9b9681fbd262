"""The per-ship navigation stack: radar, EKF target tracking, the radar/camera/AIS sensor models, the channel and
their track fusion, the risk-replan trigger, the global–local
coordinator (role-agnostic, or role-aware with COLREGs manoeuvres) and the steering laws a local controller builds
on.

Layer 5 (``docs/architecture.md``): imports the world, the planners and the COLREGs core below it; the envs, the
learning code and the controllers above it use it.
"""

from sb3_colregs.navigation.channel import Channel, ChannelConfig
from sb3_colregs.navigation.coordination import RoleAwareCoordination
from sb3_colregs.navigation.fusion import FusionConfig, TrackFusion, Tracks
from sb3_colregs.navigation.manoeuvre import Manoeuvre, RoleAwareConfig
from sb3_colregs.navigation.risk import RiskMonitor
from sb3_colregs.navigation.sensing import SensingConfig, SensorSuite
from sb3_colregs.navigation.sensor_models import (
    AISConfig,
    AISModel,
    CameraConfig,
    CameraModel,
    Detections,
    RadarConfig,
    RadarModel,
)
from sb3_colregs.navigation.sensors import Radar, RadarFix
from sb3_colregs.navigation.stack import COORDINATIONS, NavigationConfig, NavigationStack
from sb3_colregs.navigation.steering import HeadingController, lookahead_point
from sb3_colregs.navigation.tracking import TargetTracking

__all__ = [
    "COORDINATIONS",
    "AISConfig",
    "AISModel",
    "CameraConfig",
    "CameraModel",
    "Channel",
    "ChannelConfig",
    "Detections",
    "FusionConfig",
    "HeadingController",
    "Manoeuvre",
    "NavigationConfig",
    "NavigationStack",
    "Radar",
    "RadarConfig",
    "RadarFix",
    "RadarModel",
    "RiskMonitor",
    "RoleAwareConfig",
    "RoleAwareCoordination",
    "SensingConfig",
    "SensorSuite",
    "TargetTracking",
    "TrackFusion",
    "Tracks",
    "lookahead_point",
]
