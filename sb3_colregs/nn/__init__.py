"""TE-SAC neural networks: edge-aware GAT, temporal encoders and the SB3 features extractor."""

from sb3_colregs.nn.edges import edge_features_torch
from sb3_colregs.nn.extractor import ENCODERS, TEFeaturesExtractor
from sb3_colregs.nn.gat import EdgeGATLayer, GATEncoder
from sb3_colregs.nn.policies import SharedEncoderPolicy
from sb3_colregs.nn.presets import PRESETS, get_preset, sac_kwargs
from sb3_colregs.nn.temporal import (
    MLPTemporalEncoder,
    RecurrentTemporalEncoder,
    TransformerTemporalEncoder,
    sinusoidal_encoding,
)

__all__ = [
    "ENCODERS",
    "PRESETS",
    "EdgeGATLayer",
    "GATEncoder",
    "MLPTemporalEncoder",
    "RecurrentTemporalEncoder",
    "SharedEncoderPolicy",
    "TEFeaturesExtractor",
    "TransformerTemporalEncoder",
    "edge_features_torch",
    "get_preset",
    "sac_kwargs",
    "sinusoidal_encoding",
]
