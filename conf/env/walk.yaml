# Walk (paper 000 section 2.1; osim-rl L2M2019 semantics) on the 22-muscle 3D body.
# Every key, its default and meaning: loco/envs/config.py (WalkConfig); `--cfg job` lists them.
defaults:
  - schema@_here_: walk
  - start: standing
  - reward: l2m2019
  - _self_
name: walk
