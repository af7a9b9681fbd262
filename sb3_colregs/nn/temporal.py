"""Temporal encoders over the window of k per-frame tokens (oldest first).

Each encoder maps (B, k, d_model) to one vector per sample of size :attr:`out_dim`:

- :class:`TransformerTemporalEncoder` (default, paper Sec. 3.3.2): sinusoidal positional encoding
  (Vaswani et al. 2017), pre-LN encoder layers (LayerNorm before attention and FFN, plus a final
  LayerNorm: trains without learning-rate warm-up, which matters under an RL loss), full
  bidirectional self-attention over the window; the output is the final-LayerNorm token of the
  most recent frame (the last one), which has attended to every earlier frame (the top layer
  computes only that token).
- :class:`RecurrentTemporalEncoder` (``"lstm"`` / ``"gru"``, paper Table 9): the top layer's hidden
  state after the last frame.
- :class:`MLPTemporalEncoder` (``"mlp"``, paper Table 9): an MLP on the flattened window.
"""

from __future__ import annotations

import math

import torch as th
from torch import nn
from torch.nn import functional as F

__all__ = [
    "MLPTemporalEncoder",
    "RecurrentTemporalEncoder",
    "TransformerTemporalEncoder",
    "sinusoidal_encoding",
]


def sinusoidal_encoding(length: int, dim: int) -> th.Tensor:
    """Sinusoidal positional encoding of Vaswani et al. (2017), Sec. 3.5.

    :param length: number of positions.
    :param dim: encoding size (any positive integer; odd sizes drop the last cosine).
    :return: (length, dim) float32 tensor, PE[p, 2i] = sin(p / 10000^(2i/dim)), PE[p, 2i+1] = cos(...).
    """
    pos = th.arange(length, dtype=th.float64)[:, None]
    freq = th.exp(th.arange(0, dim, 2, dtype=th.float64) * (-math.log(10000.0) / dim))
    pe = th.zeros(length, dim, dtype=th.float64)
    pe[:, 0::2] = th.sin(pos * freq)
    pe[:, 1::2] = th.cos(pos * freq)[:, : dim // 2]
    return pe.float()


class _SelfAttention(nn.Module):
    """Multi-head self-attention; fused kernel on the hot path, explicit softmax when recording."""

    def __init__(self, d_model: int, n_heads: int, dropout: float) -> None:
        super().__init__()
        self.n_heads = n_heads
        self.qkv = nn.Linear(d_model, 3 * d_model)
        self.out = nn.Linear(d_model, d_model)
        self.dropout = dropout

    def forward(self, x: th.Tensor, record: list[th.Tensor] | None, last_only: bool = False) -> th.Tensor:
        """:param x: (B, k, d). :param record: list receiving (B, H, k, k) weights, or None.
        :param last_only: compute the output of the last query only (B, 1, d); keys are all tokens.
        :return: (B, k, d) or (B, 1, d)."""
        b, k, d = x.shape
        q, key, v = self.qkv(x).view(b, k, 3, self.n_heads, d // self.n_heads).permute(2, 0, 3, 1, 4)
        if last_only:
            q = q[:, :, -1:]
        p = self.dropout if self.training else 0.0
        if record is None:
            y = F.scaled_dot_product_attention(q, key, v, dropout_p=p)
        else:
            attn = th.softmax(q @ key.transpose(-1, -2) / math.sqrt(q.shape[-1]), dim=-1)
            record.append(attn.detach())
            y = F.dropout(attn, p) @ v
        return self.out(y.transpose(1, 2).reshape(b, q.shape[2], d))


class _EncoderLayer(nn.Module):
    """Pre-LN Transformer encoder layer: x + MHA(LN(x)), then x + FFN(LN(x))."""

    def __init__(self, d_model: int, n_heads: int, ffn: int, dropout: float) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(d_model)
        self.attn = _SelfAttention(d_model, n_heads, dropout)
        self.norm2 = nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(
            nn.Linear(d_model, ffn), nn.GELU(), nn.Dropout(dropout), nn.Linear(ffn, d_model)
        )
        self.drop = nn.Dropout(dropout)

    def forward(self, x: th.Tensor, record: list[th.Tensor] | None, last_only: bool = False) -> th.Tensor:
        """:param x: (B, k, d). :param record: see :class:`_SelfAttention`.
        :param last_only: return only the last token (B, 1, d), skipping the other tokens' FFN.
        :return: (B, k, d) or (B, 1, d)."""
        y = self.attn(self.norm1(x), record, last_only)
        x = (x[:, -1:] if last_only else x) + self.drop(y)
        return x + self.drop(self.ffn(self.norm2(x)))


class TransformerTemporalEncoder(nn.Module):
    """Transformer encoder over the window; returns the last (most recent) token.

    :param window: number of frames k.
    :param d_model: token size.
    :param n_layers: encoder layers.
    :param n_heads: attention heads (must divide ``d_model``).
    :param ffn: feed-forward hidden size.
    :param dropout: dropout on attention weights, FFN and residual branches.
    """

    def __init__(
        self, window: int, d_model: int, n_layers: int, n_heads: int, ffn: int, dropout: float
    ) -> None:
        super().__init__()
        self.out_dim = d_model
        self.register_buffer("pos_encoding", sinusoidal_encoding(window, d_model), persistent=False)
        self.layers = nn.ModuleList(_EncoderLayer(d_model, n_heads, ffn, dropout) for _ in range(n_layers))
        self.norm = nn.LayerNorm(d_model)

    def forward(self, tokens: th.Tensor, record: list[th.Tensor] | None = None) -> th.Tensor:
        """:param tokens: (B, k, d_model). :param record: list that receives (B, H, k, k) per layer.
        :return: (B, d_model)."""
        x = tokens + self.pos_encoding.to(tokens.dtype)
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            # Only the last token is read out, so the top layer computes that token alone (same
            # result, ~1/k of its cost); when recording, every layer runs in full for (k, k) maps.
            x = layer(x, record, last_only=(i == last and record is None))
        return self.norm(x[:, -1])


class RecurrentTemporalEncoder(nn.Module):
    """LSTM or GRU over the window; returns the top layer's last hidden state.

    :param cell: ``"lstm"`` or ``"gru"``.
    :param d_model: input and hidden size.
    :param n_layers: stacked recurrent layers.
    :param dropout: dropout between stacked layers.
    """

    def __init__(self, cell: str, d_model: int, n_layers: int, dropout: float) -> None:
        super().__init__()
        rnn = {"lstm": nn.LSTM, "gru": nn.GRU}[cell]
        self.rnn = rnn(d_model, d_model, n_layers, batch_first=True, dropout=dropout if n_layers > 1 else 0.0)
        self.out_dim = d_model

    def forward(self, tokens: th.Tensor, record: list[th.Tensor] | None = None) -> th.Tensor:
        """:param tokens: (B, k, d_model). :param record: unused (no attention). :return: (B, d_model)."""
        out, _ = self.rnn(tokens)
        return out[:, -1]


class MLPTemporalEncoder(nn.Module):
    """MLP on the flattened window: (B, k·d_model) → ffn → d_model, ReLU after each layer.

    :param window: number of frames k.
    :param d_model: token size.
    :param ffn: hidden size.
    :param dropout: dropout after the hidden layer.
    """

    def __init__(self, window: int, d_model: int, ffn: int, dropout: float) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Flatten(),
            nn.Linear(window * d_model, ffn),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(ffn, d_model),
            nn.ReLU(),
        )
        self.out_dim = d_model

    def forward(self, tokens: th.Tensor, record: list[th.Tensor] | None = None) -> th.Tensor:
        """:param tokens: (B, k, d_model). :param record: unused (no attention). :return: (B, d_model)."""
        return self.net(tokens)
