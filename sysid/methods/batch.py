"""Window replays in batches: many (model, window, initial state) trajectories per `mujoco.rollout` call.

    batch = WindowBatch(problem, windows, nthread)
    for done, pred in batch.predict(models, starts, which):
        pred   # (len(done), rows, nq + nv): qpos, qvel at the logged rows of trajectories done

Trajectory t replays window which[t] from starts[t] under models[t]. All trajectories go
through `mujoco.rollout`'s persistent thread pool, in chunks of about `CHUNK_BYTES` of
rollout states (566 numbers per physics step on LittleDog, most of the memory), one
persistent MjData per thread, handed out one trajectory at a time (`chunk_size=1`, so
the threads of a call finish together). The rollout starts every trajectory from its
full physics state (mjSTATE_FULLPHYSICS, the control history included) with zeroed
warm start and applied forces, so a trajectory's states do not depend on which call,
thread or MjData replays it, nor on what else the call holds.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import mujoco
import numpy as np
from mujoco import rollout

from sysid import data
from sysid.data import Window
from sysid.problem import SysidProblem

CHUNK_BYTES = 128 << 20
"""Rollout states held at once (the chunk size of `WindowBatch.predict`)."""
_ROLLED = [0]  # window trajectories rolled out by this process (`rolled_out`)


def rolled_out() -> int:
    """Window trajectories every WindowBatch of this process has rolled out so far: the cost
    of a fit in units that do not drift with the machine's speed."""
    return _ROLLED[0]


class WindowBatch:
    """The windows' controls and the rollout scratch; `predict` replays trajectories of them."""

    def __init__(self, problem: SysidProblem, windows: Sequence[Window], nthread: int):
        model = problem.model
        self.model = model
        self.substeps = problem.substeps
        self.datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
        # the commands held over each physics step; mujoco.sysid drops the last (`physics_ctrl`)
        self.controls = [np.ascontiguousarray(data.physics_ctrl(problem.episodes[w.episode], w, problem.substeps)[:-1],
                                              dtype=float) for w in windows]
        self.rows = np.array([w.rows for w in windows], dtype=int)
        self.nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
        self._buffers: dict[int, np.ndarray] = {}

    def predict(self, models: Sequence[mujoco.MjModel], starts: np.ndarray,
                which: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Chunks (indices into the trajectories, their qpos and qvel at the logged rows)."""
        which = np.asarray(which, dtype=int)
        nq, nv = self.model.nq, self.model.nv
        _ROLLED[0] += len(which)
        for rows in np.unique(self.rows[which]):
            mine = np.flatnonzero(self.rows[which] == rows)
            nstep = int(rows) * self.substeps
            at = self.substeps * np.arange(1, rows + 1) - 1
            buffer = self._buffer(nstep)
            for lo in range(0, len(mine), len(buffer)):
                part = mine[lo : lo + len(buffer)]
                control = np.stack([self.controls[which[t]] for t in part])
                state, _ = rollout.rollout([models[t] for t in part], self.datas, np.asarray(starts)[part], control,
                                           state=buffer[: len(part)], chunk_size=1, persistent_pool=True)
                yield part, state[:, at, 1 : 1 + nq + nv]

    def _buffer(self, nstep: int) -> np.ndarray:
        """(chunk, nstep, nstate) rollout output, reused between calls."""
        if nstep not in self._buffers:
            chunk = max(len(self.datas), CHUNK_BYTES // (8 * nstep * self.nstate))
            self._buffers[nstep] = np.empty((chunk, nstep, self.nstate))
        return self._buffers[nstep]
