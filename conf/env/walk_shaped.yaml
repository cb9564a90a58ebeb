# Walk with paper 000's reward vector without the IMU terms (env=walk_imu adds Eq. 10).
defaults:
  - walk
  - override reward: l2m2019_shaped
  - _self_
name: walk_shaped
