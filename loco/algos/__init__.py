"""Training recipes, one module per algorithm (named by `algo.recipe` in conf/algo/).

A recipe module provides:
- `build(cfg, env) -> dict[str, nn.Module]`: the networks (checkpointed under these names);
- `eval_policy(modules) -> TensorDictModule`: the policy `loco.evaluate` runs;
- `train(cfg, run)`: the loop, reading top to bottom like a TorchRL example script.
"""
