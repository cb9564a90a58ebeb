# Paper 003: soft knee exosuit, one env step = one gait sample (5 strides averaged).
# Keys, defaults and meanings: loco/envs/config.py (ExosuitConfig).
defaults:
  - schema@_here_: exosuit
  - _self_
name: exosuit
