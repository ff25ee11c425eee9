"""Vectorized rotations for floating bases: MuJoCo quaternions (w, x, y, z), (n, 4)."""

from __future__ import annotations

import numpy as np


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions wxyz -> (n, 3, 3) rotation matrices (body to world)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def rotate_inverse(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World vectors v (n, 3) expressed in the body frames of q (n, 4): Rᵀ v."""
    return np.einsum("nji,nj->ni", quat_to_mat(q), v)


def yaw(q: np.ndarray) -> np.ndarray:
    """Heading angle [rad] of the body x axis in the world xy plane."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
