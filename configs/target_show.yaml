# s2r target show NAME dr=...: a target's values and its coverage by a DR config
defaults:
  - robot: littledog
  - target: littledog_b
  - dr: wide
  - _self_

dr_name: ${hydra:runtime.choices.dr}

hydra:
  run:
    dir: outputs/target_show/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
