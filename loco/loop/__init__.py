"""Shared pieces of every training loop: config checks, collectors, metrics, checkpoints,
evaluation, finiteness guards. Recipes in `loco.algos` wire them; nothing here knows an
algorithm."""
