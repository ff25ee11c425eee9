# s2r demo / make demo: the baseline trot over one board of each terrain class
defaults:
  - robot: littledog
  - controller: ${robot}   # the robot's baseline (LittleDog: its open-loop trot)
  - target: littledog_b
  - _self_

boards: [flat, rough, slope, steps, stairs, gap, barrier, logs, rocks]
height_cm: 4.8       # Learning Locomotion Phase I obstacle height
seed: 0              # board seed ("A" boards); other seeds are unseen boards
duration_s: 20.0     # of the tour
episodes: 10         # per member of the held-out target
train_budget_s: 180  # the short DR training run [s]; 0 skips it
train_dr: littledog
sysid: true          # record the target robot, identify it, train under dr=from_sysid (train_budget_s)
adapt_budget_s: 180  # RMA teacher (adapt=rma) [s]; 0 skips the adaptive policy
adapt_student_budget_s: 120  # its adaptation module (phase 2) [s]
residual: true       # fit and score a residual on target logs (about 2 minutes)
train_overrides: [num_envs=256, eval_every=20, eval_episodes=10]
nthread: null

hydra:
  run:
    dir: outputs/demo/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
