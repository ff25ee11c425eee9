"""rsl_rl's PPO with the critic's values computed once per rollout, over all its steps at once.

    algorithm: {class_name: "policies.batched_values:BatchedValuePPO", ...}   # configs/policy/ppo.yaml

rsl_rl's `PPO.act` evaluates the critic on every environment step, inside the physics
loop, on the collection's one torch thread. Its values are only read after the rollout
(the returns and advantages of `compute_returns`, the bootstrap of time-outs), and the
critic does not change during a rollout: rsl_rl 6 updates the observation normalizers at
the end of `update`, after the rollout's values are spent. So the values are the same
function of the stored observations whenever they are computed; here `compute_returns`
computes them in one batch over the whole rollout (on the update's threads, see
`policies.training.update_threads`), then adds the time-out bootstrap
(r_t += γ V(s_t) on a time-out, rsl_rl's rule) and hands over to PPO's returns. The values
equal the per-step ones up to float rounding (a batched matrix product sums in another
order). A recurrent critic keeps PPO's per-step values (its hidden state runs with the
rollout).
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from tensordict import TensorDict


class BatchedValuePPO(PPO):
    """PPO whose rollout values come from one critic pass in `compute_returns` (module docstring)."""

    _time_outs: torch.Tensor | None = None
    """(steps, envs, 1) the rollout's time-outs, recorded for the bootstrap in `compute_returns`."""

    def _batched(self) -> bool:
        return not (self.critic.is_recurrent or self.actor.is_recurrent)

    def act(self, obs: TensorDict) -> torch.Tensor:
        if not self._batched():
            return super().act(obs)
        self.transition.hidden_states = (None, None)
        self.transition.actions = self.actor(obs, stochastic_output=True).detach()
        n = self.transition.actions.shape[0]
        self.transition.values = torch.zeros(n, 1, device=self.device)  # filled in compute_returns
        self.transition.actions_log_prob = self.actor.get_output_log_prob(self.transition.actions).detach()  # type: ignore
        self.transition.distribution_params = tuple(p.detach() for p in self.actor.output_distribution_params)
        self.transition.observations = obs
        return self.transition.actions

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor,
                         extras: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        if self._batched():
            st = self.storage
            if self._time_outs is None or self._time_outs.shape != st.rewards.shape:
                self._time_outs = torch.zeros_like(st.rewards)
            step = st.step
            if "time_outs" in extras:
                self._time_outs[step] = extras["time_outs"].view(-1, 1).to(self._time_outs)
            else:
                self._time_outs[step] = 0.0
        return super().process_env_step(obs, rewards, dones, extras)

    def compute_returns(self, obs: TensorDict) -> None:
        if self._batched():
            st = self.storage
            steps = st.num_transitions_per_env
            values = self.critic(st.observations.flatten(0, 1)).detach()
            st.values.copy_(values.view(steps, -1, 1))
            if self._time_outs is not None:
                st.rewards += self.gamma * st.values * self._time_outs
        super().compute_returns(obs)
