"""Phase 2 of RMA as an rsl_rl algorithm: regress the teacher's latent on the student's rollouts.

    algorithm: {class_name: "policies.adapt_algorithm:LatentRegression", learning_rate: 1e-3, ...}
    runner = DistillationRunner(env, cfg)          # rsl_rl's own runner, used as is
    runner.load(teacher_checkpoint)                # loads the teacher; the student adopts its head
    runner.learn(iterations)

A subclass of rsl_rl's `Distillation`, so rsl_rl's `DistillationRunner` collects the
rollouts: the student acts (with its own ẑ, as in RMA's phase 2, so it is trained on the
states it visits), the teacher is evaluated alongside. `update` replaces behaviour
cloning by the adaptation losses over the stored rollouts, in shuffled minibatches:

    latent_weight · |ẑ − z|²  +  nll_weight · Σ_p [½ ((u_p − μ_p)/σ_p)² + log σ_p]  (+ action_weight · |a − a_teacher|²)

with z = teacher encoder(u) and u the true privileged vector; the student's head,
normalizer and encoder are frozen (`StudentModel.adopt`), so only the adaptation module
and the estimator learn. `load` of an RL checkpoint (a PPO teacher) loads the teacher
and makes the student adopt it.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.algorithms import Distillation


class LatentRegression(Distillation):
    """RMA phase 2 on rsl_rl's distillation machinery (see module docstring)."""

    def __init__(self, student, teacher, storage, num_learning_epochs: int = 2, gradient_length: int = 1,
                 learning_rate: float = 1e-3, max_grad_norm: float | None = 1.0, loss_type: str = "mse",
                 optimizer: str = "adam", use_mixed_precision: bool = False, device: str = "cpu",
                 multi_gpu_cfg: dict | None = None, grad_reduce_bucket_mb: float = 25, rnd_cfg: dict | None = None,
                 symmetry_cfg: dict | None = None, num_mini_batches: int = 4, latent_weight: float = 1.0,
                 nll_weight: float = 1.0, action_weight: float = 0.0, privileged_group: str = "privileged"):
        if rnd_cfg is not None or symmetry_cfg is not None:
            raise ValueError("LatentRegression supports neither RND nor symmetry")
        super().__init__(student=student, teacher=teacher, storage=storage,
                         num_learning_epochs=num_learning_epochs, gradient_length=gradient_length,
                         learning_rate=learning_rate, max_grad_norm=max_grad_norm, loss_type=loss_type,
                         optimizer=optimizer, use_mixed_precision=use_mixed_precision, device=device,
                         multi_gpu_cfg=multi_gpu_cfg, grad_reduce_bucket_mb=grad_reduce_bucket_mb)
        self.num_mini_batches = int(num_mini_batches)
        self.latent_weight, self.nll_weight, self.action_weight = latent_weight, nll_weight, action_weight
        self.privileged_group = privileged_group
        self.last_losses: dict[str, float] = {}

    def update(self) -> tuple[dict[str, float], dict[str, float]]:
        self.num_updates += 1
        obs = self.storage.observations.flatten(0, 1)
        with torch.no_grad():
            z = self.teacher.context(obs)
            u = obs[self.privileged_group]
            teacher_actions = self.storage.privileged_actions.flatten(0, 1)
        n = obs.batch_size[0]
        size = max(1, n // self.num_mini_batches)
        sums = {"latent": 0.0, "nll": 0.0, "param_rmse": 0.0, "action": 0.0}
        count = 0
        for _ in range(self.num_learning_epochs):
            perm = torch.randperm(n, device=self.device)
            for start in range(0, size * self.num_mini_batches, size):
                idx = perm[start : start + size]
                batch = obs[idx]
                z_hat, mu, log_std = self.student.adapt(batch)
                latent = nn.functional.mse_loss(z_hat, z[idx])
                nll = (0.5 * ((u[idx] - mu) / log_std.exp()) ** 2 + log_std).mean()
                loss = self.latent_weight * latent + self.nll_weight * nll
                action = torch.zeros(())
                if self.action_weight:
                    action = self.loss_fn(self.student(batch), teacher_actions[idx])
                    loss = loss + self.action_weight * action
                self.optimizer.zero_grad()
                loss.backward()
                if self.max_grad_norm:
                    nn.utils.clip_grad_norm_(self.student.parameters(), self.max_grad_norm)
                self.optimizer.step()
                sums["latent"] += latent.item()
                sums["nll"] += nll.item()
                sums["param_rmse"] += float(((u[idx] - mu.detach()) ** 2).mean().sqrt())
                sums["action"] += float(action)
                count += 1
        self.storage.clear()
        self.last_losses = {k: v / max(count, 1) for k, v in sums.items()}
        return self.last_losses, {"Optimizer/learning_rate": self.learning_rate}

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        from_rl = any("actor_state_dict" in key for key in loaded_dict)
        load_iteration = super().load(loaded_dict, load_cfg, strict)
        if from_rl:
            self._raw_student.adopt(self._raw_teacher)
        return load_iteration
