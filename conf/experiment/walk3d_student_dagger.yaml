# @package _global_
# walk3d_student (paper 000 section 2.3, Eq. 17: the registered walker distilled into a
# student that observes the 339-value L2M2019 state with the target field and its own gait
# clock) with DAgger rounds after the distillation: the student walks from the standing
# keyframe at rest (its eval_env setting), the teacher labels the states it visits, and the
# distillation goes on over teacher + visited states. Then trained on as walk3d_student.
# python -m loco.train +experiment=walk3d_student_dagger   (20k + 4 x 5k distillation
#   updates, 4 x 10k student frames, then 150k frames of training on)
# Departs from the paper (beyond walk3d_student's departures): the DAgger rounds (Ross et
# al. 2011): distilled on the teacher's states alone, the student fell from rest off the
# states the teacher showed it (experiments/README.md).
defaults:
  - walk3d_student
  - _self_

algo:
  dagger_rounds: 4
  dagger_frames: 10000
  dagger_updates: 5000
