"""Baseline controllers (no learning): the LittleDog trot and the hopper's hop.

A controller is a callable `(time_s (n,), qpos (n, nq), qvel (n, nv)) -> ctrl (n, nu)`,
vectorized over environments, built by Hydra from `configs/controller/<name>.yaml`
(`_target_` plus its parameters) with the robot's graph and compiled model.
"""
