"""TensorBoard: the training chunks' checks beside rsl_rl's scalars, and a report's table as hparams."""

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

TINY = ["num_envs=16", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.5",
        "nthread=1", "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]"]
RMA = ["adapt=rma", "max_iterations=1", "eval_every=1", "adapt.history_len=6", "adapt.teacher.latent_dim=4",
       "adapt.teacher.encoder_dims=[8]", "adapt.student.iterations=2", "adapt.student.eval_every=1",
       "adapt.student.model.embed_dims=[8]", "adapt.student.model.conv=[[8,3,1]]"]


def _events(path: Path) -> EventAccumulator:
    ea = EventAccumulator(str(path))
    ea.Reload()
    return ea


def _series(ea: EventAccumulator, tag: str) -> list[tuple[int, float]]:
    return [(e.step, e.value) for e in ea.Scalars(tag)]


def _train(out: Path, *extra: str) -> None:
    res = subprocess.run([sys.executable, "-m", "transfer.cli", "train", *TINY, f"run_dir={out}", *extra],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]


@pytest.mark.slow
def test_training_chunks_write_nominal_checks_and_curriculum_beside_rsl_rls_scalars(tmp_path):
    _train(tmp_path, "dr=wide", "max_iterations=2", "eval_every=1")  # wide has a terrain curriculum
    history = json.loads((tmp_path / "results.json").read_text())["history"]
    ea = _events(tmp_path)
    assert "Loss/value" in ea.Tags()["scalars"]  # rsl_rl's own, in the same event directory
    # step: rsl_rl's iteration index of the chunk's last iteration (its model_<it>.pt)
    steps = [r["iteration"] - 1 for r in history]
    assert steps == [0, 1]
    for tag, key in [("s2r/nominal_success", "success_rate"), ("s2r/nominal_speed_cm_s", "speed_cm_s"),
                     ("s2r/curriculum/level", "curriculum_level"), ("s2r/curriculum/factor", "curriculum_factor"),
                     ("s2r/wall_time_s", "wall_time_s"), ("s2r/exploration/joint_std", "joint_std")]:
        got = _series(ea, tag)
        assert [s for s, _ in got] == steps, tag
        assert [v for _, v in got] == pytest.approx([r[key] for r in history], rel=1e-6), tag
    assert [v for _, v in _series(ea, "s2r/curriculum/level")] == [1, 2]  # the level widened twice
    import torch

    saved = torch.load(tmp_path / "model_1.pt", weights_only=False)["actor_state_dict"]["distribution.std_param"]
    assert history[-1]["joint_std"] == pytest.approx(float(saved.mean()), rel=1e-6)  # the std the actor samples with
    assert "swing_std" not in history[-1]  # no gait actions
    assert [s for s, _ in _series(ea, "s2r/nominal_success/time")] == [int(r["wall_time_s"]) for r in history]


@pytest.mark.slow
def test_rma_training_writes_the_teachers_and_the_students_checks(tmp_path):
    _train(tmp_path, *RMA)
    results = json.loads((tmp_path / "results.json").read_text())
    for path, phase in [(tmp_path / "teacher", "teacher"), (tmp_path, "student")]:
        got = _series(_events(path), "s2r/nominal_success")
        want = [(r["iteration"] - 1, r["success_rate"]) for r in results[phase]["history"]]
        assert [s for s, _ in got] == [s for s, _ in want], phase
        assert [v for _, v in got] == pytest.approx([v for _, v in want], rel=1e-6), phase


class _NotTensorBoard:
    """A rsl_rl LogWriter (W&B, Neptune): closed when learn() returns, so not written to."""

    def add_scalar(self, *args):
        raise AssertionError("wrote to a closed LogWriter")


def test_a_non_tensorboard_writer_gets_event_files_of_ours_and_no_writer_gets_nothing(tmp_path):
    from policies.tb_scalars import write_chunk

    row = {"iteration": 5, "success_rate": 0.5, "speed_cm_s": 7.5, "wall_time_s": 12.0}
    runner = SimpleNamespace(current_learning_iteration=4,
                             logger=SimpleNamespace(writer=_NotTensorBoard(), log_dir=str(tmp_path / "a")))
    write_chunk(runner, row, time_to_walk_s=3.0)
    ea = _events(tmp_path / "a")
    assert _series(ea, "s2r/nominal_success") == [(4, 0.5)]
    assert _series(ea, "s2r/time_to_walk_s") == [(4, 3.0)]
    assert _series(ea, "s2r/nominal_speed_cm_s/time") == [(12, 7.5)]
    runner.logger = SimpleNamespace(writer=None, log_dir=str(tmp_path / "b"))  # a non-zero rank
    write_chunk(runner, row)
    assert not (tmp_path / "b").exists()


def _eval_run(root: Path, name: str, seed: int, method: str, success: list[bool]) -> None:
    run = root / name
    (run / ".hydra").mkdir(parents=True)
    (run / "config.yaml").write_text(f"seed: {seed}\nmethod: {method}\nrun_dir: {run}\n")
    (run / ".hydra" / "overrides.yaml").write_text(f"- seed={seed}\n- episodes=2\n- run_dir={run}\n")
    rows = [{"robot": "littledog", "target": "t", "member": "m", "method": method, "episode": e,
             "success": ok, "speed_cm_s": 5.0 + e, "distance_m": 1.0, "fell": False, "time_to_fall_s": None,
             "tracking_error_cm_s": 1.0, "return": 1.0, "energy_j": 1.0} for e, ok in enumerate(success)]
    (run / "episodes.json").write_text(json.dumps(rows))


def _hparams(ea: EventAccumulator) -> dict:
    from tensorboard.plugins.hparams.plugin_data_pb2 import HParamsPluginData

    content = ea.PluginTagToContent("hparams")["_hparams_/session_start_info"]
    hp = HParamsPluginData.FromString(content).session_start_info.hparams
    return {k: v.WhichOneof("kind") and getattr(v, v.WhichOneof("kind")) for k, v in hp.items()}


def test_report_exports_one_hparams_session_per_row_with_its_metrics(tmp_path):
    from transfer.apps.report_runs import main

    _eval_run(tmp_path, "0_seed=0", 0, "trot", [True, True])
    _eval_run(tmp_path, "1_seed=1", 1, "trot", [True, False])
    _eval_run(tmp_path, "2_seed=0", 0, "dr", [False, False])
    main([str(tmp_path), "--tensorboard"])
    main([str(tmp_path), "--tensorboard"])  # a re-export replaces the first
    rows = json.loads((tmp_path / "report" / "results.json").read_text())["rows"]
    runs = sorted(p for p in (tmp_path / "tensorboard").iterdir())
    assert len(runs) == len(rows) == 4  # trot and dr, on member m and pooled
    for run, row in zip(runs, rows):
        assert len(list(run.glob("events.out.tfevents.*"))) == 1
        ea = _events(run)
        hp = _hparams(ea)
        assert {k: hp[k] for k in ("robot", "target", "member", "method")} == \
            {k: row[k] for k in ("robot", "target", "member", "method")}
        assert hp["seed"] == ("0,1" if row["method"] == "trot" else "0") and hp["episodes"] == "2"
        assert "run_dir" not in hp
        assert _series(ea, "s2r/success_rate") == [(0, pytest.approx(row["success_rate"]))]
        assert _series(ea, "s2r/speed_cm_s") == [(0, pytest.approx(row["speed_cm_s"]))]
    assert [r["success_rate"] for r in rows if r["member"] == "m"] == [0.75, 0.0]
