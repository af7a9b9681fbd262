"""Scenario generation: curriculum stages, the 5-ship crossing, the Imazu problems, random encounters, islands.

Layer 3 (``docs/architecture.md``): builds :class:`~sb3_colregs.world.spec.ScenarioSpec` objects from seeded
generators; imports only the world, the COLREGs core and the units below it.
"""

from sb3_colregs.scenarios.encounter_geometry import place_on_collision_course
from sb3_colregs.scenarios.generators import (
    GENERATORS,
    GenerationError,
    crossing,
    dynamic,
    generate,
    random_encounter,
    static,
    water_connected,
)
from sb3_colregs.scenarios.imazu import IMAZU_UNCERTAIN, imazu
from sb3_colregs.scenarios.islands import random_islands

__all__ = [
    "GENERATORS",
    "IMAZU_UNCERTAIN",
    "GenerationError",
    "crossing",
    "dynamic",
    "generate",
    "imazu",
    "place_on_collision_course",
    "random_encounter",
    "random_islands",
    "static",
    "water_connected",
]
