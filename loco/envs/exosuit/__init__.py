"""Paper 003's soft knee exosuit at gait-cycle level: the TorchRL env (`env`), the safety
layer (`safety`), the human-exosuit surrogate (`surrogate`, not a validated human model)
and the line-delimited JSON device protocol (`tcp`, PROTOCOL.md)."""
