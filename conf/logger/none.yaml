# No metric files (progress bar only); checkpoints are still written.
backends: []
