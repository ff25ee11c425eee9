"""Policies: rsl_rl wrappers, model classes, training and export (see the training issue)."""
