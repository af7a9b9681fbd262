"""Classical local controllers (D* Lite + ORCA, D* Lite + DWA) and SB3 models behind one Controller interface."""

from sb3_colregs.control.base import (
    CLASSICAL_KINDS,
    KINDS,
    LEARNED_KINDS,
    ClassicalController,
    Controller,
    SB3Controller,
    load_controller,
)
from sb3_colregs.control.dwa import DWAConfig, DWAController, DWAPlan, DWAPlanner
from sb3_colregs.control.orca import orca_lines, orca_velocities, solve_orca
from sb3_colregs.control.orca_controller import ORCAConfig, ORCAController
from sb3_colregs.control.steering import HeadingController, lookahead_point

__all__ = [
    "CLASSICAL_KINDS",
    "KINDS",
    "LEARNED_KINDS",
    "ClassicalController",
    "Controller",
    "DWAConfig",
    "DWAController",
    "DWAPlan",
    "DWAPlanner",
    "HeadingController",
    "ORCAConfig",
    "ORCAController",
    "SB3Controller",
    "load_controller",
    "lookahead_point",
    "orca_lines",
    "orca_velocities",
    "solve_orca",
]
