# Paper 000's reward vector without the IMU terms: the L2M2019 terms and the Eq. 11-15
# shaping (the "without IMU" condition of the paper's comparison).
terms:
  alive: 0.1                  # r_env: L2M2019 (Eq. 1-2)
  # (with these weights a falling step returns about -4, so an earlier fall returns
  #  more: raise alive, e.g. env.reward.terms.alive=5)
  footstep: 10.0
  velocity_cost: 1.0
  effort_cost: 1.0
  crossing_legs: 1.0          # Eq. 11-15: weights of [54] are not stated in paper 000;
  velocity_deviation: 1.0     #   1.0 placeholders, set them per experiment
  pelvis_velocity_bonus: 1.0
  dense_effort: 1.0
  target_bonus: 1.0
normalise: []
