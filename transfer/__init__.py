"""Transfer experiments: batched simulation, terrain, controllers, DR, targets, evaluation.

`transfer.sim.Sim` runs many environments of one robot on `mujoco.batch.Batch`, each
with its own Param values; `transfer.cli` is the `s2r` command.
"""
