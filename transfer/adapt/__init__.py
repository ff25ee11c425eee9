"""Rapid adaptation: infer the current conditions online instead of being robust to all of them.

    s2r train robot=littledog dr=littledog adapt=rma            # teacher (PPO) + student (phase 2)
    s2r adapt eval run=outputs/train/A dr_run=outputs/train/B none_run=outputs/train/C  # the 4 methods
    s2r adapt signed_derivative robot=littledog target=littledog_payload

- `estimates`: running an adaptive policy and reading its online Param estimates;
  calibration (how often the truth lies in the predicted 95 % interval) and the
  adaptation latency after a mid-episode parameter jump.
- `oracle`: the teacher told the true Params of each target member.
- `signed_derivative`: the LittleDog paper's policy search with a sign matrix in place
  of the Jacobians; `step_climb` (and `step_runner`) the maneuver it is applied to.

The privileged vector the env exposes is `transfer.privileged` (a core observation
term); the commands are apps: `transfer/apps/adapt_eval.py` (`s2r adapt eval`, the
per-body table of adaptive / dr / oracle / none with intervals and tests, and the
estimator's calibration and latency) and `transfer/apps/adapt_signed_derivative.py`.

The models (teacher encoder, adaptation module, estimator head) and the phase-2
algorithm are in `policies/adapt_*.py`, loadable by rsl_rl's `class_name`.
"""
