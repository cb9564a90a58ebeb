"""Periodic signals: a gait cycle as ``values[k]`` at phase ``k / T``, ``k = 0..T-1``.

The sample at phase 1 is the sample at phase 0, so every operation here wraps around:
interpolation between the last and the first sample, central differences across the
seam. A measured cycle rarely closes exactly (the last frame is not one step before the
first); :func:`close_cycle` removes that mismatch so the seam carries no jump.
"""

from __future__ import annotations

import numpy as np


def close_cycle(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Make an open cycle ``[N, J]`` periodic by removing a linear drift.

    The value one step after the last sample is extrapolated linearly; its difference
    ``e`` from the first sample is the mismatch. Sample ``k`` is shifted by ``-e * k / N``,
    so the extrapolated sample after the last one lands on the first. Returns the
    corrected values and ``e`` per column (how much was removed at the seam).
    """
    values = np.asarray(values, dtype=float)
    n = len(values)
    mismatch = 2.0 * values[-1] - values[-2] - values[0]
    ramp = (np.arange(n, dtype=float) / n).reshape((n,) + (1,) * (values.ndim - 1))
    return values - ramp * mismatch, mismatch


def seam_jump(values: np.ndarray) -> np.ndarray:
    """Per column, how far the first sample is from the linear continuation of the last two."""
    values = np.asarray(values, dtype=float)
    return np.abs(2.0 * values[-1] - values[-2] - values[0])


def resample_cycle(phase: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Periodic linear interpolation of samples at ``phase`` (in [0, 1)) onto ``k / n``."""
    grid = np.arange(n) / n
    values = np.asarray(values, dtype=float)
    cols = values.reshape(len(values), -1)
    out = np.stack([np.interp(grid, phase, c, period=1.0) for c in cols.T], axis=1)
    return out.reshape((n, *values.shape[1:]))


def periodic_derivative(values: np.ndarray, dt: float) -> np.ndarray:
    """Central differences with wrap-around: ``(x[k+1] - x[k-1]) / (2 dt)``, indices mod T."""
    values = np.asarray(values, dtype=float)
    return (np.roll(values, -1, axis=0) - np.roll(values, 1, axis=0)) / (2.0 * dt)


def interp_phase(values: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Sample a periodic ``values[T, ...]`` at ``phase`` (any shape; wrapped into [0, 1)).

    Linear between neighbouring samples; between the last sample and the first for phases
    in ``((T-1)/T, 1)``. Returns ``phase.shape + values.shape[1:]``.
    """
    phase = np.asarray(phase, dtype=float)
    if not np.all(np.isfinite(phase)):
        raise ValueError("phase contains NaN or inf")
    t = len(values)
    pos = np.mod(phase, 1.0) * t
    lo = np.floor(pos).astype(np.int64) % t
    frac = pos - np.floor(pos)
    hi = (lo + 1) % t
    frac = frac.reshape(frac.shape + (1,) * (np.ndim(values) - 1))
    return (1.0 - frac) * values[lo] + frac * values[hi]


def lowpass_cycle(values: np.ndarray, period: float, cutoff_hz: float) -> np.ndarray:
    """Keep the Fourier harmonics of a periodic ``values[N, ...]`` up to ``cutoff_hz``.

    Harmonic ``k`` has frequency ``k / period``; higher ones are removed. The periodic
    counterpart of the low-pass filter usually run on measured kinematics (Winter's 6 Hz),
    without the start-up transients of a recursive filter.
    """
    values = np.asarray(values, dtype=float)
    spectrum = np.fft.rfft(values, axis=0)
    keep = np.arange(spectrum.shape[0]) / period <= cutoff_hz
    spectrum[~keep] = 0.0
    return np.fft.irfft(spectrum, n=len(values), axis=0)
