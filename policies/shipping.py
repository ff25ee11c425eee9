"""Ship a trained run as a small checkpoint directory: the deployed actor's weights and what made them.

    ship_run(Path("outputs/demo/.../policy"), Path("checkpoints/demo/littledog/dr"),
             made_by={"command": "s2r demo retrain=true", "seed": 0})
    from_run(Path("checkpoints/demo/littledog/dr"), target)     # deploys like any run directory

A shipped directory is a run directory that `policies.deploy.from_run` and
`policies.controller.load_actor` read as they read `s2r train`'s: `policy.json` and a
`best.pt` holding only the deployed actor's state dict (no optimizer, no critic: a
fraction of the training checkpoint's size), plus `config.yaml` and `results.json` of the
training and `made_by.json`: the command, the seed, the code revision and the installed
versions that made it (`transfer.files.provenance`).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import torch

from policies.checkpoints import read_checkpoint
from policies.controller import deployed_checkpoint
from transfer.files import atomic_write_text, provenance

SHIPPED_FILES = ("policy.json", "config.yaml", "results.json")
"""Copied from the run as they are (those that exist); policy.json is required."""


def ship_run(run_dir: Path, dest: Path, made_by: dict[str, Any]) -> Path:
    """Write run_dir's deployed actor and its records into dest (replaced if it exists); dest."""
    run_dir, dest = Path(run_dir), Path(dest)
    info = json.loads((run_dir / "policy.json").read_text())
    key = info.get("state_key", "actor_state_dict")
    state = read_checkpoint(deployed_checkpoint(run_dir))
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    torch.save({key: state[key], "iter": state.get("iter")}, tmp / "best.pt")
    for name in SHIPPED_FILES:
        if (run_dir / name).is_file():
            shutil.copy2(run_dir / name, tmp / name)
    record = {**made_by, "from_run": str(run_dir), "checkpoint": deployed_checkpoint(run_dir).name, **provenance()}
    atomic_write_text(tmp / "made_by.json", json.dumps(record, indent=2) + "\n")
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)
    return dest


def made_by(dest: Path) -> dict[str, Any]:
    """The made_by.json of a shipped directory ({} when there is none)."""
    path = Path(dest) / "made_by.json"
    return json.loads(path.read_text()) if path.is_file() else {}
