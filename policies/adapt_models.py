"""Teacher and student models for RMA-style adaptation, loaded by rsl_rl's `class_name`.

    actor:   {class_name: "policies.adapt_models:TeacherModel", latent_dim: 8, encoder_dims: [64, 32], ...}
    student: {class_name: "policies.adapt_models:StudentModel", history_len: 50, conv: [[32, 8, 4], ...], ...}
    z = teacher.context(obs)                 # (n, latent_dim) from obs["privileged"]
    z_hat, mu, log_std = student.adapt(obs)  # from obs["history"] only

As in RMA (Kumar et al. 2021): the teacher is rsl_rl's `MLPModel` whose input is the
normalized proprioception (`policy` group) concatenated with a latent z = encoder(true
Params), the encoder an MLP over the `privileged` group (`transfer.privileged`).
The student has the same MLP head, normalizer and encoder, copied from the teacher and
frozen (`adopt`), and an adaptation module over the `history` group: each of the
`history_len` policy observations is normalized by the teacher's normalizer, embedded
by a 2-layer MLP, and a stack of 1-D convolutions over time (`conv`: [channels, kernel,
stride] per layer) ends in two linear heads: the latent estimate ẑ and the online
estimator's Gaussian over the privileged vector itself (mean μ, log standard deviation).
`context: latent` feeds ẑ to the head (RMA); `context: params` feeds encoder(μ), so
the estimator is the policy's context.

The student reads only `policy` and `history`: proprioception and past actions (and, for
a perceptive policy, the current height scan in `policy`), so the deployed student needs
nothing a real robot lacks. A history entry may be the leading part of the policy
observation: with a height scan the env keeps only the proprioception in the history
(the scan is the current one, not 50 of them), and each entry is normalized by those
entries of the teacher's normalizer. Export to ONNX or
TorchScript is not supported for these models (`as_jit`/`as_onnx` raise).
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP
from tensordict import TensorDict

from robots.errors import UserError

LOG_STD_RANGE = (-5.0, 1.0)
"""Bounds of the estimator's log standard deviation (normalized units)."""


class _ContextModel(MLPModel):
    """rsl_rl's MLPModel over normalized proprioception ⊕ a context of `latent_dim`.

    Contract for subclasses: `context(obs) -> (n, latent_dim)` from `obs[context_group]`.
    """

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 hidden_dims=(256, 256, 256), activation: str = "elu", obs_normalization: bool = False,
                 distribution_cfg: dict | None = None, latent_dim: int = 8, context_group: str = "privileged"):
        self.context_group = context_group
        self.latent_dim = int(latent_dim)
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims=hidden_dims, activation=activation,
                         obs_normalization=obs_normalization, distribution_cfg=distribution_cfg)

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        groups = list(obs_groups[obs_set])
        if self.context_group not in groups or self.context_group not in obs.keys():
            raise ValueError(f"{type(self).__name__}: obs_groups[{obs_set!r}] = {groups} and the env's groups "
                             f"{sorted(obs.keys())} must both contain the context group {self.context_group!r}")
        self.context_dim = int(obs[self.context_group].shape[-1])
        proprio = [g for g in groups if g != self.context_group]
        return proprio, sum(int(obs[g].shape[-1]) for g in proprio)

    def _get_latent_dim(self) -> int:
        return self.obs_dim + self.latent_dim

    def context(self, obs: TensorDict) -> torch.Tensor:
        raise NotImplementedError

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        return torch.cat([super().get_latent(obs, masks, hidden_state), self.context(obs)], dim=-1)

    @property
    def output_std(self) -> torch.Tensor:
        return self.distribution.std if self.distribution is not None else torch.zeros(1)

    def as_jit(self) -> nn.Module:
        raise UserError(f"{type(self).__name__} cannot be exported yet; deploy it with PolicyController")

    def as_onnx(self) -> nn.Module:
        raise UserError(f"{type(self).__name__} cannot be exported yet; deploy it with PolicyController")


class TeacherModel(_ContextModel):
    """The privileged teacher: z = encoder(obs['privileged']) (see module docstring).

    Given observations without the privileged group, it assumes the nominal robot: its
    `nominal_context` buffer (the privileged vector of the nominal Params, set by the
    training entry) stands in, so rsl_rl-side checks that feed only `policy` still run.
    """

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 hidden_dims=(256, 256, 256), activation: str = "elu", obs_normalization: bool = False,
                 distribution_cfg: dict | None = None, latent_dim: int = 8, encoder_dims=(64, 32),
                 context_group: str = "privileged"):
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims=hidden_dims, activation=activation,
                         obs_normalization=obs_normalization, distribution_cfg=distribution_cfg,
                         latent_dim=latent_dim, context_group=context_group)
        self.encoder = MLP(self.context_dim, self.latent_dim, list(encoder_dims), activation)
        self.register_buffer("nominal_context", torch.zeros(self.context_dim))

    def context(self, obs: TensorDict) -> torch.Tensor:
        if self.context_group in obs.keys():
            return self.encoder(obs[self.context_group])
        # the nominal robot (the training loop's flat-ground check feeds `policy` only)
        return self.encoder(self.nominal_context.expand(obs.batch_size[0], -1))


class StudentModel(_ContextModel):
    """The deployable student: ẑ from obs['history'] (see module docstring).

    `adopt(teacher)` copies and freezes the teacher's normalizer, head and encoder; the
    adaptation module is all that phase 2 trains.
    """

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 hidden_dims=(256, 256, 256), activation: str = "elu", obs_normalization: bool = False,
                 distribution_cfg: dict | None = None, latent_dim: int = 8, encoder_dims=(64, 32),
                 history_len: int = 50, embed_dims=(32, 32), conv=((32, 8, 4), (32, 5, 1), (32, 5, 1)),
                 context: str = "latent", context_group: str = "history", privileged_group: str = "privileged"):
        if context not in ("latent", "params"):
            raise ValueError(f"StudentModel: context={context!r}; use latent (RMA) or params (the estimator's mean)")
        if privileged_group not in obs.keys():
            raise ValueError(f"StudentModel needs the env's {privileged_group!r} group to size the estimator "
                             f"(its targets); the env has {sorted(obs.keys())}")
        self.context_mode = context
        self.history_len = int(history_len)
        self.param_dim = int(obs[privileged_group].shape[-1])
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims=hidden_dims, activation=activation,
                         obs_normalization=obs_normalization, distribution_cfg=distribution_cfg,
                         latent_dim=latent_dim, context_group=context_group)
        self.step_dim = self.context_dim // max(self.history_len, 1)
        if self.step_dim * self.history_len != self.context_dim or not 0 < self.step_dim <= self.obs_dim:
            raise ValueError(f"StudentModel: history of width {self.context_dim} is not history_len "
                             f"{self.history_len} x (at most) the policy observation's {self.obs_dim}")
        self.encoder = MLP(self.param_dim, self.latent_dim, list(encoder_dims), activation)
        self.embed = MLP(self.step_dim, embed_dims[-1], list(embed_dims[:-1]) or [embed_dims[-1]], activation,
                         last_activation=activation)
        layers: list[nn.Module] = []
        channels = embed_dims[-1]
        for out, kernel, stride in conv:
            layers += [nn.Conv1d(channels, out, kernel, stride), resolve_activation(activation)]
            channels = out
        self.temporal = nn.Sequential(*layers, nn.Flatten())
        with torch.no_grad():
            flat = self.temporal(torch.zeros(1, embed_dims[-1], self.history_len)).shape[-1]
        self.latent_head = nn.Linear(flat, self.latent_dim)
        self.param_head = nn.Linear(flat, 2 * self.param_dim)
        for module in (self.obs_normalizer, self.mlp, self.encoder):
            module.requires_grad_(False)

    def adopt(self, teacher: TeacherModel) -> None:
        """Copy the teacher's normalizer, MLP head and encoder (frozen)."""
        for name in ("obs_normalizer", "mlp", "encoder"):
            getattr(self, name).load_state_dict(getattr(teacher, name).state_dict())

    def adapt(self, obs: TensorDict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(ẑ (n, latent_dim), μ (n, P), log σ (n, P)) from the history alone."""
        h = obs[self.context_group]
        n = h.shape[0]
        steps = h.reshape(n * self.history_len, self.step_dim)
        if self.step_dim == self.obs_dim:
            steps = self.obs_normalizer(steps)
        else:  # the proprioceptive head of the policy observation: those entries of the normalizer
            norm = self.obs_normalizer
            steps = (steps - norm._mean[:, : self.step_dim]) / (norm._std[:, : self.step_dim] + norm.eps)
        e = self.embed(steps).reshape(n, self.history_len, -1).transpose(1, 2)  # (n, channels, time)
        feat = self.temporal(e)
        mu, log_std = self.param_head(feat).chunk(2, dim=-1)
        return self.latent_head(feat), mu, log_std.clamp(*LOG_STD_RANGE)

    def estimate(self, obs: TensorDict) -> tuple[torch.Tensor, torch.Tensor]:
        """The online estimator: (mean, std) of the privileged vector, (n, P) each."""
        _, mu, log_std = self.adapt(obs)
        return mu, log_std.exp()

    def context(self, obs: TensorDict) -> torch.Tensor:
        z_hat, mu, _ = self.adapt(obs)
        return z_hat if self.context_mode == "latent" else self.encoder(mu)

    def update_normalization(self, obs: TensorDict) -> None:
        """No-op: the normalizer is the teacher's, frozen."""


def resolve_activation(name: str) -> nn.Module:
    from rsl_rl.utils import resolve_nn_activation

    return resolve_nn_activation(name)
