"""The teacher–student pipeline end to end on a tiny budget: train both phases, deploy, evaluate."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from robots.graph import load_robot
from transfer.evaluate import evaluate
from transfer.targets import Target

TINY = ["num_envs=8", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.3", "nthread=1",
        "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]", "max_iterations=1",
        "eval_every=1", "adapt=rma", "adapt.history_len=6", "adapt.teacher.latent_dim=4",
        "adapt.teacher.encoder_dims=[8]", "adapt.student.iterations=2", "adapt.student.eval_every=1",
        "adapt.student.model.embed_dims=[8]", "adapt.student.model.conv=[[8,3,1]]"]
TARGET = {"name": "tiny", "robot": "littledog", "duration_s": 0.3, "success_distance_m": 0.0,
          "members": {"heavy": {"set": {"body/trunk/mass": "*1.4"}}}}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rma")
    res = subprocess.run([sys.executable, "-m", "transfer.cli", "train", *TINY, f"run_dir={out}"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "phase 1: teacher" in res.stdout and "phase 2: adaptation module" in res.stdout
    return out


@pytest.mark.slow
def test_train_adapt_runs_both_phases_and_saves_a_deployable_student(run):
    results = json.loads((run / "results.json").read_text())
    assert results["adapt"] == "rma" and results["student"]["iterations"] == 2
    assert np.isfinite(results["student"]["latent_loss"])
    info = json.loads((run / "policy.json").read_text())
    assert info["obs_groups"] == {"actor": ["policy", "history"]} and info["history_len"] == 6
    assert (run / "teacher" / "policy.json").is_file() and list((run / "teacher").glob("model_*.pt"))

    from policies.controller import PolicyController, load_actor

    actor, info = load_actor(run)
    teacher, _ = load_actor(run / "teacher")
    for name in ("mlp", "encoder"):  # phase 2 kept the teacher's head
        for a, b in zip(getattr(actor, name).state_dict().values(), getattr(teacher, name).state_dict().values()):
            assert np.array_equal(a.numpy(), b.numpy())
    graph = load_robot("littledog")
    model = graph.compile()
    ctrl = PolicyController(graph, model, actor, teacher_task(info), history_len=info["history_len"])
    qpos = np.repeat(model.key("nominal").qpos[None], 3, axis=0)
    out = ctrl(np.zeros(3), qpos, np.zeros((3, model.nv)))
    assert out.shape == (3, model.nu) and np.isfinite(out).all()
    assert set(ctrl.last_obs.keys()) == {"policy", "history"}  # the deployed student: proprioception only


def test_adaptive_and_oracle_evaluate_on_the_same_episodes(run):
    from policies.deploy import from_run
    from transfer.adapt.oracle import Oracle
    from transfer.report import POOLED, pairwise_tests

    graph = load_robot("littledog")
    target = Target.from_config(TARGET)
    member = target.members[0]
    oracle = Oracle.load(run / "teacher")
    u = oracle.layout.of_parameter_set(graph.compile(), member.pset)
    assert u[oracle.layout.labels.index("trunk_mass")] > 1.0  # the oracle is told the heavy trunk
    rows = evaluate(graph, target, from_run(run, target).make_controller, "adaptive", 2, 0, 1)
    rows += evaluate(graph, target, oracle.factory(member.pset, (0.1, 0.0)), "oracle", 2, 0, 1)
    assert [r["episode"] for r in rows if r["method"] == "adaptive"] == [r["episode"] for r in rows if r["method"] == "oracle"]
    tests = [t for t in pairwise_tests(rows, np.random.default_rng(0)) if t["member"] == POOLED]
    assert [(t["method_a"], t["method_b"]) for t in tests] == [("adaptive", "oracle")]
    assert 0 <= tests[0]["success_p"] <= 1 and 0 <= tests[0]["return_p"] <= 1


def teacher_task(info):
    import hydra

    return hydra.utils.instantiate(info["task"])


def test_calibration_couples_open_intervals_and_never_loses_coverage_by_it(run, tmp_path):
    from hydra import initialize_config_module
    from omegaconf import OmegaConf

    from transfer.apps.adapt_eval import _calibration

    cfg = OmegaConf.create({"seed": 0, "targets": ["littledog_extrap"],
                            "calibration": {"at_s": 0.4, "duration_s": 0.5, "dr_episodes": 4, "member_episodes": 2,
                                            "correlation_episodes": 6, "coupled": 0.5}})
    with initialize_config_module("configs", version_base=None):
        res = _calibration(cfg, load_robot("littledog"), run, tmp_path)
    corr = np.array(res["error_correlation"]["matrix"])
    labels = res["error_correlation"]["labels"]
    assert corr.shape == (len(labels), len(labels)) and np.allclose(corr, corr.T, atol=1e-3)
    for a, b, r in res["error_correlation"]["coupled"]:  # only strong correlations couple
        assert abs(r) >= 0.5 and a != b
    for source in ("training DR (fresh)", "littledog_extrap"):
        c = res[source]
        assert c["episodes"] > 0 and c["coverage"] >= c["coverage_uncoupled"] >= 0.0  # coupling only opens
    assert (tmp_path / "calibration.json").is_file()


@pytest.mark.slow
def test_a_killed_rma_run_resumes_each_phase_where_it_stopped(run, tmp_path):
    out = tmp_path / "rma"
    shutil.copytree(run, out)

    def resume(*extra, ok=True):
        res = subprocess.run([sys.executable, "-m", "transfer.cli", "train", *TINY, f"run_dir={out}", "resume=true",
                              *extra], capture_output=True, text=True, timeout=300)
        assert (res.returncode == 0) == ok, res.stderr[-3000:]
        return res.stdout + res.stderr

    # killed in phase 2, after its checkpoints: phase 1 is not redone, phase 2 continues its count and history
    log = resume("adapt.student.iterations=1")
    assert "phase 1 ended at iteration 1" in log and "phase 1: teacher" not in log
    assert "phase 2 resumed from model_1.pt at iteration 2" in log
    results = json.loads((out / "results.json").read_text())
    assert results["student"]["iterations"] == 3 and (out / "model_2.pt").is_file()
    assert [r["iteration"] for r in results["student"]["history"]] == [1, 2, 3]
    # students without an ended phase 1 would be another teacher's: refused, nothing touched
    (out / "teacher" / "phase1.json").unlink()
    assert "holds students (model_*.pt) but" in resume(ok=False)
    assert (out / "model_2.pt").is_file()
    # killed in phase 1, after its first checkpoint (no phase1.json, no student yet): the teacher continues from it
    for path in [*out.glob("model_*.pt"), out / "student_state.json"]:
        path.unlink()
    log = resume("adapt.student.iterations=1")
    assert "phase 1 resumed from model_0.pt at iteration 1" in log and "phase 1: teacher" in log
    teacher = json.loads((out / "teacher" / "phase1.json").read_text())
    assert teacher["iterations"] == 2 and [r["iteration"] for r in teacher["history"]] == [1, 2]
