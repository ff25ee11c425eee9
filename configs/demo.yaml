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
episodes: 5          # per member of the held-out target (s2r eval's tables take 10-20)
methods: [dr, sysid, adaptive, perceptive]   # the learned methods of the held-out table ([] : the trot alone)
checkpoints: checkpoints/demo    # shipped policies: <checkpoints>/<robot>/<method> (relative to the project root)
retrain: false       # true: train the methods here (about 15 minutes on 2 cores, and an hour for perceptive) instead of loading the shipped ones
train_iterations: 200           # dr and sysid PPO iterations when training
train_dr: littledog
sysid: true          # record the target robot and identify it (the sysid method trains around it)
sysid_windows: 16    # windows of 0.5 s the identification fits (s2r sysid's default: 48)
adapt_iterations: 200           # RMA teacher (adapt=rma) iterations when training
adapt_student_iterations: 150   # its adaptation module (phase 2)
perceptive_overrides: [preset=perceptive_crawl_fast]   # the perceptive method's training
perceptive_iterations: 925      # its PPO iterations: about 55 minutes on 2 idle cores
residual: true       # fit and score a residual on target logs (about 2 minutes)
train_overrides: [num_envs=256, eval_every=20, eval_episodes=10, torch_update_threads=null]   # the shipped checkpoints' settings
nthread: null
set: null            # ad-hoc Params on the robot everywhere: the tour, the trainings (pinned after their DR's draws) and on
                     # top of the held-out members (set= wins); the sysid and residual demos keep their own targets

hydra:
  run:
    dir: outputs/demo/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
