# Any gymnasium id through TorchRL's GymEnv, e.g. env.id=Hopper-v5 (keys: loco/envs/config.py GymConfig).
defaults:
  - schema@_here_: gym
  - _self_
name: gym
