"""The one replay of a logged state: qpos, qvel, time, and the actuators' delay history rebuilt.

    state = logged_state(model, data, time, ctrl, qpos, qvel, start)    # mjSTATE_FULLPHYSICS at row start
    set_logged_state(sim, qpos, qvel, time, hist_time, hist_ctrl, hist_len)  # every env of a Sim at once

MuJoCo's actuator delay reads the control history, which is part of the state. A state
taken from a log holds the logged qpos, qvel and time of its row and a history buffer
rebuilt from the logged commands before it: zero-order hold, one sample per physics
step, newest at time − timestep, as mj_step leaves it, and the log's first command held
before the log began. Replaying the exact model from such a state reproduces a noiseless
log to rounding. System identification (`sysid.data`, its windows) and the residual's
labels, one-step and open-loop checks (`transfer.residual`) all start from here, so a
delayed robot is replayed the same way by both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from robots.graph import BodyGraph
    from transfer.terrain import TerrainSpec

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value


def history_samples(t: np.ndarray, start: int, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and rows of the n physics steps before row start, as a simulator stamps them.

    Each row's steps are stamped by adding dt to its logged time one step at a time, as
    mj_step advances time, so a log recorded in simulation gets back the very floats its
    history held: a delay that is a whole number of steps (0.02 s at 2 ms) then compares
    against them exactly as it did when the log was recorded.
    """
    times: list[float] = []
    rows: list[int] = []
    row = start
    while len(times) < n:
        row -= 1
        if row < 0:  # before the log: hold its first command
            first = times[0] if times else float(t[0])
            times.insert(0, first - dt)
            rows.insert(0, 0)
            continue
        stamps = [float(t[row])]
        while True:
            nxt = stamps[-1] + dt
            if nxt >= t[row + 1] - 1e-6 * dt:
                break
            stamps.append(nxt)
        times[:0] = stamps
        rows[:0] = [row] * len(stamps)
    return np.array(times[-n:]), np.array(rows[-n:])


def init_history(model: mujoco.MjModel, data: mujoco.MjData, t: np.ndarray, ctrl: np.ndarray, start: int) -> None:
    """Fill data's actuator history as it stood at row start of a log (time t, commands ctrl)."""
    n = int(model.actuator_history[:, 0].max()) if model.nu else 0
    if not n:
        return
    times, rows = history_samples(t, start, n, model.opt.timestep)
    for a in range(model.nu):
        k = model.actuator_history[a, 0]
        if k:
            mujoco.mj_initCtrlHistory(model, data, a, times[-k:], np.ascontiguousarray(ctrl[rows[-k:], a][:, None]))


def logged_state(model: mujoco.MjModel, data: mujoco.MjData, t: np.ndarray, ctrl: np.ndarray, qpos: np.ndarray,
                 qvel: np.ndarray, start: int) -> np.ndarray:
    """mjSTATE_FULLPHYSICS at row start of a log: its qpos, qvel, time, and the rebuilt history."""
    mujoco.mj_resetData(model, data)
    data.time = t[start]
    data.qpos[:] = qpos[start]
    data.qvel[:] = qvel[start]
    init_history(model, data, t, ctrl, start)
    state = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    mujoco.mj_getState(model, data, state, FULLPHYSICS)
    return state


HISTORY_ROWS = 8
"""Rows before a logged row kept for its delay history (80 ms at 100 Hz: twice LittleDog's buffer)."""


def rows_before(t: np.ndarray, ctrl: np.ndarray, steps: np.ndarray, depth: int = HISTORY_ROWS
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(hist_time (n, depth + 1), hist_ctrl (n, depth + 1, nu), hist_len (n,)) for rows `steps` of one log.

    Column j holds row step − depth + j (the last column the row itself); rows before the
    log repeat row 0 and are not counted in hist_len.
    """
    steps = np.asarray(steps, dtype=int)
    idx = np.clip(steps[:, None] - depth + np.arange(depth + 1)[None], 0, None)
    return np.asarray(t, float)[idx], np.asarray(ctrl, float)[idx], np.minimum(steps, depth)


def covered(sim, hist_len: np.ndarray) -> np.ndarray:
    """(n,) whether the log holds the commands each row's delay reaches back to (always, without delays).

    Before a log begins its history is unknown (a simulated robot's reset history holds 0,
    a real robot's whatever it did): the first rows of a delayed robot's log cannot be
    replayed exactly, and their replays are left out where exactness matters (the labels).
    """
    hist_len = np.asarray(hist_len)
    if not sim.model.nu or not int(sim.model.actuator_history[:, 0].max()):
        return np.ones(len(hist_len), bool)
    delay = float(np.max(sim.read("actuator/.*/delay")))
    need = 0 if delay <= 0 else int(np.ceil(delay / sim.dt - 1e-9)) + 1
    return hist_len >= need


def set_logged_state(sim, qpos: np.ndarray, qvel: np.ndarray, time: np.ndarray | None = None,
                     hist_time: np.ndarray | None = None, hist_ctrl: np.ndarray | None = None,
                     hist_len: np.ndarray | None = None) -> None:
    """Every environment of sim reset, then placed at a logged row, its delay history rebuilt.

    Args:
        qpos, qvel: (n, nq), (n, nv) the rows' logged state; time: (n,) their times (else 0).
        hist_time, hist_ctrl: (n, H + 1), (n, H + 1, nu) the times and commands of the H rows
            before each row and of the row itself (the last column); hist_len (n,): how many of
            those H rows the log really has (fewer at its start). Without them the history is
            the reset one: right only where no actuator has a delay.
    """
    sim.reset()
    sim.qpos[:] = qpos
    sim.qvel[:] = qvel
    if time is not None:
        sim.time[:] = time
    model = sim.model
    if hist_time is None or not model.nu or not int(model.actuator_history[:, 0].max()):
        return
    assert hist_ctrl is not None and hist_len is not None
    history = sim.batch.bind("history")
    scratch = mujoco.MjData(model)
    width = hist_time.shape[1]
    for e in range(len(qpos)):
        k = int(hist_len[e])
        init_history(model, scratch, hist_time[e, width - 1 - k:], hist_ctrl[e, width - 1 - k:], k)
        history[e] = scratch.history


def log_world(graph: BodyGraph, recording: dict) -> tuple[BodyGraph, TerrainSpec | None]:
    """The robot (welded where it was recorded `base: fixed`) and the board a log's episode was recorded on."""
    from transfer.excitation import fixed_base
    from transfer.terrain import TerrainSpec

    variant = fixed_base(graph) if recording.get("base", "standing") == "fixed" else graph
    terrain = recording.get("terrain")
    if not terrain:
        return variant, None
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in terrain.items()}
    return variant, TerrainSpec(**fields)
