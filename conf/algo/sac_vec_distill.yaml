# @package _global_
# Paper 000 section 2.3 / Eq. 17: distil a body-state-only sac_vec teacher into a student
# that also sees the target field, then RL fine-tuning on Walk difficulty 1.
#   python -m loco.train +algo=sac_vec_distill algo.teacher=<teacher run dir>
defaults:
  - sac_vec
  - override /env: walk
  - _self_
env:
  difficulty: 1
algo:
  name: sac_vec_distill
  recipe: loco.algos.sac_vec_distill
  teacher: ???              # a sac_vec run dir, checkpoint or agent:<name> with env.obs_exclude=[v_tgt]
  teacher_frames: null      # where the teacher saved no replay buffer (an agent): distil on this
                            #   many frames of its own stochastic rollouts in its eval_env setting
  distill_updates: 2000
  distill_batch: 128        # paper 000: batch 128, lr 1e-4, hidden 1024
  distill_lr: 1.0e-4
  noise_std: 0.1            # v ~ N(0, noise_std) in place of the field during distillation
  dagger_rounds: 0          # DAgger rounds after Eq. 17 (not in paper 000): the student acts
                            #   in its eval_env setting and the teacher labels its states
  dagger_frames: null       # student frames per DAgger round (kept over the rounds)
  dagger_updates: null      # updates per round; each batch: a teacher batch (distill_batch
                            #   states, or their segments' valid steps) + distill_batch visited
  actor: {hidden: 1024, depth: 4, activation: elu, layer_norm: true, residual: true}
  critic: {hidden: 1024, depth: 4, activation: relu, layer_norm: true, residual: true}
