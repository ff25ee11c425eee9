"""Sweeps beyond joblib, run as a user runs them (`s2r ... -m` in a scratch directory):
a local Ray instance, an Optuna study scored by a results.json figure, and a Slurm job
array submitted to a stand-in `sbatch` that runs the array here."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from robots.errors import UserError
from transfer.apps.sweep_objective import objective_value


def s2r(*args: str, cwd: Path, env: dict[str, str] | None = None, timeout: int = 300) -> subprocess.CompletedProcess:
    """`s2r args` in cwd, with an empty user robot directory; never raises."""
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots"), **(env or {})}
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def results(job: Path) -> dict:
    return json.loads((job / "results.json").read_text())


@pytest.mark.slow
def test_ray_sweep_runs_each_job_in_a_worker_and_skips_finished_ones(tmp_path):
    sweep = tmp_path / "sweep"
    finished = sweep / "2_duration_s-0.4_robot-hopper_video-False"  # as an earlier run of this sweep left it
    finished.mkdir(parents=True)
    (finished / "results.json").write_text('{"sentinel": true}')
    r = s2r("run", "-m", "robot=hopper", "duration_s=0.2,0.3,0.4", "video=false", "hydra/launcher=ray",
            "hydra.launcher.ray.init.num_cpus=2", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Ray Launcher is launching 3 jobs" in r.stdout + r.stderr
    assert "validated against ConfigStore schema" not in r.stderr  # our ray.yaml replaces the plugin's quietly
    for num, duration in ((0, 0.2), (1, 0.3)):
        job = sweep / f"{num}_duration_s-{duration}_robot-hopper_video-False"
        res = results(job)
        assert res["robot"] == "hopper" and res["duration_s"] == duration and res["falls"] == 0
        assert (job / "config.yaml").is_file() and not (job / "error.txt").exists()
    assert results(finished) == {"sentinel": True}
    assert "it finished in an earlier run of this sweep" in (finished / "run.log").read_text()


TINY_HOPPER_DR = ["seeds=1", "source.narrow_traj=4", "source.wide_terrains=2", "source.wide_traj_per_terrain=2",
                  "source.steps=800", "target.eval_traj=1", "target.horizon=100", "target.stride=100",
                  "target.contact_horizon=100", "target.contact_stride=100"]


@pytest.mark.slow
def test_optuna_search_over_the_source_width_writes_the_best_trial_and_resumes(tmp_path):
    sweep = tmp_path / "study"

    def study(n_trials: int) -> subprocess.CompletedProcess:
        return s2r("experiment", "hopper_dr", "-m", "hydra/sweeper=search",
                   "hydra.callbacks.objective.key=wide_error_m", f"hydra.sweeper.n_trials={n_trials}",
                   "source.vz0_m_s.0=interval(1.5,4.5)", *TINY_HOPPER_DR, f"hydra.sweep.dir={sweep}", cwd=tmp_path)

    r = study(2)
    assert r.returncode == 0, r.stderr[-3000:]
    first = {t.name: (t / "results.json").read_text() for t in sweep.iterdir() if (t / "results.json").is_file()}
    assert sorted(first) == ["0", "1"]
    # the seeded sampler proposes the same trials again: the finished ones are scored from their
    # results.json, not re-run, and the study goes on from there
    r = study(3)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (r.stdout + r.stderr).count("it finished in an earlier run of this sweep") == 2
    assert all((sweep / name / "results.json").read_text() == text for name, text in first.items())
    trials = sorted(p for p in sweep.iterdir() if (p / "results.json").is_file())
    assert [t.name for t in trials] == ["0", "1", "2"]
    scored = {yaml.safe_load((t / "config.yaml").read_text())["source"]["vz0_m_s"][0]: results(t)["wide_error_m"]
              for t in trials}
    assert len(scored) == 3 and all(1.5 <= lo <= 4.5 for lo in scored)
    best_lo = min(scored, key=scored.__getitem__)
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert best["best_params"] == {"source.vz0_m_s.0": pytest.approx(best_lo)}
    assert best["best_value"] == pytest.approx(scored[best_lo])


@pytest.mark.slow
def test_a_misspelt_objective_key_stops_the_study_with_one_line(tmp_path):
    r = s2r("run", "-m", "hydra/sweeper=search", "hydra.callbacks.objective.key=speed_cm_sec", "robot=hopper",
            "video=false", "hydra.sweeper.n_trials=1", "duration_s=interval(0.1,0.2)",
            f"hydra.sweep.dir={tmp_path / 'study'}", cwd=tmp_path)
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("s2r: error: objective key 'speed_cm_sec'") and "did you mean 'speed_cm_s'" in last
    assert "Traceback" not in r.stderr


def test_objective_value_walks_results_and_names_what_is_wrong(tmp_path):
    (tmp_path / "results.json").write_text(json.dumps(
        {"wide_error_m": 0.25, "rows": [{"speed_cm_s": 9.5}], "diverged": None, "ok": True}))
    assert objective_value(tmp_path, "wide_error_m") == 0.25
    assert objective_value(tmp_path, "rows.0.speed_cm_s") == 9.5
    with pytest.raises(UserError, match=r"results.json has no 'wide_eror_m' \(did you mean 'wide_error_m'\?\)"):
        objective_value(tmp_path, "wide_eror_m")
    with pytest.raises(UserError, match=r"rows has no '1' \(a list\)"):
        objective_value(tmp_path, "rows.1.speed_cm_s")
    for key in ("diverged", "ok", "rows"):  # NaN is written as null; a bool or a list is no objective
        with pytest.raises(UserError, match=f"objective key '{key}' .* is .*: an objective is a finite number"):
            objective_value(tmp_path, key)
    failed = tmp_path / "failed"
    failed.mkdir()
    (failed / "error.txt").write_text("duration_s=0: must be > 0\n")
    with pytest.raises(UserError, match=r"no results.json, so no objective \(error.txt: duration_s=0: must be > 0\)"):
        objective_value(failed, "wide_error_m")


# A stand-in Slurm: `sbatch` keeps its argv and the submission file, answers as Slurm does,
# then runs the array's tasks one after the other in the background, each with the
# environment Slurm gives a task, through `srun` (which drops its own flags).
FAKE_SBATCH = r"""#!/bin/bash
dir="$FAKE_SLURM_DIR"
printf '%s\n' "$@" > "$dir/sbatch_argv.txt"
script="${@: -1}"
cp "$script" "$dir/submission.sh"
last=$(sed -n 's/^#SBATCH --array=0-\([0-9]*\).*/\1/p' "$script")
folder=$(awk '/^srun /{print $NF}' "$script")
(
  for i in $(seq 0 "${last:-0}"); do
    id="4242_$i"
    for _ in $(seq 600); do [ -e "${folder//%j/$id}/${id}_submitted.pkl" ] && break; sleep 0.1; done
    SLURM_JOB_ID=$((4243 + i)) SLURM_ARRAY_JOB_ID=4242 SLURM_ARRAY_TASK_ID=$i SLURM_NTASKS=1 SLURM_PROCID=0 \
      SLURM_LOCALID=0 SLURM_NODEID=0 SLURM_JOB_NUM_NODES=1 SLURM_JOB_NODELIST=localhost \
      bash "$script" > "$dir/task_$i.log" 2>&1
  done
) < /dev/null > /dev/null 2>&1 &
echo "Submitted batch job 4242"
"""
FAKE_SRUN = """#!/bin/bash
while [ $# -gt 0 ]; do case "$1" in --output|--error) shift 2;; --*) shift;; *) break;; esac; done
exec "$@"
"""
FAKE_SACCT = """#!/bin/bash
echo 'JobID|State|NodeList'
"""


@pytest.mark.slow
def test_slurm_sweep_submits_one_array_with_the_configured_resources(tmp_path):
    bin_dir, slurm = tmp_path / "bin", tmp_path / "slurm"
    bin_dir.mkdir()
    slurm.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH), ("srun", FAKE_SRUN), ("sacct", FAKE_SACCT)):
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(stat.S_IRWXU)
    sweep = tmp_path / "sweep"
    r = s2r("run", "-m", "robot=hopper,littledog", "duration_s=0.2", "video=false", "hydra/launcher=slurm",
            "hydra.launcher.partition=debug", "hydra.launcher.cpus_per_task=2", "hydra.launcher.timeout_min=7",
            f"hydra.sweep.dir={sweep}", cwd=tmp_path,
            env={"PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "FAKE_SLURM_DIR": str(slurm)})
    logs = "".join(p.read_text() for p in sorted(slurm.glob("task_*.log")))
    assert r.returncode == 0, r.stderr[-3000:] + logs[-3000:]
    script = (slurm / "submission.sh").read_text()
    flags = {line.removeprefix("#SBATCH ") for line in script.splitlines() if line.startswith("#SBATCH ")}
    assert {"--partition=debug", "--cpus-per-task=2", "--time=7", "--array=0-1%2", "--mem=16GB", "--nodes=1",
            "--ntasks-per-node=1", "--job-name=run"} <= flags
    srun = next(line for line in script.splitlines() if line.startswith("srun "))
    assert srun.endswith(f"{sys.executable} -u -m submitit.core._submit {sweep}/.submitit/%j")
    (submitted,) = (slurm / "sbatch_argv.txt").read_text().split()  # sbatch FILE: the flags live in the file
    assert Path(submitted).parent == sweep / ".submitit" and submitted.endswith(".sh")
    for num, robot in ((0, "hopper"), (1, "littledog")):
        job = sweep / f"{num}_duration_s-0.2_robot-{robot}_video-False"
        assert results(job)["robot"] == robot
        assert f"robot={robot}" in yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
