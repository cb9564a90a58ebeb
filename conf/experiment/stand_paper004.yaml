# @package _global_
# Paper 004's agent standing (ddpg_coord on Stand, the 22-muscle 3D body, paper 004's
# normalised score as reward): the schedule of conf/algo/ddpg_coord_td3.yaml (TD3's twin
# critics and 5-step targets, not in paper 004; longer stages than the paper's; a second
# refinement at gamma 0.995).
# python -m loco.train +experiment=stand_paper004   (1.34M frames; ~2.5 h alone on one core)
# Committed figure: 4.21 s mean over the 35 milestone episodes of refine3 (seed 0; 4.00 s
# over 200 fresh episodes); seeds 1 and 2 stood 2.85 and 2.78 s.
defaults:
  - /algo: ddpg_coord_td3
  - _self_

seed: 0
