"""System identification from logged rollouts (see the logs/sysid issue)."""
