"""Hydra apps behind the `s2r` experiment subcommands, one module each."""
