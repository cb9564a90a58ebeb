# Uniform replay over a tensor storage (TorchRL ReplayBuffer + LazyTensorStorage).
name: plain
builder: loco.buffers.plain:make_plain_buffer
capacity: 1000000
batch_size: 256
n_steps: 1                              # >1: n-step transitions (loco/buffers/nstep.py)
gamma: ${oc.select:algo.gamma,0.99}     # discount of the n-step reward sums
