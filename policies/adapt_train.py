"""`s2r train adapt=rma`: a privileged teacher (PPO), then an adaptation module (phase 2).

    s2r train robot=littledog dr=littledog adapt=rma time_budget_s=600 adapt.student.time_budget_s=300
    actor, info = load_actor(run_dir)                 # the deployable student
    teacher, _ = load_actor(run_dir / "teacher")      # the privileged teacher (an oracle)

Phase 1 trains `TeacherModel` (`policies.adapt_models`) with rsl_rl's PPO through the
shared loop of `policies.training` (`time_budget_s`, `max_iterations`, nominal checks):
the actor reads `policy` and the `privileged` group (the true Params of each
environment, `transfer.privileged`), the critic reads `critic`. It lands in
`run_dir/teacher`. Phase 2 builds the env again with a `history` group of
`adapt.history_len` steps and runs rsl_rl's `DistillationRunner` with the
`LatentRegression` algorithm (`policies.adapt_algorithm`): the student, with the
teacher's head frozen, acts on its own ẑ and learns to regress the teacher's latent and
the privileged vector from the history alone. The student is saved in `run_dir`
(`model_<it>.pt`, `policy.json` with `adapt`, `history_len` and the privileged layout),
so `s2r eval run=run_dir` evaluates it as the method `adaptive`.
Both phases write their chunks' nominal checks as TensorBoard scalars
(`policies.tb_scalars`) beside rsl_rl's: the teacher's in `run_dir/teacher`, the
student's in `run_dir`.

`resume=true` continues a killed run where it stopped: phase 1 from the teacher's newest
checkpoint, or not at all once it ended (`teacher/phase1.json` holds its results); phase 2
from the student's newest checkpoint in run_dir, its history in `student_state.json`. As
with `s2r train resume=true`, the budgets count iterations and time from the resume.

results.json: the teacher's training results (`teacher`) and phase 2's
(`student`: iterations, wall time, final latent loss and Param RMSE, nominal success);
at the top level the student's nominal `success_rate` and `speed_cm_s`, the total
`wall_time_s` and `env_steps` of both phases, and the teacher's `time_to_walk_s`.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from policies.checkpoints import completed_iterations, load_checkpoint, make_saves_atomic
from policies.controller import PolicyController, latest_checkpoint
from policies.nominal import evaluate_nominal
from policies.tb_scalars import write_chunk
from policies.training import (
    TrainBudget,
    WalkCheck,
    make_runner,
    off_policy,
    quiet,
    train,
    train_cfg,
    update_threads,
)
from robots.errors import UserError
from robots.graph import load_robot
from transfer.files import write_json
from transfer.privileged import PrivilegedParams

log = logging.getLogger(__name__)

PHASE1_FILE = "phase1.json"
"""In run_dir/teacher: the teacher's training results, written when phase 1 ends (resume skips it then)."""
STUDENT_STATE_FILE = "student_state.json"
"""In run_dir: phase 2's history so far, rewritten after every chunk."""
TEACHER = "policies.adapt_models:TeacherModel"
STUDENT = "policies.adapt_models:StudentModel"


def train_adaptive(cfg: DictConfig, out: Path) -> dict:
    """Both phases into out (see module docstring); the results dict.

    resume=true continues a killed run: phase 1 from the teacher's newest checkpoint (or not
    at all once `teacher/phase1.json` says it ended), phase 2 from the student's newest
    checkpoint in out, each with its history so far.
    """

    from policies.train_job import build_env, walk_check, walk_task

    resume = bool(cfg.resume)
    seed = int(cfg.seed)
    torch.manual_seed(seed)
    torch.set_num_threads(int(cfg.torch_threads))
    adapt = OmegaConf.to_container(cfg.adapt, resolve=True)
    assert isinstance(adapt, dict)
    graph = load_robot(cfg.robot.name)
    task = walk_task(cfg, graph)
    task_cfg = OmegaConf.to_container(cfg.task, resolve=True)
    assert isinstance(task_cfg, dict)
    walk = walk_check(cfg, graph)
    tcfg = train_cfg(cfg)
    if off_policy(tcfg):
        raise UserError(f"adapt={adapt['method']} distils a PPO teacher; use policy=ppo (not policy={cfg.policy.runner})")
    tcfg["actor"] = {**tcfg["actor"], "class_name": TEACHER, **adapt["teacher"]}
    tcfg["obs_groups"] = {"actor": ["policy", "privileged"], "critic": ["critic"]}
    teacher_dir = out / "teacher"
    teacher_dir.mkdir(parents=True, exist_ok=True)
    teacher_result = _read_json(teacher_dir / PHASE1_FILE) if resume else None
    resume_student = resume and teacher_result is not None
    if teacher_result is None:
        if resume and list(out.glob("model_*.pt")):
            raise UserError(f"{out} holds students (model_*.pt) but {teacher_dir / PHASE1_FILE} is missing, so phase 1 "
                            "would train on and the students would be of another teacher: start a new run_dir")
        teacher_result = _phase1(cfg, graph, task, task_cfg, walk, tcfg, teacher_dir, seed, resume, build_env)
        write_json(teacher_dir / PHASE1_FILE, teacher_result)
    else:
        log.info(f"phase 1 ended at iteration {teacher_result['iterations']} ({teacher_dir / PHASE1_FILE}): "
                 "resuming phase 2")
    # the checkpoint the oracle deploys: best.pt (best nominal check) where training kept one
    teacher_ckpt = teacher_dir / "best.pt"
    if not teacher_ckpt.is_file():
        teacher_ckpt = latest_checkpoint(teacher_dir)
    teacher_actor_cfg = tcfg["actor"]

    student = adapt["student"]
    history_len = int(adapt["history_len"])
    env = build_env(_with(cfg, history_len=history_len), graph, seed + 1)
    priv = env.privileged
    student_cfg = {k: v for k, v in teacher_actor_cfg.items() if k not in ("distribution_cfg", "class_name")}
    student_cfg = {**student_cfg, "class_name": STUDENT, "history_len": history_len, **student["model"]}
    scfg = {
        "num_steps_per_env": tcfg["num_steps_per_env"], "save_interval": tcfg["save_interval"],
        "logger": tcfg.get("logger", "tensorboard"), "multi_gpu": None, "algorithm": dict(student["algorithm"]),
        "obs_groups": {"student": ["policy", "history"], "teacher": ["policy", "privileged"]},
        "student": student_cfg, "teacher": teacher_actor_cfg,
    }
    from rsl_rl.runners import DistillationRunner

    with quiet(out):
        srunner = DistillationRunner(env, scfg, log_dir=str(out), device="cpu")
        load_checkpoint(srunner, teacher_ckpt)
    make_saves_atomic(srunner)
    update_threads(srunner, cfg.get("torch_update_threads"))
    if resume_student and list(out.glob("model_*.pt")):
        ckpt = latest_checkpoint(out)
        load_checkpoint(srunner, ckpt)
        log.info(f"phase 2 resumed from {ckpt.name} at iteration {completed_iterations(srunner)}")
    obs = env.get_observations()
    (out / "policy.json").write_text(json.dumps({
        "robot": graph.name, "dr": cfg.dr_name, "method": "adaptive", "actor": student_cfg, "obs_groups": {"actor": ["policy", "history"]},
        "obs_dims": {k: int(v.shape[1]) for k, v in obs.items()}, "num_actions": env.num_actions, "task": task_cfg,
        "state_key": "student_state_dict", "history_len": history_len, "privileged": priv.to_json(),
        "privileged_labels": priv.labels, "adapt": {"method": adapt["method"], "teacher": "teacher"},
    }, indent=2))
    log.info(f"phase 2: adaptation module over {history_len} steps of history ({env.num_envs} envs)")
    student_result = _phase2(srunner, env, graph, task, out, student, walk, seed, history_len)
    student_steps = student_result["iterations"] * scfg["num_steps_per_env"] * env.num_envs
    return {"robot": graph.name, "dr": cfg.dr_name, "adapt": adapt["method"], "teacher": teacher_result,
            "student": student_result, "success_rate": student_result["success_rate"],
            "speed_cm_s": student_result["speed_cm_s"],
            "wall_time_s": teacher_result["wall_time_s"] + student_result["wall_time_s"],
            "env_steps": teacher_result["env_steps"] + student_steps, "time_to_walk_s": teacher_result["time_to_walk_s"]}


def _phase1(cfg: DictConfig, graph, task, task_cfg: dict, walk: WalkCheck, tcfg: dict, teacher_dir: Path, seed: int,
            resume: bool, build_env) -> dict:
    """Train the privileged teacher into teacher_dir (from its newest checkpoint if resuming); its results."""
    env = build_env(_with(cfg, history_len=0), graph, seed)
    if env.privileged.width == 0:
        raise UserError(f"adapt={cfg.adapt.method} needs a DR that randomizes Params (dr=littledog, narrow, wide); "
                        f"dr={cfg.dr_name} gives the teacher nothing to encode")
    priv = env.privileged
    nominal_u = priv.of_parameter_set(env.sim.model, _empty_set())
    runner = make_runner(env, tcfg, teacher_dir, graph.name, cfg.dr_name, task_cfg)
    update_threads(runner, cfg.get("torch_update_threads"))
    runner.alg.actor.nominal_context.copy_(torch.as_tensor(nominal_u, dtype=torch.float32))
    _annotate(teacher_dir, {"privileged": priv.to_json(), "privileged_labels": priv.labels, "role": "teacher",
                            "method": "oracle"})
    if resume and list(teacher_dir.glob("model_*.pt")):
        ckpt = latest_checkpoint(teacher_dir)
        load_checkpoint(runner, ckpt)
        log.info(f"phase 1 resumed from {ckpt.name} at iteration {completed_iterations(runner)}")
    log.info(f"phase 1: teacher with the privileged group ({priv.width} values: {', '.join(priv.labels)})")
    budget = TrainBudget(int(cfg.max_iterations), float(cfg.time_budget_s), int(cfg.eval_every))
    result = train(runner, env, graph, task, teacher_dir, budget, walk, seed)
    runner.save(str(teacher_dir / f"model_{runner.current_learning_iteration}.pt"))
    return result


def _read_json(path: Path) -> dict | None:
    """The JSON object in path, None if there is none; a one-line UserError for an unreadable one."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise UserError(f"{path}: unreadable ({e}); delete it to redo that part of the run") from None


def _phase2(runner, env, graph, task, out: Path, student: dict, walk: WalkCheck, seed: int, history_len: int) -> dict:
    """Learn in chunks until the iteration or time budget; progress lines and nominal checks.

    After every chunk its row goes to `student_state.json`, so a resumed phase 2 (a runner
    loaded from a student checkpoint) continues its history; the budgets count iterations and time
    from the resume, as `s2r train resume=true` does."""
    t0 = time.perf_counter()
    start_it = completed_iterations(runner)
    saved = (_read_json(out / STUDENT_STATE_FILE) or {}) if start_it else {}
    history = [r for r in saved.get("history", []) if r["iteration"] <= start_it]
    wall0 = float(saved.get("wall_time_s", 0.0)) if history else 0.0
    iterations, budget_s, every = int(student["iterations"]), float(student["time_budget_s"]), int(student["eval_every"])
    done = 0
    while done < iterations:
        chunk = min(every, iterations - done)
        with quiet(out):
            runner.learn(chunk, init_at_random_ep_len=done == 0)
        done += chunk
        losses = dict(runner.alg.last_losses)
        actor = runner.get_inference_policy()
        ev = evaluate_nominal(graph, lambda g, m, a=actor: PolicyController(g, m, a, task, walk.command, history_len),
                              walk.episodes, walk.duration_s, seed, walk.min_speed_cm_s, walk.params)
        runner.alg.train_mode()
        wall = time.perf_counter() - t0
        row = {"iteration": completed_iterations(runner), "wall_time_s": wall0 + wall, **ev, **losses}
        history.append(row)
        write_json(out / STUDENT_STATE_FILE, {"history": history, "wall_time_s": wall0 + wall}, indent=1)
        write_chunk(runner, row)
        log.info(f"student it {row['iteration']:5d}  latent loss {losses.get('latent', float('nan')):.4f}  Param RMSE "
              f"{losses.get('param_rmse', float('nan')):.3f}  nominal success {ev['success_rate']:4.0%}  speed "
              f"{ev['speed_cm_s']:5.2f} cm/s  elapsed {wall:5.0f} s")
        if wall >= budget_s:
            log.info(f"phase 2 time budget of {budget_s:g} s reached")
            break
    runner.save(str(out / f"model_{runner.current_learning_iteration}.pt"))
    final = history[-1]
    return {"iterations": completed_iterations(runner), "wall_time_s": wall0 + time.perf_counter() - t0,
            "success_rate": final["success_rate"],
            "speed_cm_s": final["speed_cm_s"], "latent_loss": final.get("latent"),
            "param_rmse": final.get("param_rmse"), "history": history}


def _with(cfg: DictConfig, **values) -> DictConfig:
    out = OmegaConf.merge(cfg, values)
    assert isinstance(out, DictConfig)
    return out


def _annotate(run_dir: Path, extra: dict) -> None:
    path = run_dir / "policy.json"
    info = json.loads(path.read_text())
    path.write_text(json.dumps({**info, **extra}, indent=2))


def _empty_set():
    from transfer.parameter_set import ParameterSet

    return ParameterSet()


def privileged_layout(info: dict) -> PrivilegedParams:
    """The privileged layout a run recorded in its policy.json."""
    if "privileged" not in info:
        raise UserError("this run has no privileged layout in policy.json; train it with `s2r train adapt=rma`")
    return PrivilegedParams.from_json(info["privileged"])


def nominal_u(info: dict, model) -> np.ndarray:
    return privileged_layout(info).of_parameter_set(model, _empty_set())
