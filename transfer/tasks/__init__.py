"""Tasks: observations, rewards and terminations, each task's all in one file.

`walk` (velocity tracking for floating-base legged robots) is the training task of the
LittleDog and of imported quadrupeds; `hop` keeps the 1D hopper hopping over terrain.
"""
