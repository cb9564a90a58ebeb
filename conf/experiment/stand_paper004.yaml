# @package _global_
# Paper 004's agent standing (ddpg_coord on Stand, the 22-muscle 3D body, paper 004's
# normalised score as reward): the schedule of conf/algo/ddpg_coord_td3.yaml (TD3's twin
# critics and 5-step targets, not in paper 004; longer stages than the paper's; a second
# refinement at gamma 0.995) with LayerNorm in the critics (not in paper 004: without it one
# of two seed-0 runs' critic diverged in expand and stood 1.00 s at the end).
# python -m loco.train +experiment=stand_paper004   (1.34M frames; 2.3 h with num_threads=2 on
#   2 cores, ~3 h on one)
# Committed figures: from scratch, seeds 0 / 1 / 2: 4.98 / 4.47 / 5.00 s mean over the 35
# milestone episodes of refine3 (seed 0 as one process: 4.99 s); over 200 fresh episodes
# 4.96 / 4.76 / 4.93 s; without the LayerNorm (the chain of runs behind the earlier agent)
# 4.21 s and 4.00 s, its seeds 1 and 2 2.85 and 2.78 s.
defaults:
  - /algo: ddpg_coord_td3
  - _self_

seed: 0
algo:
  critic_layer_norm: true
