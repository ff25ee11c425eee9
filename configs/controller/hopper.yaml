# the hopper's baseline controller
defaults:
  - hop
