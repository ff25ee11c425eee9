# LittleDog-like quadruped (robots/littledog): the shipped default
name: littledog
