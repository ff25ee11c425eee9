"""Checkpoints of a training run: safe to load, whole when written, and a history that survives a resume.

    make_saves_atomic(runner)          # model_<it>.pt and best.pt appear whole or not at all
    load_checkpoint(runner, path)      # weights_only=True: a pickle that would run code is refused
    state = TrainState.load(out)       # best score, time to walk, wall time and history so far
    state.save(out)

rsl_rl's `OnPolicyRunner.save` writes with `torch.save` in place and its `load` unpickles
with `weights_only=False`. The runner is used as is; its `save` is wrapped so that the
file is written under a temporary name and renamed (`transfer.files.atomic_path`), and
loading goes through `load_checkpoint`. `train_state.json` is rewritten, atomically,
after every chunk of training, so a resumed run continues its best score (best.pt is
not replaced by a worse policy), its time to walk and its history, and a killed run
keeps what it had done.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch

from robots.errors import UserError
from transfer.files import atomic_path, write_json

STATE_FILE = "train_state.json"


def completed_iterations(runner) -> int:
    """How many learning iterations the runner has run (rsl_rl 6 counts the last one's index, None before any)."""
    it = runner.current_learning_iteration
    return 0 if it is None else int(it) + 1


def make_saves_atomic(runner) -> None:
    """Wrap runner.save(path, infos) so that a kill never leaves a cut checkpoint under its name."""
    save = runner.save

    def atomic_save(path: str, infos: dict | None = None) -> None:
        with atomic_path(Path(path)) as tmp:
            save(str(tmp), infos)

    runner.save = atomic_save


def read_checkpoint(path: Path) -> dict:
    """torch.load(weights_only=True); UserError (one line) for a cut file or a pickle that runs code."""
    try:
        state = torch.load(path, weights_only=True, map_location="cpu")
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, OSError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise UserError(f"{path}: refused to load, not a plain checkpoint of tensors ({first}); "
                        f"delete it or train again") from None
    if not isinstance(state, dict):
        raise UserError(f"{path}: not a checkpoint (a {type(state).__name__}, not a dict of state dicts)")
    return state


def load_checkpoint(runner, path: Path) -> None:
    """Load a checkpoint into the runner (its models, optimizer and iteration) without unpickling code."""
    state = read_checkpoint(path)
    if runner.alg.load(state, None, True):
        runner.current_learning_iteration = state["iter"]


@dataclass
class TrainState:
    """What a run has done so far, across resumes: `train_state.json` in its directory."""

    best_success: float = -1.0
    time_to_walk_s: float | None = None  # training wall time when nominal success first reached the bar
    wall_time_s: float = 0.0  # training wall time of every session of this run
    history: list[dict[str, Any]] = field(default_factory=list)

    @staticmethod
    def load(out: Path) -> TrainState:
        path = Path(out) / STATE_FILE
        if not path.is_file():
            return TrainState()
        try:
            return TrainState(**json.loads(path.read_text()))
        except (json.JSONDecodeError, TypeError) as e:
            raise UserError(f"{path}: unreadable ({e}); delete it to resume without the earlier history") from None

    def save(self, out: Path) -> None:
        write_json(Path(out) / STATE_FILE, asdict(self), indent=1)
