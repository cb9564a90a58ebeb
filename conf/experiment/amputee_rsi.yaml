# @package _global_
# Paper 002's PPO with imitation on the transfemoral amputee (15 muscles, powered knee and
# ankle) on flat ground, with reference state initialisation (80 % of episodes start
# mid-gait; not in paper 002) and a gait-phase observation; gaussian actions.
# python -m loco.train +experiment=amputee_rsi   (9.0M frames; ~1.5 h on 2 cores)
# Committed figure: no gait (as in paper 002): 1.65 s from standing, 1.5 s from mid-gait.
defaults:
  - /algo: ppo_imitation
  - _self_

seed: 0
total_frames: 8996864        # 4,393 PPO iterations of 2,048 frames
eval_every: 40960
checkpoint_every: 40960
algo:
  action_dist: gaussian
env:
  num_worlds: 16
  reference_init: 0.8
  reference_init_plant: false   # the pelvis at reference_init_speed, as the run was made
  observe_phase: true
