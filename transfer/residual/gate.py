"""The gate: scale the residual to zero where its inputs leave the training support.

    gate = Gate.fit(train_x, val_x, val_std, quantile=0.99, zero_at=2.0)
    g = gate(x, std)          # x: net inputs (n, D) or (n, J, D); std: (n, J) -> g (n, J) in [0, 1]

An unconstrained learned Δ does not fall back to physics outside its data, so the
residual a model applies is g·Δ with g the product of two smooth fall-offs:

- distance: d = sqrt((x − μ)ᵀ Σ⁻¹ (x − μ) / D), the Mahalanobis distance of the net's
  input to the training inputs (μ, Σ from the training set, Σ with a small ridge),
  per sample for the MLP (one input vector) and per joint for the body-graph model;
- disagreement: the ensemble's standard deviation of the (normalized) prediction.

Each threshold is the `quantile` (default 99th percentile) of that statistic on the
validation set, so about 1 % of in-support validation inputs are gated at all. With
r = statistic / threshold, the fall-off is 1 for r ≤ 1, (1 + cos π(r − 1)/(zero_at − 1))/2
between, and exactly 0 for r ≥ `zero_at`: far from the data the correction is exactly
zero and the simulation is the physics, bit for bit (the hook writes +0.0).
"""

from __future__ import annotations

import math

import torch
from torch import nn


def falloff(r: torch.Tensor, zero_at: float) -> torch.Tensor:
    """1 for r <= 1, a half cosine down to exactly 0 at r >= zero_at."""
    s = ((r - 1.0) / (zero_at - 1.0)).clamp(0.0, 1.0)
    return torch.where(s >= 1.0, torch.zeros_like(s), 0.5 * (1.0 + torch.cos(math.pi * s)))


class Gate(nn.Module):
    """Distance and disagreement fall-offs with thresholds chosen on validation data."""

    mean: torch.Tensor
    precision: torch.Tensor
    distance_threshold: torch.Tensor
    std_threshold: torch.Tensor

    def __init__(self, dim: int, zero_at: float = 2.0):
        super().__init__()
        if zero_at <= 1.0:
            raise ValueError(f"gate zero_at={zero_at}: must be > 1 (a multiple of the threshold)")
        self.zero_at = float(zero_at)
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("precision", torch.eye(dim))
        self.register_buffer("distance_threshold", torch.tensor(math.inf))
        self.register_buffer("std_threshold", torch.tensor(math.inf))

    def distance(self, x: torch.Tensor) -> torch.Tensor:
        """RMS-normalized Mahalanobis distance of each input row (x (..., D) -> (...))."""
        z = x - self.mean
        return torch.sqrt(((z @ self.precision) * z).sum(-1).clamp_min(0.0) / z.shape[-1])

    def forward(self, x: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
        d = self.distance(x)
        if d.dim() < std.dim():  # one input vector per sample: the same gate for every joint
            d = d.unsqueeze(-1)
        g_d = falloff(d / self.distance_threshold, self.zero_at)
        g_s = falloff(std / self.std_threshold.clamp_min(1e-12), self.zero_at)
        return (g_d * g_s).expand_as(std)

    @torch.no_grad()
    def calibrate(self, train_x: torch.Tensor, val_x: torch.Tensor, val_std: torch.Tensor,
                  quantile: float = 0.99, ridge: float = 1e-3) -> None:
        """Support from train_x (rows (M, D)); thresholds: quantiles on val_x and val_std."""
        x = train_x.reshape(-1, train_x.shape[-1]).double()
        mean = x.mean(0)
        cov = torch.cov((x - mean).T).reshape(x.shape[1], x.shape[1])
        cov = cov + ridge * torch.eye(len(mean), dtype=cov.dtype) * max(float(cov.diagonal().mean()), 1e-12)
        self.mean.copy_(mean.float())
        self.precision.copy_(torch.linalg.inv(cov).float())
        d = self.distance(val_x).flatten()
        self.distance_threshold.copy_(torch.quantile(d, quantile))
        self.std_threshold.copy_(torch.quantile(val_std.flatten().float(), quantile).clamp_min(1e-12))
