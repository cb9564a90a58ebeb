# L2M2019 round 1 reward (paper 000 Eq. 1-2; osim-rl's weights).
terms:
  alive: 0.1
  footstep: 10.0
  velocity_cost: 1.0
  effort_cost: 1.0
normalise: []
# Eq. 11-15 and Eq. 10 terms are added by name, e.g. +env.reward.terms.crossing_legs=1.0
# (crossing_legs, velocity_deviation, pelvis_velocity_bonus, dense_effort, target_bonus,
#  imu_roll, imu_pitch, imu_yaw; env/reward=l2m2019_imu for the paper's full vector);
# step_advance (loco/rewards/stepping.py): metres per footstep, not paid for falling
# (paid while the pelvis is above env.step_upright=0.9 of its height at reset)
