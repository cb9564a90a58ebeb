# @package env.reference_init_blend_adapt
# Pace the start speed's lower bound from the gait's speed toward rest, judged only at
# near-standing poses (blend in [0, 0.25]), as half of each 20 band episodes walk 2 m.
paces: velocity
start: 1.0
target_m: 2.0
rate: 0.5
raise_below: 0.2
step: 0.05
window: 20
focus: 0.5
judge_at: [0.0, 0.25]
