"""Global planning: enhanced D* Lite, A* baseline, EKF target prediction, smoothing, global–local coordination."""

from sb3_colregs.planning.astar import AStar
from sb3_colregs.planning.coordinator import Coordinator, CoordinatorConfig, Guidance, UnreachableGoalError
from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.ekf import MultiTargetTracker, TargetEKF, radar_measurement_covariance
from sb3_colregs.planning.grid_graph import GridGraph
from sb3_colregs.planning.obstacle_costs import ObstacleCostLayer, obstacle_multipliers, predicted_obstacle_costs
from sb3_colregs.planning.smoothing import SmoothingInfo, curvature, smooth_path
from sb3_colregs.planning.two_level import TwoLevelConfig, TwoLevelPlanner

__all__ = [
    "AStar",
    "Coordinator",
    "CoordinatorConfig",
    "DStarLite",
    "GridGraph",
    "Guidance",
    "MultiTargetTracker",
    "ObstacleCostLayer",
    "SmoothingInfo",
    "TargetEKF",
    "TwoLevelConfig",
    "TwoLevelPlanner",
    "UnreachableGoalError",
    "curvature",
    "obstacle_multipliers",
    "predicted_obstacle_costs",
    "radar_measurement_covariance",
    "smooth_path",
]
