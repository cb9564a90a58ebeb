# Segment-prioritised replay (paper 000 section 2.1, R2D2): overlapping segments, priority
# eta*max|delta| + (1-eta)*mean|delta|, alpha/beta annealed 0.1 -> 0.9 over 3000 updates.
name: segment_per
builder: loco.buffers.segment_per:make_segment_buffer
capacity: 250000        # transitions (stored as capacity / (segment_length - overlap) segments)
batch_size: 256         # segments per update
segment_length: 10
overlap: 5
alpha_init: 0.1
alpha_final: 0.9
beta_init: 0.1
beta_final: 0.9
anneal_updates: 3000
