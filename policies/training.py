"""The training loop shared by `s2r train` and `s2r bench train`.

    runner = make_runner(env, train_cfg(cfg), out)
    result = train(runner, env, graph, task, out, TrainBudget(...), walk=WalkCheck(...))

rsl_rl's `OnPolicyRunner.learn` runs in chunks; after each chunk the policy is evaluated
on the nominal robot on flat ground and a progress line is printed. The checkpoint with
the best nominal success so far (ties: the later one) is kept as `best.pt`, which
evaluation and export deploy; PPO can degrade late, and the held-out targets are never
used to choose it. rsl_rl's own
per-iteration report is redirected to `rsl_rl.log` in the run directory.

If the env's DR has a curriculum (`transfer.dr.Curriculum`), training starts at its
level 0; after each chunk the level is updated with the chunk's no-fall rate,
1 − falls per episode length (`task.episode_s`) of simulated time (a chunk is shorter than
an episode, so a fraction of the episodes that ended would count the early time-outs of
the randomized episode lengths), and the env restarts under the widened DR when the
width factor changes (new boards when the terrain's difficulty does). The history rows
carry `curriculum_factor` and `train_no_fall`. A resumed run starts the curriculum anew.
"""

from __future__ import annotations

import contextlib
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from policies.controller import PolicyController
from policies.nominal import evaluate_nominal

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainBudget:
    max_iterations: int
    time_budget_s: float
    eval_every: int


@dataclass(frozen=True)
class WalkCheck:
    """The nominal evaluation after each chunk, and when it counts as walking."""

    episodes: int = 20
    duration_s: float = 20.0
    command: tuple[float, float] = (0.10, 0.0)
    success_rate: float = 0.9
    stop_when_walking: bool = False


RUNNERS = ("OnPolicyRunner", "OffPolicyRunner")
"""rsl_rl runners a policy config may name (`runner:`): PPO on-policy, SAC off-policy."""


def train_cfg(cfg: DictConfig) -> dict:
    out = OmegaConf.to_container(cfg.policy, resolve=True)
    assert isinstance(out, dict)
    out.setdefault("multi_gpu", None)
    out.setdefault("runner", "OnPolicyRunner")
    return out


def off_policy(tcfg: dict) -> bool:
    """Whether the learner needs the env's final observations (`extras["final_obs"]`)."""
    return tcfg.get("runner") == "OffPolicyRunner"


@contextlib.contextmanager
def quiet(out: Path):
    """rsl_rl prints a report per iteration: send it to out/rsl_rl.log."""
    with open(out / "rsl_rl.log", "a") as f, contextlib.redirect_stdout(f):
        yield


def make_runner(env, tcfg: dict, out: Path, robot: str, dr: str, task_cfg: dict):
    import rsl_rl.runners

    from robots.errors import UserError, did_you_mean

    name = tcfg.get("runner", "OnPolicyRunner")
    if name not in RUNNERS:
        raise UserError(f"policy.runner={name!r}{did_you_mean(name, RUNNERS)}; use one of {', '.join(RUNNERS)}")
    with quiet(out):
        runner = getattr(rsl_rl.runners, name)(env, tcfg, log_dir=str(out), device="cpu")
    obs = env.get_observations()
    (out / "policy.json").write_text(json.dumps({
        "robot": robot, "dr": dr, "algorithm": tcfg["algorithm"]["class_name"], "actor": tcfg["actor"],
        "obs_groups": tcfg["obs_groups"],
        "obs_dims": {k: int(v.shape[1]) for k, v in obs.items()}, "num_actions": env.num_actions,
        "task": task_cfg,
    }, indent=2))
    return runner


def completed_iterations(runner) -> int:
    """How many learning iterations the runner has run (rsl_rl 6 counts the last one's index, None before any)."""
    it = runner.current_learning_iteration
    return 0 if it is None else int(it) + 1


def load_checkpoint(runner, path: Path) -> None:
    """Load a checkpoint into the runner without unpickling code (rsl_rl's own `load` uses weights_only=False).

    Raises:
        UserError: the file is not a checkpoint of tensors and numbers (truncated, or a pickle that runs code).
    """
    import pickle

    import torch

    from robots.errors import UserError

    try:
        state = torch.load(path, weights_only=True, map_location="cpu")
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise UserError(f"{path}: refused to load, not a plain checkpoint of tensors ({first}); "
                        f"delete it or train again") from None
    if runner.alg.load(state, None, True):
        runner.current_learning_iteration = state["iter"]


def train(runner, env, graph, task, out: Path, budget: TrainBudget, walk: WalkCheck, seed: int) -> dict:
    """Learn until the budget (or walking, if asked); progress and final nominal evaluation."""
    start_it = completed_iterations(runner)
    curriculum = _Curriculum.of(env, seed)
    history: list[dict] = []
    time_to_walk = None
    best_success = -1.0
    t0 = time.perf_counter()
    steps_per_it = runner.cfg["num_steps_per_env"] * env.num_envs
    while completed_iterations(runner) - start_it < budget.max_iterations:
        chunk = min(budget.eval_every, budget.max_iterations - (completed_iterations(runner) - start_it))
        tc = time.perf_counter()
        with quiet(out):
            runner.learn(chunk, init_at_random_ep_len=completed_iterations(runner) == start_it)
        chunk_s = time.perf_counter() - tc
        actor = runner.get_inference_policy()
        ev = evaluate_nominal(graph, lambda g, m, a=actor: PolicyController(g, m, a, task, walk.command),
                              walk.episodes, walk.duration_s, seed)
        runner.alg.train_mode()
        wall = time.perf_counter() - t0
        it = completed_iterations(runner)
        rewards = runner.logger.step_buffers.get("Training/mean_reward")
        rew = float(np.mean(rewards)) if rewards else float("nan")
        row = {"iteration": it, "wall_time_s": wall, "env_steps": (it - start_it) * steps_per_it,
               "steps_per_s": chunk * steps_per_it / chunk_s, "mean_reward": rew, **ev}
        if curriculum is not None:
            row.update(curriculum.step())
        history.append(row)
        walking = ev["success_rate"] >= walk.success_rate
        if ev["success_rate"] >= best_success:  # ties go to the later, longer-trained policy
            best_success = ev["success_rate"]
            with quiet(out):
                runner.save(str(out / "best.pt"))
            row["best"] = True
        if time_to_walk is None and walking:
            time_to_walk = wall
        done = max((it - start_it) / budget.max_iterations, wall / budget.time_budget_s)
        cur = "" if curriculum is None else (f"  no-fall {row['train_no_fall']:4.0%}  "
                                             f"curriculum {row['curriculum_factor']:.2f}")
        print(f"it {it:5d}  {row['steps_per_s']:7.0f} steps/s  reward {rew:7.2f}  nominal success "
              f"{ev['success_rate']:4.0%}  speed {ev['speed_cm_s']:5.2f} cm/s{cur}  elapsed {wall:5.0f} s  "
              f"ETA {max(0.0, wall / max(done, 1e-9) - wall):5.0f} s", flush=True)
        if walking and walk.stop_when_walking:
            break
        if wall >= budget.time_budget_s:
            print(f"time budget of {budget.time_budget_s:g} s reached")
            break
    final = history[-1] if history else {"success_rate": float("nan"), "speed_cm_s": float("nan")}
    return {
        "wall_time_s": time.perf_counter() - t0,
        "env_steps": int((completed_iterations(runner) - start_it) * steps_per_it),
        "iterations": completed_iterations(runner), "success_rate": final["success_rate"],
        "speed_cm_s": final["speed_cm_s"], "time_to_walk_s": time_to_walk, "history": history,
    }


class _Curriculum:
    """The DR curriculum of a training env: level, no-fall rate per chunk, env restarts."""

    def __init__(self, env, seed: int):
        from transfer.dr import CurriculumState

        self.env, self.full = env, env.dr
        self.state = CurriculumState(env.dr.curriculum)
        self.rng = np.random.default_rng(seed + 104729)
        self._boards: Any = None  # the TerrainTerm the boards were drawn from
        self._apply()

    @staticmethod
    def of(env, seed: int) -> _Curriculum | None:
        dr = getattr(env, "dr", None)
        return None if dr is None or dr.curriculum is None else _Curriculum(env, seed)

    def _apply(self) -> None:
        dr = self.state.apply(self.full)
        term = dr.terrain()
        boards = None
        if term is not None and term != self._boards:
            boards, self._boards = term.sample_boards(self.env.num_envs, self.rng), term
        self.env.set_dr(dr, terrain=boards)
        self.env.env_steps = self.env.episodes_fell = 0
        # spread the restarted episodes' ends, as rsl_rl does at the start of training
        self.env.episode_length_buf = self.rng.integers(0, int(self.env.max_episode_length), self.env.num_envs)

    def step(self) -> dict:
        """Update the level with this chunk's no-fall rate; restart the env if it changed."""
        episodes = self.env.env_steps / self.env.max_episode_length  # episode lengths simulated
        fell = self.env.episodes_fell
        no_fall = max(0.0, 1.0 - fell / episodes) if episodes else 0.0
        before = self.state.factor
        self.state.update(success=no_fall)
        if self.state.factor != before:
            self._apply()
        else:
            self.env.env_steps = self.env.episodes_fell = 0
        return {"train_no_fall": no_fall, "train_falls": fell, "curriculum_level": self.state.level,
                "curriculum_factor": self.state.factor}
