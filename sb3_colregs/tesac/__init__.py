"""TESAC: SAC with three-level prioritized replay over a frame-deduplicated window replay buffer.

Import paths are stored in checkpoints; keep them stable.
"""

from sb3_colregs.tesac.buffers import (
    DEFAULT_LEVEL_FLOORS,
    FrameReplayBuffer,
    PrioritizedDictReplayBufferSamples,
    PrioritizedFrameReplayBuffer,
    priority_level,
)
from sb3_colregs.tesac.sum_tree import SumTree
from sb3_colregs.tesac.tesac import TESAC

__all__ = [
    "DEFAULT_LEVEL_FLOORS",
    "TESAC",
    "FrameReplayBuffer",
    "PrioritizedDictReplayBufferSamples",
    "PrioritizedFrameReplayBuffer",
    "SumTree",
    "priority_level",
]
