"""Networks. They know nothing of losses: each factory returns TensorDict modules."""
