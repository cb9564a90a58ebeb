# Paper 002 Eq. 3.4: 0.6 imitation of the reference gait + 0.4 goal (distance, alive).
terms:
  imitation_pos: 0.6
  imitation_vel: 0.6
  distance: 0.4
  alive: 0.4
normalise: []
