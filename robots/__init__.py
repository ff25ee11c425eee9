"""Robots as body graphs: one source file + robot.yaml, compiled to MuJoCo and Pinocchio.

`robots.graph.load_robot(name)` gives a `BodyGraph`; `robots.params.resolve(address,
model)` turns a name such as `joint/.*_knee/damping` into the MuJoCo fields it writes.
This package imports nothing from `transfer`, `sysid` or `policies`.
"""
