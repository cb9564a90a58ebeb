# @package env.target_heading_adapt
# Widen the targets' heading range (difficulty 2: +-90 deg) from straight ahead as the walker
# follows them: each window of 10 finished episodes in which half travel within ~25 deg of
# their target's direction (mean cos >= 0.9) widens the drawn share by 0.1.
start: 0.0
target: 0.9
rate: 0.5
step: 0.1
window: 10
min_speed: 0.3
