"""The two networks of Δ: an MLP ensemble over all joints, and a shared per-joint module.

    net = JointMLPEnsemble(joints=12, joint_dim=5, base_dim=9, hidden=(64, 64), members=5)
    net = BodyGraphEnsemble(joint_dim=5, base_dim=9, hidden=(64, 64), members=5)
    y = net(joint, base, adjacency)        # (n, J, F), (n, B), (J, J) -> (K, n, J)

Both take normalized features (`transfer.residual.features`, standardized by the
`ResidualModel` that holds them) and return one normalized torque per joint for each of
the K ensemble members. The members are trained together as batched matrix products
(`Ensemble`), each on its own minibatches, so their disagreement measures what the data
do not determine.

- `JointMLPEnsemble` sees every joint's features and the base's at once (J·F + B inputs,
  J outputs): it can learn couplings between joints, but only for the joint count and
  order it was trained on.
- `BodyGraphEnsemble` applies one small MLP to every joint: its input is the joint's own
  features, the mean of its neighbours' in the body graph (adjacency from
  `JointLayout`), the mean over all joints, and the base features (3F + B inputs, 1
  output). Nothing in it depends
  on J, so it runs unchanged on a robot with another joint count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn


class Ensemble(nn.Module):
    """K independent MLPs as batched matmuls: (K, n, in) or (n, in) -> (K, n, out)."""

    def __init__(self, in_dim: int, out_dim: int, hidden: Sequence[int], members: int):
        super().__init__()
        dims = [in_dim, *hidden, out_dim]
        self.members = members
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for a, b in zip(dims[:-1], dims[1:]):
            bound = 1.0 / math.sqrt(a)  # nn.Linear's default initialization, per member
            self.weights.append(nn.Parameter(torch.empty(members, a, b).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(members, 1, b).uniform_(-bound, bound)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = x if x.dim() == 3 else x.expand(self.members, *x.shape)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = torch.nn.functional.silu(h)
        return h

    def zero_output(self) -> None:
        """Make every member predict exactly 0 (last layer's weights and biases)."""
        with torch.no_grad():
            self.weights[-1].zero_()
            self.biases[-1].zero_()


class JointMLPEnsemble(nn.Module):
    """All joints' and the base's features in, a torque per joint out (fixed J)."""

    def __init__(self, joints: int, joint_dim: int, base_dim: int, hidden: Sequence[int], members: int):
        super().__init__()
        self.joints, self.joint_dim, self.base_dim = joints, joint_dim, base_dim
        self.mlp = Ensemble(joints * joint_dim + base_dim, joints, hidden, members)

    def inputs(self, joint: torch.Tensor, base: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        """(..., n, J·F + B): the vector the MLP (and the gate) sees."""
        return torch.cat([joint.flatten(-2), base], dim=-1)

    def forward(self, joint: torch.Tensor, base: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        return self.mlp(self.inputs(joint, base, adjacency))


class BodyGraphEnsemble(nn.Module):
    """One MLP shared by every joint: own, neighbours' and base features in (any J)."""

    def __init__(self, joint_dim: int, base_dim: int, hidden: Sequence[int], members: int):
        super().__init__()
        self.joint_dim, self.base_dim = joint_dim, base_dim
        self.mlp = Ensemble(3 * joint_dim + base_dim, 1, hidden, members)

    def inputs(self, joint: torch.Tensor, base: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        """(..., n, J, 3F + B): each joint's input row."""
        neighbours = adjacency @ joint  # (..., n, J, F): mean over graph neighbours
        body = joint.mean(-2, keepdim=True).expand_as(joint)  # the whole body's mean: a readout for any J
        shape = (*joint.shape[:-1], base.shape[-1])
        return torch.cat([joint, neighbours, body, base.unsqueeze(-2).expand(shape)], dim=-1)

    def forward(self, joint: torch.Tensor, base: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        x = self.inputs(joint, base, adjacency)
        rows = x.reshape(*x.shape[:-3], -1, x.shape[-1])  # (..., n·J, in)
        y = self.mlp(rows)  # (K, n·J, 1)
        return y.reshape(y.shape[0], *x.shape[-3:-1])
