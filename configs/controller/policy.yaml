# @package _global_
# A trained policy as the controller of any app: `controller=policy run=outputs/train/<dir>`
# (s2r run, eval, rollout, play, demo). policies/deploy.py `policy`: the run's best.pt, else its
# newest checkpoint; a sweep directory of `s2r train -m robot=...` gives its run of this robot.
# The package is global so that `run=DIR` is a top-level key in every app.
controller:
  _target_: policies.deploy.policy
  run: ${run}
  command_speed_cm_s: ${oc.select:target.command_speed_cm_s,10.0}   # the target's command; 10 cm/s without one
run: null
