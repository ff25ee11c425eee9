"""The batched-values PPO stores the same values, returns and advantages as rsl_rl's PPO, time-outs included."""

import copy

import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict

from policies.batched_values import BatchedValuePPO

ENVS, STEPS, ACTIONS = 6, 5, 3
GROUPS = {"actor": ["policy"], "critic": ["critic"]}


def _obs(g: torch.Generator) -> TensorDict:
    return TensorDict({"policy": torch.randn(ENVS, 4, generator=g), "critic": torch.randn(ENVS, 7, generator=g)},
                      batch_size=[ENVS])


def _algorithm(cls, actor, critic, obs):
    storage = RolloutStorage("rl", ENVS, STEPS, obs, [ACTIONS])
    return cls(copy.deepcopy(actor), copy.deepcopy(critic), storage, gamma=0.9, lam=0.8)


def _rollout(alg, seed: int):
    """The same synthetic rollout for any algorithm: observations, rewards, dones, time-outs of a seed."""
    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)  # the actor's sampling
    obs = _obs(g)
    with torch.inference_mode():
        for _ in range(STEPS):
            alg.act(obs)
            obs = _obs(g)
            rewards = torch.randn(ENVS, generator=g)
            dones = (torch.rand(ENVS, generator=g) < 0.3).float()
            time_outs = dones * (torch.rand(ENVS, generator=g) < 0.5).float()
            alg.process_env_step(obs, rewards, dones, {"time_outs": time_outs})
        alg.compute_returns(obs)
    return alg.storage


@pytest.mark.parametrize("seed", [0, 1])
def test_batched_values_give_the_same_rollout_targets_as_rsl_rl_ppo(seed):
    g = torch.Generator().manual_seed(100 + seed)
    obs = _obs(g)
    torch.manual_seed(seed)
    actor = MLPModel(obs, GROUPS, "actor", ACTIONS, hidden_dims=[16], obs_normalization=True,
                     distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.5})
    critic = MLPModel(obs, GROUPS, "critic", 1, hidden_dims=[16], obs_normalization=True)
    actor.update_normalization(obs)
    critic.update_normalization(obs)  # a normalizer that is not the identity
    plain = _rollout(_algorithm(PPO, actor, critic, obs), seed)
    batched = _rollout(_algorithm(BatchedValuePPO, actor, critic, obs), seed)
    assert torch.equal(plain.actions, batched.actions)
    assert plain.dones.any()  # some time-outs were bootstrapped
    for name in ("values", "rewards", "returns", "advantages"):
        torch.testing.assert_close(getattr(batched, name), getattr(plain, name), rtol=1e-5, atol=1e-6)
