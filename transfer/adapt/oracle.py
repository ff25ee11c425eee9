"""The oracle of the adaptation study: the privileged teacher told each member's true Params.

    teacher = Oracle.load(run_dir / "teacher")
    make = teacher.factory(member.pset, command=(0.10, 0.0))   # ControllerFactory for one member
    rows = evaluate(graph, one_member_target, make, "oracle", episodes, seed)

`transfer.evaluate` calls the factory with `(graph, sim.model)` once per Sim, and one
Sim may hold several members (each environment on its member's model, Params compiled
in), so the true Params cannot be read from `model`. The oracle is therefore built per
member, from the member's ParameterSet resolved against the robot's nominal compiled
model (`PrivilegedParams.of_parameter_set`), exactly what a member's model holds;
`transfer.apps.adapt_eval` evaluates each member as a one-member target for that reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from transfer.parameter_set import ParameterSet
from transfer.privileged import PrivilegedParams


class WithContext(torch.nn.Module):
    """A teacher fed a fixed privileged vector u (every environment) alongside its observations."""

    def __init__(self, teacher: torch.nn.Module, u: np.ndarray, group: str = "privileged"):
        super().__init__()
        self.teacher = teacher
        self.group = group
        self.u: torch.Tensor
        self.register_buffer("u", torch.as_tensor(np.asarray(u), dtype=torch.float32))

    def forward(self, obs: TensorDict) -> torch.Tensor:
        n = obs.batch_size[0]
        full = TensorDict({**{k: obs[k] for k in obs.keys()}, self.group: self.u.expand(n, -1)}, batch_size=[n])
        return self.teacher(full)


@dataclass(frozen=True)
class Oracle:
    """A trained teacher and its privileged layout, loaded from its run directory."""

    actor: torch.nn.Module
    info: dict
    layout: PrivilegedParams

    @staticmethod
    def load(run_dir: Path) -> Oracle:
        from policies.adapt_train import privileged_layout
        from policies.controller import load_actor

        actor, info = load_actor(Path(run_dir))
        return Oracle(actor, info, privileged_layout(info))

    def factory(self, pset: ParameterSet, command: tuple[float, float]):
        """A ControllerFactory that tells the teacher pset's Params (nominal elsewhere)."""
        from policies.controller import PolicyController
        from policies.deploy import task_of

        task = task_of(self.info)

        def make(graph, model):
            # never `model`: it may carry the Params already; relative values need the nominal
            u = self.layout.of_parameter_set(graph.compile(), pset)
            return PolicyController(graph, model, WithContext(self.actor, u), task, command)

        return make
