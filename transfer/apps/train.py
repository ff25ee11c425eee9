"""`s2r train`: PPO (rsl_rl's OnPolicyRunner, used as is) on the batched simulator.

    s2r train robot=littledog task=walk dr=littledog                 # time_budget_s=900
    s2r train run_dir=outputs/train/a resume=true                    # continue a run
    s2r train dr=none terrain=flat max_iterations=300
    s2r train dr=littledog residual=outputs/residual_fit/x/residual.pt     # MuJoCo + gated Δ
    s2r train dr=littledog adapt=rma                                 # teacher + student (policies/adapt_train.py)

Trains in chunks of `eval_every` iterations; after each chunk the policy is evaluated on
the nominal robot on flat ground (`eval_episodes` episodes of `eval_duration_s` at the
walking command) and a one-line progress report is printed: iteration, env steps/s,
mean reward, nominal success and speed, ETA. Stops at `max_iterations` or after
`time_budget_s`. rsl_rl's own per-iteration report goes to `rsl_rl.log`; TensorBoard
logs and checkpoints (`model_<it>.pt`) to the run directory, with `policy.json`
(what `load_actor` needs to rebuild the actor). `resume=true` loads the latest checkpoint
of `run_dir` and continues with the same iteration count. `heldout_target=littledog_b`
evaluates the policy on that target every `heldout_every` chunks (`heldout_episodes`
per member): a measurement in the history, never what picks `best.pt`.

results.json: `wall_time_s`, `env_steps`, `iterations`, `success_rate`, `speed_cm_s` (final
nominal evaluation), `time_to_walk_s` (wall time when nominal success first reached
`walk_success_rate`; null if never), `set` (the Params of `set=` as the training env
simulates them: pinned after the DR's draws, and applied in every nominal check), and
the progress history.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from policies.train_job import train_run
from transfer.apps.common import hydra_app, target_config
from transfer.targets import Target


def train(cfg: DictConfig, out: Path) -> dict:
    """train_run, with the held-out target of `heldout_target` composed here (library code composes no config)."""
    name = cfg.get("heldout_target")
    heldout = None if name is None else Target.from_config(target_config(cfg.robot.name, str(name)))
    return train_run(cfg, out, heldout)


main = hydra_app("train")(train)
