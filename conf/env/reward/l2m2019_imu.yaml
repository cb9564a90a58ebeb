# Paper 000 Eq. 9's full reward vector (minus the SAC entropy coordinate): the L2M2019
# terms, the Eq. 11-15 shaping and the Eq. 10 IMU terms (pelvis IMU vs loco.data reference).
terms:
  alive: 0.1                  # r_env: L2M2019 (Eq. 1-2)
  # (with these weights a falling step returns about -5, so an earlier fall returns
  #  more: raise alive, e.g. env.reward.terms.alive=5)
  footstep: 10.0
  velocity_cost: 1.0
  effort_cost: 1.0
  crossing_legs: 1.0          # Eq. 11-15: weights of [54] are not stated in paper 000;
  velocity_deviation: 1.0     #   1.0 placeholders, set them per experiment
  pelvis_velocity_bonus: 1.0
  dense_effort: 1.0
  target_bonus: 1.0
  imu_roll: 1.0               # Eq. 10, weight 1 (paper 000 section 2.2)
  imu_pitch: 1.0
  imu_yaw: 1.0
normalise: []
