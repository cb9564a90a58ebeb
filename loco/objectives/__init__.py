"""TorchRL loss modules and target computations the paper algorithms add."""
