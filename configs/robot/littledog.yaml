# LittleDog-like quadruped (robots/littledog): the shipped default
name: littledog
heldout_target: littledog_b  # the held-out target of training's periodic checks (preset=perceptive)
