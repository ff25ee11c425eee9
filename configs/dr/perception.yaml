# The perception errors and the terrain curriculum of a perceptive policy's DR
# (transfer/dr/perception.py, transfer/dr/terrain_levels.py), on top of a DR of Params:
# dr=perceptive (wide's Params) and dr=perceptive_sysid (an identified estimate's) include it.
# LittleDog's units; other robots' lengths scale by their leg.

terrain: null          # the boards come from terrain_levels
curriculum: null       # the levels are the curriculum; the Param ranges are wide from the start
terrain_levels:
  # every class in 10 rows from 1 to 12 cm, 2 training ("A") boards per row; an
  # environment keeps its class, is promoted past half its board, demoted under half
  # of its commanded distance, and a board crossed ends its episode. 2 x 2 m boards
  # (the obstacles within a 15 s episode's reach at 10 cm/s); environments start at
  # random rows up to max_start_level (5.9 cm with these rows).
  _target_: transfer.dr.TerrainLevels
  classes: [rough, slope, steps, stairs, gap, barrier, logs, rocks]
  heights_cm: [1.0, 12.0]
  levels: 10
  seeds: [0, 99]
  boards_per_level: 2
  size_m: [2.0, 2.0]
  max_start_level: 4
  promote_fraction: 0.5   # null: promoted only on crossing the board (half a board leaves the obstacle ahead on many boards)
  demote_fraction: 0.5

scan_noise:            # per point and step: legged_gym's +-0.1 m for ANYmal, at LittleDog's leg
  _target_: transfer.dr.ScanNoise
  noise_m: 0.027
map_offset:            # registration error of the scanned map, per episode
  _target_: transfer.dr.MapOffset
  xy_m: 0.02
  z_m: 0.01
  yaw_rad: 0.02
scan_latency:          # the scan of 0-2 control steps ago (0-20 ms on LittleDog), per episode
  _target_: transfer.dr.ScanLatency
  steps: [0, 2]
scan_dropout:          # points without a return, per step
  _target_: transfer.dr.ScanDropout
  rate: 0.02
