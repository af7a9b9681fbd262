"""TE-SAC features extractor: per-frame edge-aware GAT + rule branch, then a temporal encoder.

Chen et al. (2025), Sec. 3.3: for each of the k frames of the observation window,

1. environment branch: a dense edge-aware GAT (:mod:`sb3_colregs.nn.gat`) over the vessels of the
   frame (edge features from :func:`~sb3_colregs.nn.edges.edge_features_torch`); the own ship's
   output embedding (row 0) is the frame's *scene snapshot*. With ``use_gnn=False`` (paper Table 6,
   "no GNN") the snapshot is instead an MLP of a plain per-frame state vector (own-ship node, each
   target's node features and its OS-relative edge features, flattened by slot or mean/max pooled);
2. rule branch: each target's one-hot COLREGs responsibility code, together with its OS-relative
   geometry (the 8 edge features from the own ship to it, so the role is tied to *which* vessel),
   goes through a shared MLP; the per-target embeddings are mean- and max-pooled over the real
   targets (permutation invariant, padding ignored);
3. ego branch: an MLP of the own-ship/path/land vector;
4. fusion: one linear layer maps the concatenation to a d_model token.

The k tokens go through a temporal encoder (:mod:`sb3_colregs.nn.temporal`: Transformer by default,
LSTM / GRU / flattened-MLP for the paper's Table 9 ablation), then a linear + ReLU head gives the
``features_dim`` vector SB3's actor/critic heads consume. Batch and time are folded together for
the per-frame part (B·k graphs at once). Works on any device (nothing is created on a fixed one).

Cost shortcuts, all exact (tests compare them with the full computation): vessel slots after the
last real vessel of the batch are dropped; the last GAT layer updates only the own ship's row and
the last Transformer layer only the newest token, because nothing else is read out. With
``record_attention`` on, everything is computed in full so that complete attention maps exist.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sb3_colregs.envs.graph_features import N_NODE_FEATURES
from sb3_colregs.nn.edges import N_EDGE_FEATURES, edge_features_torch
from sb3_colregs.nn.gat import GATEncoder
from sb3_colregs.nn.temporal import MLPTemporalEncoder, RecurrentTemporalEncoder, TransformerTemporalEncoder

__all__ = ["ENCODERS", "OBS_KEYS", "FrameInputs", "TEFeaturesExtractor"]

#: Temporal encoders accepted by ``encoder=``.
ENCODERS: tuple[str, ...] = ("transformer", "lstm", "gru", "mlp")
#: Keys the observation ``spaces.Dict`` must contain.
OBS_KEYS: tuple[str, ...] = ("nodes", "mask", "rules", "ego")
_NOGNN_AGGREGATIONS = ("flatten", "meanmax")


class FrameInputs(NamedTuple):
    """Weight-free inputs of :meth:`TEFeaturesExtractor.frame_tokens`, leading axes (B, T) = (batch, frames).

    Padded vessel rows are zero in ``nodes`` and ``rule_in``; ``edges`` are zero on every pair with a padded
    vessel. N may be below the space's N_max (trailing padding slots dropped).
    """

    nodes: th.Tensor  #: (B, T, N, F) node features
    real: th.Tensor  #: (B, T, N) bool, True for a real vessel
    edges: th.Tensor  #: (B, T, N, N, 8) edge features
    rule_in: th.Tensor  #: (B, T, N - 1, R) responsibility codes of the targets
    ego: th.Tensor  #: (B, T, F_ego) own-ship/path/land vector

    def frames(self, index: slice) -> FrameInputs:
        """:param index: a slice of the frame axis. :return: these inputs restricted to those frames."""
        return FrameInputs(*(x[:, index] for x in self))


def _masked_mean_max(x: th.Tensor, real: th.Tensor) -> th.Tensor:
    """Mean and max over dim −2 of the rows where ``real``; zeros when no row is real.

    :param x: (G, M, D) per-row values.
    :param real: (G, M) bool.
    :return: (G, 2·D).
    """
    if x.shape[-2] == 0:  # a single-vessel space has no target rows at all
        return x.new_zeros(*x.shape[:-2], 2 * x.shape[-1])
    m = real[..., None]
    count = m.sum(dim=-2).clamp(min=1)
    mean = (x * m).sum(dim=-2) / count
    mx = x.masked_fill(~m, float("-inf")).amax(dim=-2)
    mx = th.where(m.any(dim=-2), mx, th.zeros((), dtype=x.dtype, device=x.device))
    return th.cat([mean, mx], dim=-1)


def _check_int(name: str, value: Any, low: int = 1) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise ValueError(f"{name} must be an int >= {low}, got {value!r}")


class TEFeaturesExtractor(BaseFeaturesExtractor):
    """GAT + Transformer features extractor of TE-SAC for SB3's ``MultiInputPolicy``.

    Use with ``policy_kwargs=dict(features_extractor_class=TEFeaturesExtractor,
    features_extractor_kwargs=dict(...))``. All sizes of the data (k, N_max, F, R, F_ego) are read
    from ``observation_space``.

    :param observation_space: ``spaces.Dict`` with ``nodes`` (k, N, F ≥ 10, first 10 columns as
        ``graph_features.NODE_FEATURES``), ``mask`` (k, N), ``rules`` (k, N, R), ``ego`` (k, F_ego).
    :param features_dim: size of the output vector.
    :param encoder: temporal encoder, one of :data:`ENCODERS`.
    :param use_gnn: False = the "no GNN" ablation (per-frame state vector instead of the GAT).
    :param gat_layers: GAT layers (paper: 2).
    :param gat_hidden: GAT node embedding size (divisible by ``gat_heads``).
    :param gat_heads: GAT attention heads.
    :param gat_out: size of the scene snapshot (own-ship GAT output, or the no-GNN state MLP output).
    :param gat_edge_values: add the linear edge value term to GAT messages.
    :param d_model: temporal token size (also LSTM/GRU hidden size).
    :param n_layers: Transformer / LSTM / GRU layers.
    :param ffn: Transformer feed-forward size (also the hidden size of the "mlp" encoder).
    :param n_heads: Transformer heads (must divide ``d_model``).
    :param dropout: dropout in [0, 1) for GAT and temporal encoder.
    :param rule_dim: size of the per-target rule embedding (pooled output is this size too).
    :param ego_dim: size of the ego embedding.
    :param nognn_aggregation: with ``use_gnn=False``: ``"flatten"`` target slots or ``"meanmax"`` pool.
    :param record_attention: keep the attention weights of each forward pass
        (see :meth:`attention_weights`); off by default to keep the training path lean.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        features_dim: int = 256,
        encoder: str = "transformer",
        use_gnn: bool = True,
        gat_layers: int = 2,
        gat_hidden: int = 64,
        gat_heads: int = 4,
        gat_out: int = 64,
        gat_edge_values: bool = True,
        d_model: int = 64,
        n_layers: int = 2,
        ffn: int = 256,
        n_heads: int = 4,
        dropout: float = 0.0,
        rule_dim: int = 32,
        ego_dim: int = 32,
        nognn_aggregation: str = "flatten",
        record_attention: bool = False,
    ) -> None:
        k, n, f, r, f_ego = self._check_space(observation_space)
        for name, value in (
            ("features_dim", features_dim), ("gat_layers", gat_layers), ("gat_hidden", gat_hidden),
            ("gat_heads", gat_heads), ("gat_out", gat_out), ("d_model", d_model), ("n_layers", n_layers),
            ("ffn", ffn), ("n_heads", n_heads), ("rule_dim", rule_dim), ("ego_dim", ego_dim),
        ):  # fmt: skip
            _check_int(name, value)
        for name, flag in (("use_gnn", use_gnn), ("gat_edge_values", gat_edge_values)):
            if not isinstance(flag, bool):
                raise ValueError(f"{name} must be a bool, got {flag!r}")
        if encoder not in ENCODERS:
            raise ValueError(f"encoder must be one of {ENCODERS}, got {encoder!r}")
        if nognn_aggregation not in _NOGNN_AGGREGATIONS:
            raise ValueError(
                f"nognn_aggregation must be one of {_NOGNN_AGGREGATIONS}, got {nognn_aggregation!r}"
            )
        if d_model % n_heads != 0:
            raise ValueError(f"d_model ({d_model}) must be divisible by n_heads ({n_heads})")
        if gat_hidden % gat_heads != 0:
            raise ValueError(f"gat_hidden ({gat_hidden}) must be divisible by gat_heads ({gat_heads})")
        if not isinstance(dropout, (int, float)) or not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {dropout!r}")
        super().__init__(observation_space, features_dim)
        self.window, self.n_max, self.encoder_name, self.use_gnn = k, n, encoder, bool(use_gnn)
        self.nognn_aggregation = nognn_aggregation
        self.record_attention = bool(record_attention)
        self._attention: dict[str, list[th.Tensor]] = {"spatial": [], "temporal": []}
        # The "flatten" no-GNN state has one fixed slot per vessel, so only it keeps all N_max rows.
        self._trim_padding = self.use_gnn or nognn_aggregation == "meanmax"

        # Environment branch: GAT scene snapshot, or the no-GNN state vector.
        if self.use_gnn:
            self.gat: GATEncoder | None = GATEncoder(
                f, gat_hidden, gat_layers, gat_heads, gat_edge_values, dropout
            )
            self.scene = nn.Sequential(nn.Linear(gat_hidden, gat_out), nn.ReLU())
        else:
            self.gat = None
            per_target = f + N_EDGE_FEATURES
            if nognn_aggregation == "flatten":
                state_dim = f + (n - 1) * (per_target + 1)
                self.scene = nn.Sequential(
                    nn.Linear(state_dim, gat_out), nn.ReLU(), nn.Linear(gat_out, gat_out), nn.ReLU()
                )
            else:
                self.target_embed = nn.Sequential(nn.Linear(per_target, gat_out), nn.ReLU())
                self.scene = nn.Sequential(nn.Linear(f + 2 * gat_out, gat_out), nn.ReLU())
        # Rule branch: per-target (one-hot role, OS-relative geometry) → shared MLP → masked pooling.
        self.rule_embed = nn.Sequential(
            nn.Linear(r + N_EDGE_FEATURES, rule_dim), nn.ReLU(), nn.Linear(rule_dim, rule_dim), nn.ReLU()
        )
        self.rule_pool = nn.Sequential(nn.Linear(2 * rule_dim, rule_dim), nn.ReLU())
        self.ego_embed = nn.Sequential(nn.Linear(f_ego, ego_dim), nn.ReLU())
        self.fuse = nn.Linear(gat_out + rule_dim + ego_dim, d_model)

        if encoder == "transformer":
            self.temporal: nn.Module = TransformerTemporalEncoder(k, d_model, n_layers, n_heads, ffn, dropout)
        elif encoder in ("lstm", "gru"):
            self.temporal = RecurrentTemporalEncoder(encoder, d_model, n_layers, dropout)
        else:
            self.temporal = MLPTemporalEncoder(k, d_model, ffn, dropout)
        self.head = nn.Sequential(nn.Linear(d_model, features_dim), nn.ReLU())

    @staticmethod
    def _check_space(space: spaces.Space) -> tuple[int, int, int, int, int]:
        """Validate the observation space; return (k, N_max, F, R, F_ego)."""
        if not isinstance(space, spaces.Dict):
            raise ValueError(f"observation_space must be a spaces.Dict with keys {OBS_KEYS}, got {space!r}")
        missing = [key for key in OBS_KEYS if key not in space.spaces]
        if missing:
            raise ValueError(f"observation_space is missing keys {missing} (needs {OBS_KEYS})")
        for key in OBS_KEYS:
            if not isinstance(space[key], spaces.Box):
                raise ValueError(f"observation_space[{key!r}] must be a Box, got {space[key]!r}")
        nodes, mask, rules, ego = (space[key].shape for key in OBS_KEYS)
        if len(nodes) != 3 or nodes[2] < N_NODE_FEATURES:
            raise ValueError(
                f"observation_space['nodes'] must be (k, N_max, F >= {N_NODE_FEATURES}), got {nodes}"
            )
        k, n, f = nodes
        if n < 1:
            raise ValueError(f"observation_space['nodes'] needs N_max >= 1, got {nodes}")
        if mask != (k, n):
            raise ValueError(f"observation_space['mask'] must be {(k, n)}, got {mask}")
        if len(rules) != 3 or rules[:2] != (k, n) or rules[2] < 1:
            raise ValueError(f"observation_space['rules'] must be ({k}, {n}, R >= 1), got {rules}")
        if len(ego) != 2 or ego[0] != k or ego[1] < 1:
            raise ValueError(f"observation_space['ego'] must be ({k}, F_ego >= 1), got {ego}")
        return k, n, f, rules[2], ego[1]

    def attention_weights(self) -> dict[str, list[th.Tensor]]:
        """Attention weights of the last forward pass made with ``record_attention`` on.

        :return: ``{"spatial": [(B, k, H, N, N) per GAT layer], "temporal": [(B, H, k, k) per
            Transformer layer]}``; ``[i, j]`` is the weight query i gives key j (rows sum to 1).
            Lists are empty for parts that have no attention (no GNN, LSTM/GRU/MLP encoders).
        :raises RuntimeError: if no forward pass has been recorded.
        """
        if not self._attention["spatial"] and not self._attention["temporal"]:
            raise RuntimeError(
                "no attention recorded: set extractor.record_attention = True and run a forward pass"
                " (a Transformer encoder or use_gnn=True is needed)"
            )
        return {key: list(value) for key, value in self._attention.items()}

    def prepare(self, observations: dict[str, th.Tensor]) -> FrameInputs:
        """The parameter-free part of the pass: masked nodes, edge features, rule inputs, per frame.

        Nothing here depends on the weights, so one result can feed several extractors (actor, critic,
        target critic) and, prepared on the k + 1 distinct frames of an ``(obs, next_obs)`` window pair,
        both windows (:meth:`FrameInputs.frames`). Vessel slots after the last real vessel of the whole
        input are dropped (see :meth:`forward`).

        :param observations: batched Dict observation (after SB3's ``preprocess_obs``), any window length T.
        :return: the frame inputs, leading axes (B, T).
        """
        nodes, mask, rules, ego = (observations[key] for key in OBS_KEYS)
        b, t, n = nodes.shape[:3]
        real = mask > 0.5
        if self._trim_padding and not self.record_attention:
            # Padded rows contribute exact zeros, so vessel slots after the last real one in the whole
            # batch are dropped (the env lists targets first, padding last): at N_max = 8 with 2 targets
            # this is most of the GAT's work. Costs one host sync on CUDA.
            used = real.reshape(b * t, n).any(dim=0).nonzero()
            n_used = int(used.max()) + 1 if used.numel() else 1
            if n_used < n:
                n, nodes, real, rules = n_used, nodes[:, :, :n_used], real[:, :, :n_used], rules[:, :, :n_used]
        zero = th.zeros((), dtype=nodes.dtype, device=nodes.device)
        nodes = th.where(real[..., None], nodes, zero)
        edges = edge_features_torch(nodes, real, nodes_masked=True)  # (B, T, N, N, 8)
        rule_in = th.where(real[..., 1:, None], rules[..., 1:, :], zero)
        return FrameInputs(nodes, real, edges, rule_in, ego)

    def frame_tokens(self, inputs: FrameInputs, spatial: list[th.Tensor] | None = None) -> th.Tensor:
        """Per-frame part of the pass: environment, rule and ego branches fused into one token per frame.

        :param inputs: from :meth:`prepare` (possibly a :meth:`FrameInputs.frames` slice).
        :param spatial: if a list, receives the GAT attention weights (G, H, N, N) of each layer.
        :return: (B, T, d_model) tokens.
        """
        b, t, n, f = inputs.nodes.shape
        g = b * t
        nodes = inputs.nodes.reshape(g, n, f)
        real = inputs.real.reshape(g, n)
        edges = inputs.edges.reshape(g, n, n, -1)
        os_edges = edges[:, 0, 1:]  # (G, N-1, 8): each target seen from the own ship
        targets = real[:, 1:]
        if self.gat is not None:
            scene = self.scene(self.gat(nodes, edges, real, spatial, own_ship_only=True)[:, 0])
        elif self.nognn_aggregation == "flatten":
            per_target = th.cat([nodes[:, 1:], os_edges, targets[..., None].to(nodes.dtype)], dim=-1)
            scene = self.scene(th.cat([nodes[:, 0], per_target.reshape(g, -1)], dim=-1))
        else:
            emb = self.target_embed(th.cat([nodes[:, 1:], os_edges], dim=-1))
            scene = self.scene(th.cat([nodes[:, 0], _masked_mean_max(emb, targets)], dim=-1))

        rule_in = inputs.rule_in.reshape(g, n - 1, inputs.rule_in.shape[-1])
        rule_emb = self.rule_embed(th.cat([rule_in, os_edges], dim=-1))
        rule_vec = self.rule_pool(_masked_mean_max(rule_emb, targets))
        tokens = self.fuse(th.cat([scene, rule_vec, self.ego_embed(inputs.ego.reshape(g, -1))], dim=-1))
        return tokens.view(b, t, -1)

    def encode_tokens(self, tokens: th.Tensor, temporal: list[th.Tensor] | None = None) -> th.Tensor:
        """Temporal part of the pass: the window of k tokens to the features vector.

        :param tokens: (B, k, d_model) from :meth:`frame_tokens`, oldest first.
        :param temporal: if a list, receives the temporal attention weights of each layer.
        :return: (B, features_dim) features.
        """
        return self.head(self.temporal(tokens, temporal))

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        """:meth:`prepare`, then :meth:`frame_tokens`, then :meth:`encode_tokens`.

        :param observations: batched Dict observation (after SB3's ``preprocess_obs``).
        :return: (B, features_dim) features."""
        b, k = observations["nodes"].shape[:2]
        spatial: list[th.Tensor] | None = [] if self.record_attention else None
        temporal: list[th.Tensor] | None = [] if self.record_attention else None
        out = self.encode_tokens(self.frame_tokens(self.prepare(observations), spatial), temporal)
        if spatial is not None and temporal is not None:
            self._attention = {
                "spatial": [a.view(b, k, *a.shape[1:]) for a in spatial],
                "temporal": temporal,
            }
        return out
