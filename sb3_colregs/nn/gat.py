"""Dense, edge-aware multi-head graph attention over the vessels of one frame.

GAT of Veličković et al. (2018), "Graph Attention Networks", ICLR, with the pairwise edge features
in the attention logits as in Chen et al. (2025), Sec. 3.3.1. Graphs are small (≤ ~32 vessels)
and fully connected, so the layer works on dense padded tensors (no sparse message passing):
``G`` graphs of ``N`` nodes at once, where the caller folds batch and time (``G = B·k``).

Head h of a layer computes, for query i and key j,

    z_j = W_h x_j,    logit_ij = LeakyReLU(a_src·z_i + a_dst·z_j + e_ij·u_h),
    α_ij = softmax_j(logit_ij),    m_i = Σ_j α_ij (z_j + V_h e_ij).

The edge term of the original formulation, ``a_e^T W_e e_ij``, equals ``e_ij · (W_e^T a_e)``, so it
is parametrised directly by ``u_h = W_e^T a_e`` (8 numbers per head) and no d-dimensional embedding
per edge is ever built. The edge value term is linear too, so ``Σ_j α_ij V_h e_ij = V_h Σ_j α_ij e_ij``
costs one (N × 8) product per head. Every node attends to itself (the diagonal is always allowed), so
a padded query row still has one finite logit and the softmax can never yield NaN; padded keys get
−∞. Layer output: ``LayerNorm(x + W_o ELU(concat_h m_i))`` (residual + post-LN).
"""

from __future__ import annotations

import math

import torch as th
from torch import nn
from torch.nn import functional as F

from sb3_colregs.nn.edges import N_EDGE_FEATURES

__all__ = ["EdgeGATLayer", "GATEncoder", "short_softmax"]


class _ShortSoftmax(th.autograd.Function):
    """Softmax over a short last dimension (the N ≤ ~32 keys of a frame).

    ``torch.softmax`` on CPU vectorises along the reduced dimension, which for N = 8 runs ~6× slower
    than these few whole-tensor operations; the backward uses the closed form
    ``y ⊙ (g − Σ_j g_j y_j)``. Every row must hold at least one finite logit (the diagonal here).
    """

    @staticmethod
    def forward(ctx: th.autograd.function.FunctionCtx, logits: th.Tensor) -> th.Tensor:
        e = (logits - logits.amax(dim=-1, keepdim=True)).exp_()
        y = e.div_(e.sum(dim=-1, keepdim=True))
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx: th.autograd.function.FunctionCtx, grad: th.Tensor) -> th.Tensor:
        (y,) = ctx.saved_tensors
        return y * (grad - (grad * y).sum(dim=-1, keepdim=True))


def short_softmax(logits: th.Tensor) -> th.Tensor:
    """Softmax over the last dimension; same values and gradients as ``torch.softmax(logits, -1)``.

    :param logits: (..., N) logits, at least one finite per row (−∞ marks a masked entry).
    :return: (..., N) probabilities.
    """
    return _ShortSoftmax.apply(logits)


class EdgeGATLayer(nn.Module):
    """One dense multi-head GAT layer with edge features in the logits (and optionally the values).

    :param dim: node embedding size (input and output, for the residual).
    :param n_heads: number of attention heads.
    :param head_dim: size of each head's message ``z``.
    :param n_edge_features: edge feature size (8, see ``graph_features.EDGE_FEATURES``).
    :param edge_values: add the linear edge value term ``V_h e_ij`` to the messages.
    :param negative_slope: LeakyReLU slope of the attention logits (0.2 in Veličković et al.).
    :param dropout: dropout on the attention weights and on the layer output.
    """

    def __init__(
        self,
        dim: int,
        n_heads: int,
        head_dim: int,
        n_edge_features: int = N_EDGE_FEATURES,
        edge_values: bool = True,
        negative_slope: float = 0.2,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        self.n_heads, self.head_dim = n_heads, head_dim
        self.negative_slope = negative_slope
        self.proj = nn.Linear(dim, n_heads * head_dim, bias=False)
        self.a_src = nn.Parameter(th.empty(n_heads, head_dim))
        self.a_dst = nn.Parameter(th.empty(n_heads, head_dim))
        self.edge_logit = nn.Parameter(th.empty(n_edge_features, n_heads))
        self.edge_value = nn.Parameter(th.empty(n_heads, n_edge_features, head_dim)) if edge_values else None
        self.out = nn.Linear(n_heads * head_dim, dim)
        self.norm = nn.LayerNorm(dim)
        self.dropout = nn.Dropout(dropout)
        self.attn_dropout = nn.Dropout(dropout)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Glorot initialisation as in the reference GAT implementation."""
        nn.init.xavier_uniform_(self.proj.weight)
        bound = math.sqrt(6.0 / (1 + self.head_dim))
        nn.init.uniform_(self.a_src, -bound, bound)
        nn.init.uniform_(self.a_dst, -bound, bound)
        nn.init.xavier_uniform_(self.edge_logit)
        if self.edge_value is not None:
            nn.init.xavier_uniform_(self.edge_value)

    def forward(
        self,
        x: th.Tensor,
        edges: th.Tensor,
        allowed: th.Tensor,
        return_attention: bool = False,
        n_queries: int | None = None,
    ) -> tuple[th.Tensor, th.Tensor | None]:
        """Attend over the nodes of each graph.

        :param x: (G, N, dim) node embeddings.
        :param edges: (G, N, N, E) edge features, ``[g, i, j]`` = j seen from i.
        :param allowed: (G, 1, N, N) bool, True where query i may attend to key j.
        :param return_attention: also return the attention weights.
        :param n_queries: update only the first ``n_queries`` nodes (all nodes remain keys); None = all.
        :return: (G, Q, dim) new embeddings of the Q updated nodes and, if asked, (G, H, Q, N) attention
            weights.
        """
        g, n, dim = x.shape
        q = n if n_queries is None else n_queries
        h, hd = self.n_heads, self.head_dim
        # a·(W x) = (Wᵀa)·x: the two score vectors ride along in the projection's matmul.
        w = self.proj.weight.view(h, hd, dim)
        w_full = th.cat(
            [self.proj.weight, th.einsum("hd,hdk->hk", self.a_src, w), th.einsum("hd,hdk->hk", self.a_dst, w)]
        )
        # split, not three slices: its backward is one cat, not three zero-filled (G, N, H·hd + 2H) buffers
        z, s_src, s_dst = (x @ w_full.t()).split([h * hd, h, h], dim=-1)
        z = z.reshape(g, n, h, hd).transpose(1, 2)  # (G, H, N, hd)
        s_src = s_src[:, :q].transpose(1, 2)  # (G, H, Q)
        s_dst = s_dst.transpose(1, 2)  # (G, H, N)
        edges = edges[:, :q]
        bias = th.einsum("gije,eh->ghij", edges, self.edge_logit)
        logits = F.leaky_relu(s_src[..., :, None] + s_dst[..., None, :] + bias, self.negative_slope)
        logits = logits.masked_fill(~allowed[:, :, :q], float("-inf"))
        attn = short_softmax(logits)
        weights = self.attn_dropout(attn)
        msg = th.matmul(weights, z)  # (G, H, Q, hd)
        if self.edge_value is not None:
            agg_edges = th.einsum("ghij,gije->ghie", weights, edges)  # (G, H, Q, E)
            msg = msg + th.matmul(agg_edges, self.edge_value)
        msg = msg.transpose(1, 2).reshape(g, q, h * hd)
        out = self.norm(x[:, :q] + self.dropout(self.out(F.elu(msg))))
        return out, (attn if return_attention else None)


class GATEncoder(nn.Module):
    """Stack of :class:`EdgeGATLayer` over the vessels of each frame.

    Padded nodes are zeroed at the input and after every layer, so that whatever they hold can
    never reach a real node (they are also masked as keys).

    :param n_node_features: node feature size F.
    :param hidden: node embedding size.
    :param n_layers: number of GAT layers (2 in the paper).
    :param n_heads: attention heads per layer.
    :param edge_values: use the edge value term in the messages.
    :param dropout: dropout inside the layers.
    """

    def __init__(
        self,
        n_node_features: int,
        hidden: int,
        n_layers: int,
        n_heads: int,
        edge_values: bool = True,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        if hidden % n_heads != 0:
            raise ValueError(f"gat_hidden ({hidden}) must be divisible by gat_heads ({n_heads})")
        self.embed = nn.Linear(n_node_features, hidden)
        self.layers = nn.ModuleList(
            EdgeGATLayer(hidden, n_heads, hidden // n_heads, edge_values=edge_values, dropout=dropout)
            for _ in range(n_layers)
        )

    def forward(
        self,
        nodes: th.Tensor,
        edges: th.Tensor,
        real: th.Tensor,
        record: list[th.Tensor] | None = None,
        own_ship_only: bool = False,
    ) -> th.Tensor:
        """Embed the nodes of every graph.

        :param nodes: (G, N, F) node features (padded rows may hold anything finite or not).
        :param edges: (G, N, N, E) edge features, zero on pairs with a padded vessel.
        :param real: (G, N) bool, True for a real vessel.
        :param record: if a list, the (G, H, N, N) attention weights of each layer are appended.
        :param own_ship_only: the caller reads only row 0: the last layer then updates that row alone
            (same values, ~1/N of that layer's cost). Ignored when recording (full maps are wanted).
        :return: (G, N, hidden) node embeddings, zero on padded rows; (G, 1, hidden) with ``own_ship_only``.
        """
        n = nodes.shape[-2]
        keep = real[..., None]
        eye = th.eye(n, dtype=th.bool, device=nodes.device)
        allowed = real[:, None, None, :] | eye
        x = self.embed(th.where(keep, nodes, th.zeros((), dtype=nodes.dtype, device=nodes.device)))
        x = x * keep
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            n_queries = 1 if own_ship_only and i == last and record is None else None
            x, attn = layer(x, edges, allowed, return_attention=record is not None, n_queries=n_queries)
            x = x * keep[:, : x.shape[1]]
            if record is not None:
                record.append(attn.detach())
        return x[:, :1] if own_ship_only else x
