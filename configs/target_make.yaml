# s2r target make ROBOT: write the robot's held-out target for editing (transfer/apps/target_make.py)
defaults:
  - robot: littledog
  - target: ${robot}_b      # the robot's own file, else the one generated from littledog_b
  - _self_

force: false                # overwrite an existing file

hydra:
  run:
    dir: outputs/target_make/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
