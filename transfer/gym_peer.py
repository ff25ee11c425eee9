"""gymnasium's vector envs over a compiled MjModel: what a CPU user would pick instead of `Sim`.

    sync, asynchronous = vector_envs(sim.model, num_envs=64, frame_skip=sim.decimation, key=sim.key)
    obs, _ = sync.reset(seed=0)                   # (64, nq + nv): qpos, qvel
    obs, reward, terminated, truncated, _ = sync.step(ctrl)   # ctrl: (64, nu)
    sync.close(), asynchronous.close()

`MjModelEnv` mirrors the step of gymnasium's `MujocoEnv` (which wants an XML path; the
framework's model is compiled from a body graph): one `mujoco.MjData`, reset to a
keyframe and forwarded; a step writes ctrl, runs `mj_step(nstep=frame_skip)` and then
`mj_rnePostConstraint`, as `MujocoEnv.do_simulation` does. The observation is qpos and
qvel, the reward the first dof's velocity (trivial: it is there to be computed, as in
MujocoEnv's tasks), and an episode never ends, so no vector env resets mid-run. With the
model, keyframe and frame_skip of a `transfer.sim.Sim`, its qpos matches the Sim's for the
same controls (`tests/test_bench_peer.py`).

Processes: `SyncVectorEnv` steps its envs one after another in this process;
`AsyncVectorEnv` runs one worker process per env (forked, gymnasium's default on Linux)
and moves actions and observations through pipes and shared memory. Build the async one
before this process starts threads of its own (a `mujoco.batch.Batch`): forking a
process that has threads running is unsafe. Close both to end the workers.

Needs the `bench` extra; without it, importing this module raises ModuleNotFoundError
naming it.
"""

from __future__ import annotations

import mujoco
import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ModuleNotFoundError as err:  # the optional extra: say which one
    raise ModuleNotFoundError("transfer.gym_peer needs gymnasium: pip install 'sim2real-transfer[bench]'",
                              name="gymnasium") from err

class MjModelEnv(gym.Env):
    """One simulation of model as gymnasium's MujocoEnv steps it (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, model: mujoco.MjModel, frame_skip: int, key: int = 0):
        self.model, self.frame_skip, self.key = model, int(frame_skip), int(key)
        self.data = mujoco.MjData(model)
        low, high = model.actuator_ctrlrange.T.astype(np.float32)
        self.action_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (model.nq + model.nv,), np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.key)
        mujoco.mj_forward(self.model, self.data)
        return self._obs(), {}

    def step(self, action):
        self.data.ctrl[:] = action
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        mujoco.mj_rnePostConstraint(self.model, self.data)
        return self._obs(), float(self.data.qvel[0]), False, False, {}

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.data.qpos, self.data.qvel])


class _Make:
    """A picklable env factory (AsyncVectorEnv sends each worker its own)."""

    def __init__(self, model: mujoco.MjModel, frame_skip: int, key: int):
        self.model, self.frame_skip, self.key = model, frame_skip, key

    def __call__(self) -> MjModelEnv:
        return MjModelEnv(self.model, self.frame_skip, self.key)


def vector_envs(model: mujoco.MjModel, num_envs: int, frame_skip: int, key: int = 0,
                async_envs: int | None = None) -> tuple[gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv]:
    """(SyncVectorEnv of num_envs, AsyncVectorEnv of async_envs (default num_envs) with shared memory), reset."""
    make = _Make(model, frame_skip, key)
    sync = gym.vector.SyncVectorEnv([make] * num_envs)
    asynchronous = gym.vector.AsyncVectorEnv([make] * (async_envs or num_envs), shared_memory=True)
    sync.reset(seed=0)
    asynchronous.reset(seed=0)
    return sync, asynchronous
