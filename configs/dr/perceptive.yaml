# Wide DR plus the errors of a perceived height map (transfer/dr/perception.py), for
# policies that see the terrain (task.height_scan=true). LittleDog's units; other robots'
# lengths scale by their leg. Every entry is reachable: dr.map_offset.xy_m=0.04, dr.scan_latency=null.
defaults:
  - wide
  - _self_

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
