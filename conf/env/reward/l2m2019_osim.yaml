# osim-rl L2M2019Env's reward, both rounds (get_reward_1 at difficulty 0-2, get_reward_2 at
# 3): each round's terms pay only in that round (loco/rewards/l2m2019_rounds.py).
terms:
  alive: 0.1
  footstep: 10.0
  velocity_cost_r1: 1.0
  velocity_cost_r2: 3.0
  effort_cost: 1.0
  success_bonus: 10.0
  target_reached: 500.0
normalise: []
