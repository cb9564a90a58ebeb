"""Thelen2003 (OpenSim) muscle parameters -> MuJoCo ``<muscle>`` actuator parameters.

MuJoCo's muscle is a rigid-tendon Hill model on the actuator length ``l`` (here the
spatial tendon's length): normalised length ``L = (l - LT) / L0`` and velocity
``V = dl/dt / L0`` feed the piecewise-quadratic curves FL(L; lmin, lmax),
FV(V; vmax, fvmax) and FP(L; lmax, fpmax); force ``= -F0 (a FL FV + FP)``. ``L0`` and ``LT``
are not given directly: MuJoCo derives them from ``lengthrange`` and ``range`` as
``L0 = (lr1 - lr0) / (r1 - r0)``, ``LT = lr0 - r0 L0``. We therefore choose ``L0``/``LT``
first and then write ``range`` so that they come out exactly.

Mapping (all per muscle, see ``assets/models/README.md`` for the rationale):

- ``F0 = Fmax cos(alpha0)`` (tendon-direction force at optimal fibre length), times an
  optional global strength factor (the amputee paper's +50 %).
- Physiological rigid-tendon lengths: optimum at MTU length ``l* = l_slack + l_opt cos a0``
  and ``L0_phys = l_opt cos a0``. Where the MTU excursion over the joint-range box does not
  fit inside [lmin, lmax] with ``L0_phys`` (long-tendon bi-articular muscles: a rigid tendon
  has to absorb what the elastic tendon would stretch), ``L0`` is scaled up by the smallest
  factor ``s >= 1`` that makes it fit, keeping ``l*`` (so the force-length peak stays at the
  physiological MTU length): ``L0 = s L0_phys``, ``LT = l* - L0``.
- ``vmax = vmax_osim l_opt / (L0 cos a0)`` (fibre velocity = MTU velocity x cos a).
- ``fpmax`` such that FP reaches ``Fmax`` at the MTU length where Thelen's passive element
  does (fibre strain ``FmaxMuscleStrain``), i.e. at ``L = 1 + e0 / s``.
- ``fvmax = 1.8`` (Thelen's eccentric force asymptote ``Flen``); ``lmin, lmax = 0.05, 1.95``:
  the widest symmetric MuJoCo FL that is still zero at a positive length, the closest fit to
  Thelen's Gaussian FL (exp(-(L-1)^2/0.45)); RMS error 0.10 over L in [0.3, 1.7].
- ``timeconst = (tau_act, tau_deact)`` = (0.01, 0.04) s.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from loco.assets_build.osim import Muscle

LMIN, LMAX = 0.05, 1.95
FVMAX = 1.8
MARGIN = 0.03  # normalised-length margin kept inside [lmin, lmax]


@dataclass
class MjMuscleParams:
    """Everything written onto one ``<muscle>`` element, plus bookkeeping for the report."""

    name: str
    force: float
    L0: float
    LT: float
    lengthrange: tuple[float, float]
    range: tuple[float, float]
    lmin: float
    lmax: float
    vmax: float
    fpmax: float
    fvmax: float
    timeconst: tuple[float, float]
    scale_s: float  # L0 / L0_phys


def _fp_shape(L: float, lmax: float) -> float:
    """MuJoCo passive force at normalised length ``L`` for ``fpmax = 1`` (from mujoco)."""
    prm = np.array([0.0, 1.0, 1.0, 200.0, LMIN, lmax, 1.0, 1.0, 1.2])
    return -mujoco.mju_muscleBias(L, np.array([0.0, 1.0]), 1.0, prm)


def map_muscle(m: Muscle, mtu_range: tuple[float, float], strength: float = 1.0) -> MjMuscleParams:
    """Map one Thelen muscle, given the min/max MTU length of its MuJoCo path."""
    cos_a = float(np.cos(m.pennation))
    L0_phys = m.l_opt * cos_a
    l_star = m.l_slack + L0_phys
    lo, hi = mtu_range
    # smallest s >= 1 with 1 + (lo - l*)/(s L0) >= LMIN + MARGIN
    # and 1 + (hi - l*)/(s L0) <= LMAX - MARGIN
    need_lo = (l_star - lo) / (L0_phys * (1 - LMIN - MARGIN))
    need_hi = (hi - l_star) / (L0_phys * (LMAX - MARGIN - 1))
    s = float(max(1.0, need_lo, need_hi))
    L0 = s * L0_phys
    LT = l_star - L0
    r = ((lo - LT) / L0, (hi - LT) / L0)
    e0 = m.muscle_strain
    fpmax = 1.0 / _fp_shape(1.0 + e0 / s, LMAX)
    return MjMuscleParams(
        name=m.name,
        force=m.fmax * cos_a * strength,
        L0=L0,
        LT=LT,
        lengthrange=(lo, hi),
        range=r,
        lmin=LMIN,
        lmax=LMAX,
        vmax=m.vmax * m.l_opt / (L0 * cos_a),
        fpmax=fpmax,
        fvmax=FVMAX,
        timeconst=(m.tau_act, m.tau_deact),
        scale_s=s,
    )
