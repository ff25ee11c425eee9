"""ResidualModel: a gated Δ(s, a) as a generalized force on the actuated joints.

    model = ResidualModel.build("graph", joint_names, members=5)   # the kind's default features
    tau = model.torque(layout, qpos, qvel, ctrl, prev_ctrl)     # numpy (n, J) [N·m], gated
    out = model.predict(layout, qpos, qvel, ctrl, prev_ctrl)    # tau, ungated mean, std, gate
    model.save("residual.pt"); ResidualModel.load("residual.pt")   # torch.load(weights_only=True)

Contract (the design's "Residual model" extension point): `forward(joint, base,
adjacency, torque_scale)` maps features (`transfer.residual.features`) to the torque
τ_residual (n, J) [N·m] that the augmented simulator adds through `qfrc_applied` on each
joint's dof for a whole control step; a zero output leaves the simulation bit-identical,
and the gate (`transfer.residual.gate`) scales it to zero off the training support.

Inside, features are standardized with the training set's mean and std (per joint and
feature for the MLP, per feature for the body-graph model, whose statistics must not
depend on J), the ensemble predicts y (K, n, J), and τ = g · mean_K(y) · out_scale ·
torque_scale: in units of each joint's torque limit, so that the body-graph model carries
to motors of another size. `out_scale` is the std of the training labels in those units.
The file holds a plain dict (format, version, config, state_dict): loading uses
`weights_only=True`, so a residual file cannot run code.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from robots.errors import UserError
from transfer.files import atomic_torch_save
from transfer.residual.features import (
    BASE_DIM,
    DEFAULT_FEATURES,
    JointLayout,
    check_features,
    feature_dim,
    features,
)
from transfer.residual.gate import Gate
from transfer.residual.nets import BodyGraphEnsemble, JointMLPEnsemble

log = logging.getLogger(__name__)

KINDS = ("mlp", "graph")
FORMAT, VERSION = "s2r-residual", 1


class ResidualModel(nn.Module):
    """Standardize, ensemble, gate, scale: features in, τ_residual [N·m] out."""

    joint_mean: torch.Tensor
    joint_std: torch.Tensor
    base_mean: torch.Tensor
    base_std: torch.Tensor
    out_scale: torch.Tensor

    def __init__(self, kind: str, net: JointMLPEnsemble | BodyGraphEnsemble, gate: Gate, joint_names: Sequence[str],
                 feature_names: Sequence[str], config: dict[str, Any]):
        super().__init__()
        self.kind, self.net, self.gate = kind, net, gate
        self.joint_names, self.feature_names = tuple(joint_names), tuple(feature_names)
        self.config = dict(config)
        rows = len(self.joint_names) if kind == "mlp" else 1
        f = feature_dim(self.feature_names)
        self.register_buffer("joint_mean", torch.zeros(rows, f))
        self.register_buffer("joint_std", torch.ones(rows, f))
        self.register_buffer("base_mean", torch.zeros(BASE_DIM))
        self.register_buffer("base_std", torch.ones(BASE_DIM))
        self.register_buffer("out_scale", torch.ones(rows))

    @staticmethod
    def build(kind: str, joint_names: Sequence[str], features: Sequence[str] | None = None,
              hidden: Sequence[int] = (64, 64), members: int = 5, zero_at: float = 2.0,
              **meta: Any) -> ResidualModel:
        """An untrained model; features None: the kind's default (`DEFAULT_FEATURES`); meta is kept in the file."""
        if kind not in KINDS:
            raise UserError(f"residual kind {kind!r}: choose one of {', '.join(KINDS)}")
        names = check_features(DEFAULT_FEATURES[kind] if features is None else features)
        hidden = [int(h) for h in hidden]
        f = feature_dim(names)
        if kind == "mlp":
            net: JointMLPEnsemble | BodyGraphEnsemble = JointMLPEnsemble(len(joint_names), f, BASE_DIM, hidden, int(members))
            dim = len(joint_names) * f + BASE_DIM
        else:
            net = BodyGraphEnsemble(f, BASE_DIM, hidden, int(members))
            dim = 3 * f + BASE_DIM
        config = {"kind": kind, "joint_names": list(joint_names), "features": list(names), "hidden": hidden,
                  "members": int(members), "zero_at": float(zero_at), **meta}
        return ResidualModel(kind, net, Gate(dim, zero_at), joint_names, names, config)

    # --- torch side ------------------------------------------------------------------
    def standardize(self, joint: torch.Tensor, base: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return (joint - self.joint_mean) / self.joint_std, (base - self.base_mean) / self.base_std

    def outputs(self, joint: torch.Tensor, base: torch.Tensor, adjacency: torch.Tensor):
        """Normalized ensemble predictions (K, n, J) and the net inputs, from raw features."""
        zj, zb = self.standardize(joint, base)
        return self.net(zj, zb, adjacency), self.net.inputs(zj, zb, adjacency)

    def forward(self, joint: torch.Tensor, base: torch.Tensor, adjacency: torch.Tensor,
                torque_scale: torch.Tensor) -> torch.Tensor:
        y, x = self.outputs(joint, base, adjacency)
        g = self.gate(x, y.std(0) if y.shape[0] > 1 else torch.zeros_like(y[0]))
        return g * y.mean(0) * self.out_scale * torque_scale

    # --- numpy side ------------------------------------------------------------------
    def check_layout(self, layout: JointLayout) -> None:
        if self.kind == "mlp" and layout.names != self.joint_names:
            raise UserError(f"this mlp residual was fitted on joints {', '.join(self.joint_names)}; the robot has "
                            f"{', '.join(layout.names)}: refit it, or fit kind=graph to carry it across robots")

    @torch.no_grad()
    def predict(self, layout: JointLayout, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray,
                prev_ctrl: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """tau (gated) and mean (ungated) [N·m], std (normalized), gate: (n, J) each."""
        self.check_layout(layout)
        j, b = features(layout, qpos, qvel, ctrl, prev_ctrl, self.feature_names)
        adj = torch.as_tensor(layout.adjacency, dtype=torch.float32)
        y, x = self.outputs(torch.as_tensor(j, dtype=torch.float32), torch.as_tensor(b, dtype=torch.float32), adj)
        std = y.std(0) if y.shape[0] > 1 else torch.zeros_like(y[0])
        g = self.gate(x, std)
        scale = self.out_scale * torch.as_tensor(layout.torque_scale, dtype=torch.float32)
        mean = y.mean(0) * scale
        # exactly +0.0 (MuJoCo's default) where gated off or predicted 0: (-0.0) + 0.0 == +0.0
        tau = torch.where(g > 0, g * mean, torch.zeros_like(mean)) + 0.0
        return {"tau": tau.double().numpy(), "mean": mean.double().numpy(), "std": std.numpy(), "gate": g.numpy()}

    def torque(self, layout: JointLayout, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray,
               prev_ctrl: np.ndarray | None = None) -> np.ndarray:
        return self.predict(layout, qpos, qvel, ctrl, prev_ctrl)["tau"]

    def zero(self) -> ResidualModel:
        """This model with every member's output layer zeroed: τ ≡ 0 (for tests and baselines)."""
        self.net.mlp.zero_output()
        return self

    # --- files -----------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().cpu() for k, v in self.state_dict().items()}
        atomic_torch_save({"format": FORMAT, "version": VERSION, "config": self.config, "state_dict": state}, path)
        return path

    @staticmethod
    def load(path: str | Path) -> ResidualModel:
        path = Path(path)
        if not path.is_file():
            raise UserError(f"residual model {path}: no such file; fit one with `s2r residual fit`")
        try:
            doc = torch.load(path, weights_only=True, map_location="cpu")
        except Exception as err:  # pickle and zip errors vary by torch version
            raise UserError(f"{path}: not a residual model ({type(err).__name__}: {str(err).splitlines()[0]})") from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise UserError(f"{path}: not a residual model of `s2r residual fit` (format {FORMAT!r} missing)")
        cfg = dict(doc["config"])
        model = ResidualModel.build(cfg.pop("kind"), cfg.pop("joint_names"), **cfg)
        model.load_state_dict(doc["state_dict"])
        model.eval()
        return model
