# @package _global_
# Paper 003's workflow on the surrogate exosuit user (NOT a validated human model):
# offline imitation of the expert's timing, then online dHDP adaptation per participant.
# python -m loco.train -m +experiment=exosuit_surrogate   (seeds 0, 1, 2; ~7 min on 2 cores)
# Committed figure: EMG -15.8 to -23.4 % vs no assistance for participants 1-5 (3 seeds).
defaults:
  - /algo: aip
  - _self_

seed: 0
hydra:
  sweeper:
    params:
      seed: 0,1,2
