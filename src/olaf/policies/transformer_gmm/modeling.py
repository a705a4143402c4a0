from __future__ import annotations

import torch
from torch import nn

from olaf.policies.base import BCPolicy
from olaf.policies.transformer_gmm.configuration import TransformerGMMConfig


class CausalTransformer(nn.Module):
    """Embed each step, add a learned position embedding, causal self-attention, last token."""

    def __init__(self, in_dim: int, config: TransformerGMMConfig) -> None:
        super().__init__()
        self.embed = nn.Linear(in_dim, config.embed_dim)
        self.position = nn.Parameter(torch.zeros(1, config.context, config.embed_dim))
        self.embed_dropout = nn.Dropout(config.dropout)
        layer = nn.TransformerEncoderLayer(
            d_model=config.embed_dim, nhead=config.num_heads, dim_feedforward=4 * config.embed_dim,
            dropout=config.dropout, activation=config.activation, batch_first=True, norm_first=True,
        )
        self.blocks = nn.TransformerEncoder(layer, config.num_layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(config.embed_dim)
        nn.init.normal_(self.position, std=0.02)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        t = x.shape[1]
        h = self.embed_dropout(self.embed(x) + self.position[:, -t:])
        mask = nn.Transformer.generate_square_subsequent_mask(t, device=x.device)
        return self.norm(self.blocks(h, mask=mask, is_causal=True))[:, -1]


class TransformerGMMPolicy(BCPolicy):
    name = "transformer-gmm"
    config: TransformerGMMConfig

    def build_backbone(self, in_dim: int) -> tuple[nn.Module, int]:
        return CausalTransformer(in_dim, self.config), self.config.embed_dim
