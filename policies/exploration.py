"""How much the actor still explores, per group of actions: what the return credits and what it does not.

    row.update(exploration_std(runner.alg.actor, gait_actions=2))   # joint_std, swing_std, stride_std

PPO's Gaussian policy learns one std per action; the entropy bonus pushes every std up and
the advantage pulls down the std of an action whose value changes the return. An action
whose std keeps growing through training is one the return does not push back on (the
crawl preset's swing height, docs/results.md). Read from rsl_rl's `GaussianDistribution`
(`std_param`, or `log_std_param` with `std_type: log`, clamped to its `std_range` as it
samples); a distribution whose std depends on the observation gives nothing.
"""

from __future__ import annotations

import torch


def action_std(actor) -> torch.Tensor | None:
    """(num_actions,) the std actor samples its actions with, or None if that depends on the observation."""
    dist = getattr(actor, "distribution", None)
    if dist is None:
        return None
    with torch.no_grad():
        if hasattr(dist, "std_param"):
            return dist.std_param.clamp(dist.std_range[0], dist.std_range[1]).detach().cpu()
        if hasattr(dist, "log_std_param"):
            return torch.exp(dist.log_std_param.clamp(dist.log_std_range[0], dist.log_std_range[1])).detach().cpu()
    return None


def exploration_std(actor, gait_actions: int = 0) -> dict[str, float]:
    """`joint_std`: the mean std of the joint-offset actions; with gait_actions (the last two: swing
    height and stride, `transfer.tasks.walk.GAIT_ACTIONS`) also `swing_std` and `stride_std`; {} when
    the std depends on the observation."""
    std = action_std(actor)
    if std is None:
        return {}
    joints = std[: len(std) - gait_actions]
    out = {"joint_std": float(joints.mean())} if len(joints) else {}
    if gait_actions:
        out["swing_std"], out["stride_std"] = float(std[-gait_actions]), float(std[-gait_actions + 1])
    return out
