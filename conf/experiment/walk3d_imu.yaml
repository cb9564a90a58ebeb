# @package _global_
# The IMU arm of the ablation (paper 000 section 2.1, Eq. 9-10): walk3d_finetune with the
# pelvis IMU terms imu_roll/pitch/yaw at weight 1 (the paper's), each its own critic head
# (added by name to the agent's critic, `algo.pretrained`); the reference is the
# participant's pelvis IMU at each world's gait phase (`loco.envs.tasks.walk_pieces.ImuTarget`).
# python -m loco.train -m +experiment=walk3d_finetune,walk3d_imu seed=0,1,2
defaults:
  - walk3d_finetune
  - _self_

env:
  reward:
    terms:
      imu_roll: 1.0
      imu_pitch: 1.0
      imu_yaw: 1.0
