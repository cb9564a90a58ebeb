"""Reference data: loading, validating and resampling gait cycles and IMU traces.

- :mod:`loco.data.reference`: what the tasks use, :func:`load_gait_reference` (a
  phase-indexed cycle) and :func:`load_imu_reference` (a pelvis roll/pitch/yaw trace);
- :mod:`loco.data.loaders`: CSV and OpenSim ``.mot``/``.sto`` reading with column mapping,
  units and validation; :mod:`loco.data.cycle`: periodic resampling and phase lookup;
- :mod:`loco.data.build_reference`: regenerates ``assets/reference/`` from the measured
  cycle in ``shared/reference/gait``.
"""

from loco.data.reference import (
    GaitReference,
    ImuReference,
    load_gait_reference,
    load_imu_reference,
)
from loco.data.validate import ReferenceDataError

__all__ = [
    "GaitReference",
    "ImuReference",
    "ReferenceDataError",
    "load_gait_reference",
    "load_imu_reference",
]
