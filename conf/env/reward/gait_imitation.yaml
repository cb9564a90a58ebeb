# Imitation of the measured gait cycle on the Walk task (paper 002's Eq. 3.3 terms) while
# standing up (Stand's alive term); not in paper 000. Forward incentives are added by name:
# imitation_speed (the pelvis speed against the cycle's), upright_progress, step_advance.
terms:
  stand_alive: 1.0
  imitation_pos: 0.6
  imitation_vel: 0.6
normalise: []
