# CSV plus Weights & Biases, offline by default (sync later with `wandb sync`).
backends: [csv, wandb]
wandb:
  project: loco
  mode: offline
