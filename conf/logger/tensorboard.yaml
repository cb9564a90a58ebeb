# CSV plus TensorBoard event files under <run>/tensorboard.
backends: [csv, tensorboard]
