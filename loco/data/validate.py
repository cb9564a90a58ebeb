"""Checks on reference data, each failing with an error that says where and what to do.

Reference files come from many tools (OpenSim, IMU vendors, spreadsheets), and their
mistakes are silent in training: a column in degrees read as radians is a target 57 times
too large. Every check here raises :class:`ReferenceDataError` naming the file, the
column and, where it applies, the file line, plus the fix.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

# An angle beyond 2*pi rad is not a joint or pelvis angle in radians.
MAX_RADIANS = 2.0 * np.pi
# If every angle column of a file stays within +-pi, a file in degrees would be a
# near-still pose (under 3.2 degrees everywhere); far more likely it is in radians.
MIN_DEGREES_PEAK = np.pi


class ReferenceDataError(ValueError):
    """A reference file that cannot be used as it is; the message says why and how to fix it."""


def _where(path: Path | str, line: int | None = None) -> str:
    return f"{path}" if line is None else f"{path}, line {line}"


def check_columns(path: Path | str, available: Sequence[str], required: Sequence[str]) -> None:
    """Raise if any of ``required`` is not among ``available``, listing all missing ones."""
    missing = [c for c in required if c not in available]
    if missing:
        raise ReferenceDataError(
            f"{path}: missing column(s) {missing}; the file has {list(available)}. "
            "Rename the file's columns or pass a column mapping "
            "(source column -> loco joint name) that names existing columns."
        )


def check_finite(path: Path | str, name: str, values: np.ndarray, lines: np.ndarray) -> None:
    """Raise at the first NaN/inf in column ``name`` (``lines``: file line of each row)."""
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        row = int(bad[0])
        raise ReferenceDataError(
            f"{_where(path, int(lines[row]))}: column '{name}' is {values[row]} "
            f"({bad.size} non-finite value(s) in that column). Fill or interpolate the gap "
            "in the source data, or cut the file to a clean stretch."
        )


def check_time(path: Path | str, time: np.ndarray, lines: np.ndarray) -> None:
    """Raise unless ``time`` is strictly increasing (names the first offending line)."""
    if time.size < 2:
        raise ReferenceDataError(f"{path}: needs at least 2 rows, has {time.size}.")
    step = np.diff(time)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        row = int(bad[0]) + 1
        raise ReferenceDataError(
            f"{_where(path, int(lines[row]))}: time {time[row]} does not increase "
            f"(previous row: {time[row - 1]}). Time must be strictly increasing: sort the "
            "rows and remove duplicated samples."
        )


def check_units(
    path: Path | str,
    columns: dict[str, np.ndarray],
    in_degrees: bool,
    lines: np.ndarray,
) -> None:
    """Raise if angle ``columns`` obviously contradict the declared unit.

    Radians declared but a value beyond 2*pi: the file is in degrees. Degrees declared but
    every column within +-pi: the file is in radians. Pass ``check_units=False`` to the
    loader to accept such data anyway.
    """
    if not columns:
        return
    if not in_degrees:
        for name, values in columns.items():
            row = int(np.argmax(np.abs(values)))
            if abs(values[row]) > MAX_RADIANS:
                raise ReferenceDataError(
                    f"{_where(path, int(lines[row]))}: column '{name}' is {values[row]:.4g}, "
                    "declared in radians, but an angle beyond 2*pi rad means the file is in "
                    "degrees. Declare degrees (`inDegrees=yes` in the header, or "
                    "in_degrees=True), or pass check_units=False if the value is right."
                )
    else:
        peak = max(float(np.max(np.abs(v))) for v in columns.values())
        if peak < MIN_DEGREES_PEAK:
            raise ReferenceDataError(
                f"{path}: declared in degrees, but every angle column "
                f"({', '.join(columns)}) stays within +-{peak:.3g}, i.e. under pi: this looks "
                "like radians. Declare radians (`inDegrees=no` in the header, or "
                "in_degrees=False), or pass check_units=False if the motion really is that "
                "small."
            )


def detect_degrees(columns: dict[str, np.ndarray]) -> bool:
    """Guess the unit of undeclared angle columns: degrees iff some value exceeds 2*pi."""
    return any(float(np.max(np.abs(v))) > MAX_RADIANS for v in columns.values())
