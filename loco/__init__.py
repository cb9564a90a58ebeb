"""loco: a TorchRL research framework for musculoskeletal locomotion on MuJoCo."""

__version__ = "0.1.0"
