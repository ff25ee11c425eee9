# s2r play: watch a policy run, a baseline controller or a log, in the viewer or as a video (transfer/apps/play.py)
defaults:
  - robot: littledog
  - controller: ${robot}   # the robot's baseline; controller=policy run=DIR a trained policy
  - terrain: flat          # the board without a target
  - target: null           # target=littledog_b member=steps_6.4: a held-out member, as s2r eval runs it
  - _self_

run: null           # a training run (or a sweep of them): watch its policy
log: null           # an MCAP log of s2r rollout: replay it on its robot and board
episode: 0          # which episode of the log
member: null        # the member of target; null: its first
duration_s: null    # [s]; null: the log's whole episode, the target's duration_s, else 10 s
viewer: auto        # auto: MuJoCo's viewer where a display exists and no out= is given; true / false
out: null           # the video (.mp4, .gif: a GIF only); null: <run dir>/play.mp4
gif: false          # also a GIF next to the mp4 (for a README)
gif_fps: 15         # the GIF keeps every k-th frame, at most this rate
fps: 30             # frames per second of motion (at most the control rate)
width: 640
height: 480
shadows: auto       # auto: off where a frame with them is slow to render (software OpenGL); true / false
camera:             # tracks the base body
  distance_m: 1.2
  elevation_deg: -20.0
  azimuth_deg: 120.0
seed: 0             # the target's initial-state perturbation
nthread: 1
torch_threads: 1    # policy inference
set: null           # ad-hoc Params on top: set={body/trunk/mass:3.5}

hydra:
  run:
    dir: outputs/play/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  sweep:
    dir: multirun/play/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs like 0_robot-go1: a path that is a valid override value
        kv_sep: '-'
        item_sep: _
        exclude_keys: [run, runs, dr_run, none_run, logs, model, out, identified, sysid_result, residual, nthread, torch_threads, log]
