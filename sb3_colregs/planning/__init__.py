"""planning subpackage."""

from sb3_colregs.planning.astar import AStar as AStar
from sb3_colregs.planning.coordinator import Coordinator, CoordinatorConfig, Guidance, UnreachableGoalError
from sb3_colregs.planning.dstar_lite import DStarLite as DStarLite
from sb3_colregs.planning.ekf import MultiTargetTracker, TargetEKF, radar_measurement_covariance
from sb3_colregs.planning.grid_graph import GridGraph as GridGraph
from sb3_colregs.planning.obstacle_costs import ObstacleCostLayer, obstacle_multipliers, predicted_obstacle_costs
from sb3_colregs.planning.smoothing import SmoothingInfo, curvature, smooth_path
from sb3_colregs.planning.two_level import TwoLevelConfig as TwoLevelConfig
from sb3_colregs.planning.two_level import TwoLevelPlanner as TwoLevelPlanner
