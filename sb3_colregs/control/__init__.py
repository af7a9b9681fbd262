"""Local controllers behind one Controller interface: D* Lite + ORCA, D* Lite + DWA, the rule-based COLREGs expert
(role-aware stack + SB-MPC) and SB3 models, and the safety fallback that hands any of them over to the expert when the
sensing fails.

Layer 9 (``docs/architecture.md``). The solvers behind the classical controllers (``control.orca``'s
``solve_orca`` / ``orca_velocities``, ``control.dwa.DWAPlanner``, ``control.sbmpc.ScenarioMPC``) are importable
from their modules; only the controllers and the factory are exported here.
"""

from sb3_colregs.control.base import ClassicalController, Controller, SB3Controller
from sb3_colregs.control.colregs_expert import ColregsExpert, ColregsExpertConfig
from sb3_colregs.control.dwa import DWAConfig, DWAController
from sb3_colregs.control.factory import CLASSICAL_KINDS, KINDS, LEARNED_KINDS, load_controller
from sb3_colregs.control.fallback import FallbackConfig, HoldCourse, SafetyFallback
from sb3_colregs.control.orca_controller import ORCAConfig, ORCAController

__all__ = [
    "CLASSICAL_KINDS",
    "KINDS",
    "LEARNED_KINDS",
    "ClassicalController",
    "ColregsExpert",
    "ColregsExpertConfig",
    "Controller",
    "DWAConfig",
    "DWAController",
    "FallbackConfig",
    "HoldCourse",
    "ORCAConfig",
    "ORCAController",
    "SB3Controller",
    "SafetyFallback",
    "load_controller",
]
