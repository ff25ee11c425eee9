# LittleDog's baseline controller
defaults:
  - trot
