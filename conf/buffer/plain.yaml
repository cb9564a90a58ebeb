# Uniform replay over a tensor storage (TorchRL ReplayBuffer + LazyTensorStorage).
name: plain
builder: loco.buffers.plain:make_plain_buffer
capacity: 1000000
batch_size: 256
