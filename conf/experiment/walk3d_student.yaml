# @package _global_
# Paper 000 section 2.3 (Eq. 17) on the 3D walker: the registered walker (agent
# walk3d_from_rest, which does not see the target field) distilled into a student that
# observes the L2M2019 state with the target field (339 values) and its own gait clock (the
# phase group the teacher had; the field goes between them), then trained on with sac_vec in
# the walker's last stage's setting on difficulty 1 (the target 5 m ahead).
# python -m loco.train +experiment=walk3d_student   (20k distillation updates + 150k frames;
#   ~1 h alone on one core)
# Departs from the paper: the teacher imitates the measured gait and has a clock; the student
# is the teacher's size (4 x 256 residual, not 4 x 1024: fine-tuning runs on CPU); the
# teacher's states are 50k frames of its own stochastic walks from rest (it kept no replay
# buffer); 20k distillation updates with the field replaced by N(0, 1) noise, not N(0, 0.1)
# (with the paper's 0.1 and 2k updates the student's excitations were 0.146 RMSE off the
# teacher's under the real field, 0.062 under the noise, and it fell in 1.2 s; with these
# 0.045 under either: experiments/README.md); the actor stays as distilled for the first 20k
# frames (critic-only updates), so the evaluations up to then measure the distilled student.
defaults:
  - walk3d_finetune
  - _self_

algo:
  name: sac_vec_distill
  recipe: loco.algos.sac_vec_distill
  pretrained: null
  teacher: agent:walk3d_from_rest
  teacher_frames: 50000
  distill_updates: 20000
  distill_batch: 128        # paper 000: batch 128, lr 1e-4
  distill_lr: 1.0e-4
  noise_std: 1.0            # v ~ N(0, noise_std) in place of the field while distilling
                            #   (paper 000: 0.1; the real field's values reach ~1.4 m/s)
env:
  obs_exclude: []           # the target field observed
