"""The vessel world: dynamics, vessel classes, chart, currents, traffic, energy and the World itself.

Names are imported lazily (the World needs the scenario specs of ``sb3_colregs.envs``, whose env needs the World).
"""

from __future__ import annotations

from sb3_colregs._lazy import lazy_getattr

_LAZY = {
    "World": "sb3_colregs.world.world",
    "WorldConfig": "sb3_colregs.world.world",
    "VesselBatch": "sb3_colregs.world.dynamics",
    "VesselParams": "sb3_colregs.world.vessel",
    "VESSEL_CLASSES": "sb3_colregs.world.vessel",
    "get_vessel_class": "sb3_colregs.world.vessel",
    "Chart": "sb3_colregs.world.chart",
    "random_islands": "sb3_colregs.world.islands",
    "CurrentField": "sb3_colregs.world.current",
    "Vortex": "sb3_colregs.world.current",
    "Traffic": "sb3_colregs.world.traffic",
    "BehaviourSpec": "sb3_colregs.world.traffic",
    "HeadingAutopilot": "sb3_colregs.world.autopilot",
    "EnergyMeter": "sb3_colregs.world.energy",
    "Trajectory": "sb3_colregs.world.trajectory",
    "place_on_collision_course": "sb3_colregs.world.encounter_geometry",
}
__all__ = sorted(_LAZY)


__getattr__ = lazy_getattr("sb3_colregs.world", _LAZY)
