"""Rapid adaptation: infer the current conditions online instead of being robust to all of them.

    s2r train robot=littledog dr=littledog adapt=rma            # teacher (PPO) + student (phase 2)
    s2r adapt eval run=outputs/train/A dr_run=outputs/train/B none_run=outputs/train/C  # the 4 methods
    s2r adapt signed_derivative robot=littledog target=littledog_payload

- `privileged`: the compact privileged vector (true Params of each environment, one
  normalized number per kind) that the env exposes as the `privileged` group.
- `estimates`: running an adaptive policy and reading its online Param estimates;
  calibration (how often the truth lies in the predicted 95 % interval) and the
  adaptation latency after a mid-episode parameter jump.
- `oracle`: the teacher told the true Params of each target member.
- `study`: `s2r adapt eval`, the per-body table of adaptive / dr / oracle / none with
  intervals and tests, and the estimator's calibration and latency.
- `signed_derivative`: the LittleDog paper's policy search with a sign matrix in place
  of the Jacobians; `step_climb` (and `step_runner`) the maneuver it is applied to,
  `sd_app` the `s2r adapt signed_derivative` command.

The models (teacher encoder, adaptation module, estimator head) and the phase-2
algorithm are in `policies/adapt_*.py`, loadable by rsl_rl's `class_name`.
"""
