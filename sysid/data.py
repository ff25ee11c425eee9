"""Logged episodes checked against a model, and the short windows a fit replays.

    model, spec = model_for(graph, episodes)     # the world model, or the hung rig
    eps = [checked(ep, graph, model, i) for i, ep in enumerate(episodes)]
    windows = cut(eps, rows=50, skip=history_rows(model, substeps=5))
    state = initial_state(model, data, eps[w.episode], w.start)   # transfer.replay.logged_state
    ctrl = physics_ctrl(eps[w.episode], w, substeps=5)            # (rows * 5 + 1, nu)

An open-loop replay of a long log drifts under any mismatch, so a fit replays short
windows, each started from a logged state with its actuator delay history rebuilt
(`transfer.replay`, the one replay of a logged state). Replaying the exact model from
such a state reproduces a noiseless log to rounding (1e-15). Windows start late enough
for the buffer to be covered by the log.

Which model: a log whose joints include the robot's free joint is of the robot on the
ground (`graph.world_spec()`); one without it is of the robot hung from its base, as
`s2r rollout controller.base=fixed` records it (`transfer.excitation.fixed_base`). Columns are mapped to the model's order by the names in
`meta.joint_names` / `meta.actuator_names` when the log has them.

Mistakes are one-line UserErrors: a log of another robot, missing or misshapen signals,
joints the model does not have, non-uniform time stamps, a rate that is not a whole
number of physics steps, NaNs, a log too short for one window.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean
from robots.graph import BodyGraph
from transfer.excitation import fixed_base
from transfer.replay import logged_state
from transfer.rollouts import REQUIRED_SIGNALS, Episode

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_FREE = mujoco.mjtJoint.mjJNT_FREE.value


@dataclass(frozen=True)
class Window:
    """Rows start..start+rows of one episode: replayed from the state at row start."""

    episode: int
    start: int
    rows: int


def model_for(graph: BodyGraph, episodes: Sequence[Episode]) -> tuple[mujoco.MjModel, mujoco.MjSpec]:
    """The model the logs were recorded on: the robot on the ground, or hung (see module doc)."""
    free = [graph.robot_model.joint(j).name for j in range(graph.robot_model.njnt)
            if graph.robot_model.jnt_type[j] == _FREE]
    hung = [bool(free) and _lacks_free_joint(ep, free[0], graph) for ep in episodes]
    if any(hung) and not all(hung):
        raise UserError("some logs are of the robot on the ground and some of it hung (no free joint); fit them separately")
    spec = fixed_base(graph).world_spec() if hung and hung[0] else graph.world_spec()
    return spec.compile(), spec


def _lacks_free_joint(ep: Episode, free: str, graph: BodyGraph) -> bool:
    if ep.meta.joint_names:
        return free not in ep.meta.joint_names
    return ep.signals["qpos"].shape[1] == graph.robot_model.nq - 7


def checked(ep: Episode, graph: BodyGraph, model: mujoco.MjModel, index: int,
            needs: Sequence[str] = ()) -> Episode:
    """ep with its columns in model order; UserError naming logs[index] if it does not fit."""
    where = f"logs[{index}]"
    if ep.meta.robot != graph.name:
        raise UserError(f"{where} is a log of robot {ep.meta.robot!r}, not {graph.name!r}; run with robot={ep.meta.robot}")
    missing = [s for s in (*REQUIRED_SIGNALS, *needs) if s not in ep.signals]
    if missing:
        raise UserError(f"{where} has no {', '.join(map(repr, missing))} signal; it has: {', '.join(sorted(ep.signals))}")
    signals = dict(ep.signals)
    qpos_cols, qvel_cols = _joint_columns(ep, model, where)
    signals["qpos"], signals["qvel"] = _take(ep, "qpos", qpos_cols, model.nq, where), _take(ep, "qvel", qvel_cols, model.nv, where)
    act = _actuator_columns(ep, model, where)
    for name in ("ctrl", "actuator_force"):
        if name in signals:
            signals[name] = _take(ep, name, act, model.nu, where)
    for name in ("time", "qpos", "qvel", "ctrl", *needs):
        if not np.all(np.isfinite(signals[name])):
            raise UserError(f"{where}: signal {name!r} has NaN or inf values; cut them out of the log")
    _check_time(signals["time"], ep.meta.control_dt_s, where)
    substeps(ep, model, where)
    return dataclasses.replace(ep, signals=signals)


def substeps(ep: Episode, model: mujoco.MjModel, where: str = "log") -> int:
    """Physics steps per log row; UserError if the row period is not a whole number of them."""
    ratio = ep.meta.control_dt_s / model.opt.timestep
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise UserError(
            f"{where}: rows every {ep.meta.control_dt_s * 1e3:g} ms are not a whole number of the "
            f"model's {model.opt.timestep * 1e3:g} ms physics steps; resample the log"
        )
    return int(round(ratio))


def _joint_columns(ep: Episode, model: mujoco.MjModel, where: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    names = ep.meta.joint_names
    if not names:
        return None, None
    model_names = [model.joint(j).name for j in range(model.njnt)]
    qpos: list[int] = []
    qvel: list[int] = []
    for name in names:
        if name not in model_names:
            raise UserError(f"{where}: joint {name!r} is not in the model{did_you_mean(name, model_names)}; "
                            f"joints: {', '.join(model_names)}")
        j = model_names.index(name)
        nq = 7 if model.jnt_type[j] == _FREE else 4 if model.jnt_type[j] == 1 else 1
        nv = 6 if nq == 7 else 3 if nq == 4 else 1
        qpos.extend(range(model.jnt_qposadr[j], model.jnt_qposadr[j] + nq))
        qvel.extend(range(model.jnt_dofadr[j], model.jnt_dofadr[j] + nv))
    absent = sorted(set(model_names) - set(names))
    if absent:
        raise UserError(f"{where}: the log has no joint {absent[0]!r} ({len(absent)} of the model's joints are missing)")
    # column i of the log is model coordinate qpos[i]: invert the map
    return np.argsort(qpos), np.argsort(qvel)


def _actuator_columns(ep: Episode, model: mujoco.MjModel, where: str) -> np.ndarray | None:
    names = ep.meta.actuator_names
    if not names:
        return None
    model_names = [model.actuator(i).name for i in range(model.nu)]
    missing = [n for n in model_names if n not in names]
    if missing:
        raise UserError(f"{where}: the log has no command for actuator {missing[0]!r}"
                        f"{did_you_mean(missing[0], names)}; it has: {', '.join(names)}")
    return np.array([list(names).index(n) for n in model_names])


def _take(ep: Episode, name: str, cols: np.ndarray | None, width: int, where: str) -> np.ndarray:
    arr = np.asarray(ep.signals[name], dtype=float)
    if arr.ndim != 2:
        raise UserError(f"{where}: signal {name!r} has shape {arr.shape}, not (T, {width})")
    if cols is None:
        if arr.shape[1] != width:
            raise UserError(f"{where}: signal {name!r} has {arr.shape[1]} columns but the model has {width}; "
                            "is it a log of this robot (or of it hung, without the free joint)?")
        return arr
    if arr.shape[1] < cols.max() + 1:
        raise UserError(f"{where}: signal {name!r} has {arr.shape[1]} columns, fewer than its names say")
    return arr[:, cols]


def _check_time(t: np.ndarray, dt: float, where: str) -> None:
    steps = np.diff(t)
    if len(t) < 2 or np.any(np.abs(steps - dt) > 1e-3 * dt + 1e-9):
        worst = float(steps[np.argmax(np.abs(steps - dt))]) if len(t) > 1 else 0.0
        raise UserError(f"{where}: time stamps are not every {dt * 1e3:g} ms (control_dt_s); one step is "
                        f"{worst * 1e3:g} ms: resample the log or cut its gaps out")


def history_rows(model: mujoco.MjModel, substeps: int) -> int:
    """Rows of commands the actuators' history buffers reach back."""
    nsample = int(model.actuator_history[:, 0].max()) if model.nu else 0
    return -(-nsample // substeps)


def cut(episodes: Sequence[Episode], rows: int, skip: int, max_windows: int | None = None) -> tuple[Window, ...]:
    """Non-overlapping windows of `rows` rows, after the first `skip` rows of each episode.

    With max_windows, that many, spread evenly over all of them.
    """
    out = [Window(e, s, rows) for e, ep in enumerate(episodes) for s in range(skip, ep.steps - rows, rows)]
    if not out:
        longest = max(ep.duration_s for ep in episodes)
        need = (skip + rows + 1) * episodes[0].meta.control_dt_s
        raise UserError(f"the logs are too short: the longest is {longest:g} s, a window needs {need:g} s; "
                        "record longer or lower window_s")
    if max_windows is not None and len(out) > max_windows:
        pick = np.unique(np.linspace(0, len(out) - 1, max_windows).round().astype(int))
        out = [out[i] for i in pick]
    return tuple(out)


def physics_ctrl(ep: Episode, window: Window, substeps: int) -> np.ndarray:
    """(rows * substeps + 1, nu) commands per physics step, zero-order hold; the last is unused."""
    ctrl = ep.signals["ctrl"][window.start : window.start + window.rows]
    return np.vstack([np.repeat(ctrl, substeps, axis=0), ctrl[-1:]])


def measured(ep: Episode, window: Window) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (rows,), qpos (rows, nq), qvel (rows, nv)) logged after the window's first row."""
    sl = slice(window.start + 1, window.start + 1 + window.rows)
    return ep.signals["time"][sl], ep.signals["qpos"][sl], ep.signals["qvel"][sl]


def initial_state(model: mujoco.MjModel, data: mujoco.MjData, ep: Episode, start: int) -> np.ndarray:
    """mjSTATE_FULLPHYSICS at row start of ep (`transfer.replay.logged_state`)."""
    sig = ep.signals
    return logged_state(model, data, sig["time"], sig["ctrl"], sig["qpos"], sig["qvel"], start)
