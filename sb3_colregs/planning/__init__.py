"""planning subpackage."""

from sb3_colregs.planning.astar import AStar
from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.grid_graph import GridGraph
