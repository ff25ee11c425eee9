"""The training loop shared by `s2r train` and `s2r bench train`.

    runner = make_runner(env, train_cfg(cfg), out)
    result = train(runner, env, graph, task, out, TrainBudget(...), walk=WalkCheck(...))

rsl_rl's `OnPolicyRunner.learn` runs in chunks; after each chunk the policy is evaluated
on the nominal robot on flat ground and a progress line is printed. The checkpoint with
the best nominal success so far (ties: the later one) is kept as `best.pt`, which
evaluation and export deploy; PPO can degrade late, and the held-out targets are never
used to choose it. rsl_rl's own
per-iteration report is redirected to `rsl_rl.log` in the run directory.
The chunk's checks (nominal success and speed, curriculum level, time to walk) also go
to TensorBoard as `s2r/...` scalars beside rsl_rl's, in the run directory
(`policies.tb_scalars`), with the actor's exploration std per group of actions
(`policies.exploration`: joint offsets, and the swing height and stride of gait actions).

If the env's DR has a curriculum (`transfer.dr.Curriculum`), training starts at its
level 0; after each chunk the level is updated with the chunk's no-fall rate,
1 − falls per episode length (`task.episode_s`) of simulated time (a chunk is shorter than
an episode, so a fraction of the episodes that ended would count the early time-outs of
the randomized episode lengths), and the env restarts under the widened DR when the
width factor changes (new boards when the terrain's difficulty does). The history rows
carry `curriculum_factor` and `train_no_fall`. A resumed run starts that curriculum anew.

With a DR's per-environment terrain curriculum (`transfer.dr.TerrainLevels`), each row
carries `terrain_levels`: per class and row, the episodes that ended there in the chunk
and the share promoted, and how many environments hold each row. Each environment's
class, row and board are written after every chunk (`terrain_levels.json`), and a
resumed run with the same number of environments puts them back there. With a `HeldoutCheck`
(`policies.heldout_check`), every `every`-th chunk also evaluates the policy on the
held-out target (`heldout`, `heldout_success`); that is a measurement only.

Checkpoints are written atomically and loaded without unpickling code, and a resumed
run continues its own history (`policies.checkpoints`).
"""


from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from policies.checkpoints import TrainState, completed_iterations, make_saves_atomic
from policies.controller import PolicyController
from policies.deploy import recorded_method
from policies.exploration import exploration_std
from policies.nominal import WALK_SPEED_CM_S, evaluate_nominal
from policies.tb_scalars import write_chunk
from robots.errors import UserError
from transfer.files import write_json
from transfer.parameter_set import ParameterSet
from transfer.tasks.walk import GAIT_ACTIONS

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainBudget:
    max_iterations: int
    time_budget_s: float
    eval_every: int
    max_diverged_fraction: float = 0.2  # of a chunk's episodes; above it training stops with one line


@dataclass(frozen=True)
class WalkCheck:
    """The nominal evaluation after each chunk, and when it counts as walking."""

    episodes: int = 20
    duration_s: float = 20.0
    command: tuple[float, float] = (0.10, 0.0)
    success_rate: float = 0.9
    stop_when_walking: bool = False
    min_speed_cm_s: float = WALK_SPEED_CM_S
    """An episode walks at this forward speed or faster (`policies.nominal`)."""
    params: ParameterSet = field(default_factory=ParameterSet)
    """Applied to every episode of the check: the `set=` the policy trains under."""

    def scaled(self, scale) -> WalkCheck:
        """The check for a robot of `transfer.scale.RobotScale` scale: command and speed × sqrt(length)."""
        if scale.speed == 1.0:
            return self
        return dataclasses.replace(self, command=(self.command[0] * scale.speed, self.command[1]),
                                   min_speed_cm_s=self.min_speed_cm_s * scale.speed)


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


def update_threads(runner, threads: int | None) -> None:
    """Run the learner's update (`runner.alg.update`, and `compute_returns`) on `threads` torch threads,
    collection on the others.

    The physics is idle while the learner updates, so the update may use every core;
    collection keeps `torch_threads` (1), since torch threads left spinning after a
    parallel inference slow the physics threads that run next (20 % in `s2r bench train`
    with 2 torch threads). None leaves the update on the collection's threads.
    """
    if threads is None:
        return
    import torch

    def threaded(step):
        def run(*args, **kwargs):
            before = torch.get_num_threads()
            torch.set_num_threads(threads)
            try:
                return step(*args, **kwargs)
            finally:
                torch.set_num_threads(before)
        return run

    runner.alg.update = threaded(runner.alg.update)
    # the rollout's values (`policies.batched_values`) are computed there, with the physics idle too
    runner.alg.compute_returns = threaded(runner.alg.compute_returns)


def make_runner(env, tcfg: dict, out: Path, robot: str, dr: str, task_cfg: dict):
    import rsl_rl.runners

    from robots.errors import did_you_mean

    name = tcfg.get("runner", "OnPolicyRunner")
    if name not in RUNNERS:
        raise UserError(f"policy.runner={name!r}{did_you_mean(name, RUNNERS)}; use one of {', '.join(RUNNERS)}")
    with quiet(out):
        runner = getattr(rsl_rl.runners, name)(env, tcfg, log_dir=str(out), device="cpu")
    obs = env.get_observations()
    (out / "policy.json").write_text(json.dumps({
        "robot": robot, "dr": dr, "method": recorded_method({"dr": dr}),
        "algorithm": tcfg["algorithm"]["class_name"], "actor": tcfg["actor"],
        "obs_groups": tcfg["obs_groups"],
        "obs_dims": {k: int(v.shape[1]) for k, v in obs.items()}, "num_actions": env.num_actions,
        "task": task_cfg,
    }, indent=2))
    return runner


def train(runner, env, graph, task, out: Path, budget: TrainBudget, walk: WalkCheck, seed: int,
          heldout=None) -> dict:
    """Learn until the budget (or walking, if asked); progress and final nominal evaluation.

    A resumed runner (completed iterations > 0) continues the run's `TrainState`: its best
    score, time to walk, wall time and history. After every chunk the state and a
    `results.json` of the run so far are rewritten, and the chunk's share of episodes that
    diverged is checked against `budget.max_diverged_fraction`.
    """
    make_saves_atomic(runner)
    start_it = completed_iterations(runner)
    state = TrainState.load(out) if start_it > 0 else TrainState()
    # rows of chunks after the checkpoint resumed from (a kill between a chunk and its save) are redone
    state.history = [r for r in state.history if r["iteration"] <= start_it]
    header = _run_header(out)
    if start_it > 0:
        _restore_levels(env, out)
    curriculum = _Curriculum.of(env, seed)
    t0 = time.perf_counter()
    wall0 = state.wall_time_s
    steps_per_it = runner.cfg["num_steps_per_env"] * env.num_envs
    chunks = 0
    while completed_iterations(runner) - start_it < budget.max_iterations:
        chunk = min(budget.eval_every, budget.max_iterations - (completed_iterations(runner) - start_it))
        tc = time.perf_counter()
        ended, diverged = env.episodes_ended, env.episodes_diverged
        with quiet(out):
            runner.learn(chunk, init_at_random_ep_len=completed_iterations(runner) == start_it)
        chunk_s = time.perf_counter() - tc
        ended, diverged = env.episodes_ended - ended, env.episodes_diverged - diverged
        actor = runner.get_inference_policy()
        ev = evaluate_nominal(graph, lambda g, m, a=actor: PolicyController(g, m, a, task, walk.command),
                              walk.episodes, walk.duration_s, seed, walk.min_speed_cm_s, walk.params)
        runner.alg.train_mode()
        wall = wall0 + time.perf_counter() - t0
        it = completed_iterations(runner)
        rewards = runner.logger.step_buffers.get("Training/mean_reward")
        rew = float(np.mean(rewards)) if rewards else float("nan")
        row = {"iteration": it, "wall_time_s": wall, "env_steps": it * steps_per_it,
               "steps_per_s": chunk * steps_per_it / chunk_s, "mean_reward": rew,
               "train_episodes": ended, "train_diverged": diverged, **ev,
               **exploration_std(runner.alg.actor, GAIT_ACTIONS if getattr(task, "gait_actions", False) else 0)}
        if curriculum is not None:
            row.update(curriculum.step())
        chunks += 1
        levels = env.level_report() if hasattr(env, "level_report") else None
        if levels is not None:
            row["terrain_levels"] = levels
        if heldout is not None and heldout.due(chunks):
            row["heldout"] = heldout.run(graph, actor, task, seed)
            row["heldout_success"] = row["heldout"]["success_rate"]
            runner.alg.train_mode()
        state.history.append(row)
        walking = ev["success_rate"] >= walk.success_rate
        if ev["success_rate"] >= state.best_success:  # ties go to the later, longer-trained policy
            state.best_success = ev["success_rate"]
            with quiet(out):
                runner.save(str(out / "best.pt"))
            row["best"] = True
        if state.time_to_walk_s is None and walking:
            state.time_to_walk_s = wall
        state.wall_time_s = wall
        state.save(out)
        if getattr(env, "levels", None) is not None:
            write_json(out / LEVELS_FILE, env.levels.state_dict(), indent=None)
        write_chunk(runner, row, state.time_to_walk_s)
        write_json(out / "results.json", {**header, **_result(state, it, steps_per_it), "complete": False})
        done = max((it - start_it) / budget.max_iterations, (wall - wall0) / budget.time_budget_s)
        cur = "" if curriculum is None else (f"  no-fall {row['train_no_fall']:4.0%}  "
                                             f"curriculum {row['curriculum_factor']:.2f}")
        div = f"  diverged {diverged}/{ended}" if diverged else ""
        if levels is not None:
            cur += "  " + env.levels.summary(levels)
        if "heldout" in row:
            cur += f"  held-out {row['heldout']['target']} {row['heldout_success']:4.0%}"
        log.info(f"it {it:5d}  {row['steps_per_s']:7.0f} steps/s  reward {rew:7.2f}  nominal success "
              f"{ev['success_rate']:4.0%}  speed {ev['speed_cm_s']:5.2f} cm/s{cur}{div}  elapsed {wall - wall0:5.0f} s  "
              f"ETA {max(0.0, (wall - wall0) / max(done, 1e-9) - (wall - wall0)):5.0f} s")
        if ended and diverged / ended > budget.max_diverged_fraction:
            raise UserError(f"training stopped at iteration {it}: {diverged} of the last chunk's {ended} episodes "
                            f"diverged ({diverged / ended:.0%} > max_diverged_fraction="
                            f"{budget.max_diverged_fraction:g}); the simulation is unstable: check option/timestep, "
                            f"the DR's bounds and the robot's gains")
        if walking and walk.stop_when_walking:
            break
        if wall - wall0 >= budget.time_budget_s:
            log.info(f"time budget of {budget.time_budget_s:g} s reached")
            break
    return {**_result(state, completed_iterations(runner), steps_per_it), "complete": True}


LEVELS_FILE = "terrain_levels.json"
"""Each environment's class, row and board of the terrain curriculum after the last chunk."""


def _restore_levels(env, out: Path) -> None:
    """A resumed run's environments back on the curriculum rows they had reached (`LEVELS_FILE`)."""
    path = out / LEVELS_FILE
    if getattr(env, "levels", None) is None or not path.exists():
        return
    try:
        env.restore_levels(json.loads(path.read_text()))
    except (ValueError, json.JSONDecodeError) as err:
        log.warning(f"{path}: {err}; the terrain curriculum starts anew")
        return
    log.info(f"terrain curriculum resumed from {path} (mean row {env.levels.level.mean():.2f})")


def _result(state: TrainState, iterations: int, steps_per_it: int) -> dict:
    final = state.history[-1] if state.history else {"success_rate": float("nan"), "speed_cm_s": float("nan")}
    return {
        "wall_time_s": state.wall_time_s, "env_steps": iterations * steps_per_it, "iterations": iterations,
        "success_rate": final["success_rate"], "speed_cm_s": final["speed_cm_s"],
        "time_to_walk_s": state.time_to_walk_s, "best_success": state.best_success,
        "diverged_episodes": int(sum(r.get("train_diverged", 0) for r in state.history)), "history": state.history,
    }


def _run_header(out: Path) -> dict:
    """robot and dr of the run, from the policy.json that make_runner wrote."""
    path = out / "policy.json"
    info = json.loads(path.read_text()) if path.is_file() else {}
    return {k: info[k] for k in ("robot", "dr") if k in info}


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
