# s2r bench train: throughput side by side, and wall time to a walking policy
defaults:
  - train
  - override dr: none
  - _self_

repeats: 10                # paired collections and replays of one iteration each; set= (of train.yaml) pins Params in both envs and the walking checks
time_to_walk: true
hydra:
  run:
    dir: outputs/bench_train/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
