"""Vectorized rotations for floating bases: MuJoCo quaternions (w, x, y, z), (n, 4)."""

from __future__ import annotations

import numpy as np


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions wxyz -> (n, 3, 3) rotation matrices (body to world)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    out = np.empty((len(q), 3, 3), dtype=np.result_type(q, 1.0))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = 2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = 2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)
    return out


def rotate_inverse(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World vectors v (n, 3) expressed in the body frames of q (n, 4): Rᵀ v."""
    return inverse_rotated(quat_to_mat(q), v)


def inverse_rotated(mat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World vectors v (n, 3) in the body frames of rotation matrices mat (n, 3, 3): Rᵀ v."""
    return np.einsum("nji,nj->ni", mat, v)


def yaw(q: np.ndarray) -> np.ndarray:
    """Heading angle [rad] of the body x axis in the world xy plane."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a ⊗ b of (n, 4) quaternions wxyz."""
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=1)


def rotvec_to_quat(w: np.ndarray) -> np.ndarray:
    """(n, 3) rotation vectors [rad] -> (n, 4) unit quaternions wxyz."""
    angle = np.linalg.norm(w, axis=1, keepdims=True)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(half), w * scale], axis=1)


def noisy_qpos(qpos: np.ndarray, quats: list[slice], std: float, rng: np.random.Generator) -> np.ndarray:
    """qpos (n, nq) plus white sensor noise of std in every coordinate's own units.

    Positions and hinge angles get N(0, std²); each quaternion in `quats` is turned by a
    rotation vector of N(0, std²) per axis [rad] (in the body frame), so "std" means the same
    for an orientation as for a hinge. Perturbing the four components and renormalizing
    instead would give 2 std per axis.
    """
    out = qpos + rng.normal(0.0, std, qpos.shape)
    for q in quats:
        turn = rotvec_to_quat(rng.normal(0.0, std, (len(qpos), 3)))
        out[:, q] = quat_mul(qpos[:, q], turn)
    return out
