# Walk with the full reward vector of paper 000 Eq. 9 (L2M terms, Eq. 11-15, Eq. 10 IMU).
defaults:
  - walk
  - override reward: l2m2019_imu
  - _self_
name: walk_imu
