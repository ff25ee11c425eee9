# the hopper's held-out target for `s2r eval robot=hopper` (target=${robot}_b)
defaults:
  - hopper_heldout
