# Wide DR plus the errors of a perceived height map (transfer/dr/perception.py), for
# policies that see the terrain (task.height_scan=true), over the anchors' per-environment
# terrain curriculum (transfer/dr/terrain_levels.py) instead of wide's boards. LittleDog's
# units; other robots' lengths scale by their leg. Every entry is reachable:
# dr.map_offset.xy_m=0.04, dr.scan_latency=null, dr.terrain_levels.levels=8.
defaults:
  - wide
  - perception
  - _self_

