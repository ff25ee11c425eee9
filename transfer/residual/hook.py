"""The augmented simulator: a Sim step hook that adds the gated residual torque.

    hook = ResidualHook(ResidualModel.load("residual.pt"))      # or residual_hook(path)
    sim = Sim(graph, 512, step_hooks=[hook])                     # MuJoCo + Δ
    env = LocomotionEnv(graph, task, 512, step_hooks=(residual_hook("residual.pt"),))  # for training

Before every control step (after the step's controls are written, as `Sim.step` runs
its step hooks) the hook computes the features of each environment's state and command,
and writes τ_residual into `sim.qfrc_applied` on the actuated joints' dofs; MuJoCo adds
it in every physics substep of the control step. It owns those entries of
`qfrc_applied` (nothing else in the package writes it). Where the gate is 0, or the
model predicts 0, it writes +0.0, MuJoCo's own default: the simulation is then
bit-identical to one without the hook.

The `dctrl` feature needs the previous command: the hook keeps it per environment, and
takes an environment's current command instead when its time went backwards or
restarted (a reset), as replays do with `start(prev_ctrl)`. The layout is resolved
against the first Sim the hook sees, by joint name, so one model file serves any Sim of
the robot (and, for the body-graph model, of another robot).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from transfer.residual.features import JointLayout
from transfer.residual.model import ResidualModel

log = logging.getLogger(__name__)


class ResidualHook:
    """`(sim, rng) -> None`: τ_residual into qfrc_applied before each control step."""

    def __init__(self, model: ResidualModel):
        self.model = model
        self.layout: JointLayout | None = None
        self._prev: np.ndarray | None = None
        self._time: np.ndarray | None = None
        self.last: dict[str, np.ndarray] = {}  # the last predict() output: tau, mean, std, gate

    def bind(self, sim) -> JointLayout:
        if self.layout is None:
            self.layout = JointLayout.from_model(sim.graph, sim.model)
            self.model.check_layout(self.layout)
        return self.layout

    def start(self, prev_ctrl: np.ndarray) -> None:
        """Replays: the command before the first step, (num_envs, nu)."""
        self._prev = np.array(prev_ctrl, dtype=float)
        self._time = None

    def __call__(self, sim, rng: np.random.Generator) -> None:
        layout = self.bind(sim)
        ctrl = np.array(sim.ctrl)
        time = np.array(sim.time)
        if self._prev is None or self._prev.shape != ctrl.shape:
            self._prev = ctrl.copy()
        elif self._time is not None:
            fresh = time <= self._time
            self._prev[fresh] = ctrl[fresh]
        out = self.model.predict(layout, sim.qpos, sim.qvel, ctrl, self._prev)
        sim.qfrc_applied[:, layout.dof] = out["tau"]
        self.last = out
        self._prev, self._time = ctrl, time


def residual_hook(path: str | Path) -> ResidualHook:
    """A ResidualHook for the model file at path (`s2r residual fit`)."""
    model = ResidualModel.load(path)
    log.info("residual %s (%s, fitted on %s) active in the simulator", path, model.kind,
             model.config.get("robot", "?"))
    return ResidualHook(model)
