"""Periodic held-out checks during training: the policy so far on a target's members.

    check = HeldoutCheck(target, every=10, episodes=2)     # s2r train heldout_target=littledog_b
    if check.due(chunk):
        row["heldout"] = check.run(graph, actor, task, seed)

A check evaluates the current policy on every member of the target (`transfer.evaluate`,
at the target's command speed) and returns the pooled success and the success per
board class. It is a measurement only: the checkpoint kept (`best.pt`) is still chosen
on the nominal check, never on held-out targets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from policies.controller import PolicyController
from transfer.evaluate import evaluate
from transfer.targets import Target


@dataclass(frozen=True)
class HeldoutCheck:
    """Which target, how often (in chunks of `eval_every` iterations), how many episodes per member."""

    target: Target
    every: int = 10
    episodes: int = 2

    def due(self, chunk: int) -> bool:
        """Whether chunk (1 for the first) ends with a held-out check."""
        return chunk % self.every == 0

    def run(self, graph, actor, task, seed: int) -> dict:
        """{target, episodes, success_rate, per_class: {board class: success}, speed_cm_s} of the policy now."""
        command = (self.target.command_speed_cm_s / 100.0, 0.0)
        rows = evaluate(graph, self.target, lambda g, m: PolicyController(g, m, actor, task, command),
                        "policy", self.episodes, seed)
        ok = np.array([r["success"] for r in rows], float)
        per_class: dict[str, list[float]] = {}
        for r in rows:
            per_class.setdefault(r["board"], []).append(float(r["success"]))
        speeds = [r["speed_cm_s"] for r in rows if np.isfinite(r["speed_cm_s"])]
        return {"target": self.target.name, "episodes": len(rows), "success_rate": float(ok.mean()),
                "per_class": {k: float(np.mean(v)) for k, v in per_class.items()},
                "speed_cm_s": float(np.mean(speeds)) if speeds else float("nan")}
