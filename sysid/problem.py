"""SysidProblem: what a system-identification method is given, checked once.

    problem = build_problem(graph, episodes, ["joint/.*/damping", "body/trunk/mass"],
                            window_s=0.5, noise=Noise(qpos=1e-3, qvel=2e-2))
    estimate = fit_trajectory(problem, rng)       # or estimate_delay, fit_regressor

A problem holds the robot, the model the logs were recorded on (the robot on the
ground, or hung from its base: `sysid.data.model_for`), the logged episodes with their
columns in model order, the Params to fit (one number per address: `sysid.params`),
and the windows the trajectory methods replay (short, each started from a logged state:
`sysid.data`). Every check on the input happens here, so the methods only compute:
a log of another robot, a missing signal, a Param that names nothing or cannot be
fitted, two addresses naming one element, a log too short, all one-line UserErrors.

`values` (the `set=` of `s2r sysid`) is written into that model before anything reads it:
the nominal values a fit starts from and its priors are centred on, and the value of
every Param not fitted. The regressor reads the robot's structure from the spec, which
`values` leave alone.

`noise` is the sensor noise the residual is weighted by (1/std per signal); the size of
the intervals does not depend on it, since the residual variance is re-estimated from
the fit, but the balance between positions and velocities does.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError
from robots.graph import BodyGraph
from sysid import data
from sysid.data import Window
from sysid.params import FitParam, fit_params
from transfer.parameter_set import ParameterSet
from transfer.rollouts import Episode


@dataclass(frozen=True)
class Noise:
    """Sensor noise standard deviations of the logged state."""

    qpos: float = 1e-3
    """[rad] for hinges, [m] for positions, [rad] for orientations."""
    qvel: float = 2e-2
    """[rad/s] and [m/s]."""


@dataclass(frozen=True)
class SysidProblem:
    """A checked system-identification problem (see the module docstring)."""

    graph: BodyGraph
    model: mujoco.MjModel
    """The nominal model the logs were recorded on (world or hung rig)."""
    spec: mujoco.MjSpec
    """Its spec (for mujoco.sysid, which keeps one per model)."""
    episodes: tuple[Episode, ...]
    """The logs, columns in model order."""
    params: tuple[FitParam, ...]
    windows: tuple[Window, ...]
    substeps: int
    """Physics steps per logged row."""
    noise: Noise

    @property
    def fixed_base(self) -> bool:
        return not np.any(self.model.jnt_type == mujoco.mjtJoint.mjJNT_FREE.value)

    @property
    def duration_s(self) -> float:
        return float(sum(ep.duration_s for ep in self.episodes))

    def param(self, address: str) -> FitParam:
        return next(p for p in self.params if p.address == address)

    def truth(self, address: str) -> float | None:
        """The fitted number in force when the logs were recorded, if they say (meta.params, under
        this address or another naming the same elements: body/@base/mass for body/trunk/mass)."""
        fp = self.param(address)
        found = []
        for ep in self.episodes:
            key = address if address in ep.meta.params else next((k for k in ep.meta.params if self._same(k, fp)), None)
            if key is not None:
                found.append(fp.number(ep.meta.params[key]))
        numbers = [f for f in found if f is not None]
        if not found or len(numbers) < len(found) or not np.allclose(numbers, numbers[0]):
            return None
        return numbers[0]


    def _same(self, key: str, fp: FitParam) -> bool:
        from robots.errors import UserError
        from robots.params import resolve

        try:
            other = resolve(key, self.model)
        except UserError:
            return False
        return (other.kind, other.attr, tuple(other.names)) == (fp.param.kind, fp.param.attr, tuple(fp.param.names))


def build_problem(
    graph: BodyGraph,
    episodes: Sequence[Episode],
    params: Sequence[str],
    window_s: float = 0.5,
    bounds: Mapping[str, Sequence[float]] | None = None,
    noise: Noise = Noise(),
    max_windows: int | None = None,
    needs: Sequence[str] = (),
    values: ParameterSet | None = None,
) -> SysidProblem:
    """Check the logs and the Params against the robot; the one place input is validated.

    Args:
        graph: the robot the logs are of.
        episodes: one or more logged episodes (`transfer.rollouts.Episode`).
        params: Param addresses to fit, one number each.
        window_s: length of the windows the trajectory methods replay [s].
        bounds: prior ranges {address: [low, high]} overriding `sysid.params`' defaults.
        noise: sensor noise standard deviations, for weighting.
        max_windows: keep at most this many windows, spread evenly (runtime).
        needs: signals a method needs beyond time, qpos, qvel, ctrl (`actuator_force`).
        values: Params written into the replay model first (see the module docstring).

    Raises:
        UserError: any input that does not fit (see the module docstring).
    """
    if not episodes:
        raise UserError("no logs given; logs=[path.mcap, ...]")
    if window_s <= 0:
        raise UserError(f"window_s={window_s:g} must be > 0 [s]")
    if noise.qpos <= 0 or noise.qvel <= 0:
        raise UserError(f"noise std must be > 0 (qpos {noise.qpos:g}, qvel {noise.qvel:g}): a guess will do")
    for i, ep in enumerate(episodes):
        if ep.meta.robot != graph.name:
            raise UserError(f"logs[{i}] is a log of robot {ep.meta.robot!r}, not {graph.name!r}; "
                            f"run with robot={ep.meta.robot}")
    model, spec = data.model_for(graph, episodes)
    if values:
        for param, v in values.resolved(model):
            param.write_model(model, v)
        mujoco.mj_setConst(model, mujoco.MjData(model))
    checked = tuple(data.checked(ep, graph, model, i, needs) for i, ep in enumerate(episodes))
    steps = {data.substeps(ep, model) for ep in checked}
    if len(steps) > 1:
        raise UserError(f"the logs have different rates ({sorted(steps)} physics steps per row); fit them separately")
    substeps = steps.pop()
    fitted = fit_params(params, model, bounds)
    _check_welded(fitted, model)
    rows = max(1, int(round(window_s / checked[0].meta.control_dt_s)))
    windows = data.cut(checked, rows, data.history_rows(model, substeps), max_windows)
    return SysidProblem(graph, model, spec, checked, fitted, windows, substeps, noise)


def _check_welded(params: Sequence[FitParam], model: mujoco.MjModel) -> None:
    """A body welded to the world moves nothing: its mass cannot be informed by any log."""
    for fp in params:
        if fp.param.kind != "body":
            continue
        for name in fp.param.names:
            b = model.body(name).id
            if not _moves(model, b):
                raise UserError(
                    f"Param {fp.address!r}: body {name!r} is welded to the world in these logs "
                    "(the robot is hung by it), so no logged signal depends on its mass; drop it "
                    "or fit it from logs of the robot on the ground"
                )


def _moves(model: mujoco.MjModel, body: int) -> bool:
    while body > 0:
        if model.body_jntnum[body] > 0:
            return True
        body = model.body_parentid[body]
    return False
