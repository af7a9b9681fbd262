"""The vessel world: dynamics, vessel classes, chart, currents, traffic, energy, the scenario spec and the World.

Layer 2 (``docs/architecture.md``): imports only :mod:`sb3_colregs.colregs` and :mod:`sb3_colregs.units` below it.
"""

from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.world.autopilot import HeadingAutopilot
from sb3_colregs.world.chart import Chart
from sb3_colregs.world.current import CurrentField, Vortex
from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.energy import EnergyMeter
from sb3_colregs.world.spec import CurrentSpec, IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.traffic import BehaviourSpec, Traffic
from sb3_colregs.world.vessel import VESSEL_CLASSES, VesselParams, get_vessel_class
from sb3_colregs.world.world import RelativeKinematics, World, WorldConfig

__all__ = [
    "VESSEL_CLASSES",
    "BehaviourSpec",
    "Chart",
    "CurrentField",
    "CurrentSpec",
    "EnergyMeter",
    "HeadingAutopilot",
    "IslandSpec",
    "OwnShipSpec",
    "RelativeKinematics",
    "ScenarioSpec",
    "TargetSpec",
    "Traffic",
    "Trajectory",
    "VesselBatch",
    "VesselParams",
    "Vortex",
    "World",
    "WorldConfig",
    "get_vessel_class",
]
