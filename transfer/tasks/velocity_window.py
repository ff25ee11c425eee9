"""The base velocity averaged over the last gait cycle, for the tracking rewards.

    window = VelocityWindow(num_envs, steps=50)      # one 1 s cycle at 50 Hz
    tracked = window.push(np.c_[vx, vy, wz])         # (n, 3): the mean over the last `steps` steps
    window.reset(ids)                                # a new episode starts an empty window

A statically stable crawl stops its body while it shifts over the next support triangle and
moves it while a foot swings: its instantaneous velocity swings through every cycle, and a
tracking reward on it (a Gaussian kernel of 8 cm/s on a 10 cm/s command) pays a shuffle
whose body glides more than a crawl that covers more ground (measured on LittleDog's crawl
prior, docs/results.md). The mean over exactly one cycle removes every harmonic of the
gait's frequency, so the reward sees the progress the command asks for. Until an episode
has run a whole window, the mean is over the steps it has.
"""

from __future__ import annotations

import numpy as np


class VelocityWindow:
    """A ring buffer of the last `steps` velocities of each environment; `push` returns their mean."""

    def __init__(self, num_envs: int, steps: int, width: int = 3):
        if steps < 1:
            raise ValueError(f"VelocityWindow: steps={steps} must be >= 1")
        self.steps = int(steps)
        self.buffer = np.zeros((num_envs, self.steps, width))
        self.sum = np.zeros((num_envs, width))
        self.count = np.zeros(num_envs, dtype=np.int64)  # samples pushed this episode
        self._rows = np.arange(num_envs)

    def push(self, velocity: np.ndarray) -> np.ndarray:
        """Add (n, width) velocities; the mean (n, width) over the window's samples this episode."""
        slot = self.count % self.steps
        old = self.buffer[self._rows, slot]
        self.sum += velocity - old  # a slot not yet written this episode holds zeros (reset)
        self.buffer[self._rows, slot] = velocity
        self.count += 1
        return self.sum / np.minimum(self.count, self.steps)[:, None]

    def reset(self, ids: np.ndarray) -> None:
        """Environments ids start an episode: their windows are empty."""
        self.buffer[ids] = 0.0
        self.sum[ids] = 0.0
        self.count[ids] = 0
