"""A shipped checkpoint deploys the same actor as its run, is smaller, and says what made it."""

import subprocess
import sys

import pytest
import torch
from tensordict import TensorDict

from policies.controller import load_actor
from policies.shipping import made_by, ship_run

TINY = ["num_envs=16", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.5", "nthread=1",
        "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]",
        "max_iterations=2", "eval_every=2"]


@pytest.mark.slow
def test_a_shipped_run_deploys_the_same_actor_and_records_its_maker(tmp_path):
    run = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "transfer.cli", "train", *TINY, f"run_dir={run}"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    dest = ship_run(run, tmp_path / "shipped" / "dr", {"command": "s2r demo retrain=true", "seed": 0})
    trained, info = load_actor(run)
    shipped, shipped_info = load_actor(dest)
    assert shipped_info == info
    obs = TensorDict({"policy": torch.randn(7, info["obs_dims"]["policy"])}, batch_size=[7])
    with torch.inference_mode():
        assert torch.equal(trained(obs), shipped(obs))
    record = made_by(dest)
    assert record["command"] == "s2r demo retrain=true" and record["seed"] == 0
    assert set(record["revision"]) == {"commit", "dirty"} and record["packages"]["torch"]
    biggest = max(p.stat().st_size for p in run.glob("model_*.pt"))
    assert (dest / "best.pt").stat().st_size < biggest
    assert (dest / "config.yaml").is_file() and not list(dest.parent.glob("*.tmp"))
