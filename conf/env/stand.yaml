# Stand (paper 004 section 2.1) on the 22-muscle 3D body, 5 s episodes.
# Every key, its default and meaning: loco/envs/config.py (StandConfig).
defaults:
  - schema@_here_: stand
  - reward: stand_score
  - _self_
name: stand
