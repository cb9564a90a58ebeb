"""Always-on safety layer between any policy and the exosuit (paper 003 section 3.3,
Appendix C, Tables 4-5).

Every command that reaches a device (surrogate or TCP) is a :class:`Command` produced by
:meth:`SafetyLayer.filter`; nothing else is ever sent. The filter

- replaces a command with any NaN/inf component by the safe no-inflation command
  (:data:`SAFE_COMMAND`, both durations 0, pressure 0) and counts it;
- clips every finite component to the Table 4 bounds (t1 in [0,20], d1 in [0,20],
  t2 in [60,80], d2 in [0,20] % of the gait cycle) and counts each clipped component;
- caps the actuator pressure at 206.8 kPa (a non-finite or negative pressure becomes 0).

`tolerance_violations` reports a measured state outside the Table 5 error tolerance
(+-5 % of the cycle for the four timings, theta - theta_target in [0, 40] deg); it is a
report, the layer never acts on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

# Table 4: safety bounds of u = [t1, d1, t2, d2] in % of the gait cycle.
COMMAND_LOW: tuple[float, float, float, float] = (0.0, 0.0, 60.0, 0.0)
COMMAND_HIGH: tuple[float, float, float, float] = (20.0, 20.0, 80.0, 20.0)
PRESSURE_CAP_KPA: float = 206.8  # section 3.3, constraint 1
# Table 4: target state s~ = [t_A, d_A, t_C, d_C] (% of cycle), theta_f (deg).
TARGET_STATE: tuple[float, float, float, float, float] = (14.0, 15.0, 68.0, 15.0, 60.0)
# Table 5: tolerance of s - s~ (timings in % of cycle, theta in deg).
TOLERANCE_LOW: tuple[float, ...] = (-5.0, -5.0, -5.0, -5.0, 0.0)
TOLERANCE_HIGH: tuple[float, ...] = (5.0, 5.0, 5.0, 5.0, 40.0)
COMMAND_NAMES = ("t1", "d1", "t2", "d2")


@dataclass(frozen=True)
class Command:
    """A timing command in % of the gait cycle plus the inflation pressure (kPa)."""

    t1: float
    d1: float
    t2: float
    d2: float
    pressure_kpa: float

    def as_list(self) -> list[float]:
        return [self.t1, self.d1, self.t2, self.d2]

    def to_json(self) -> dict[str, float]:
        return {"t1": self.t1, "d1": self.d1, "t2": self.t2, "d2": self.d2,
                "pressure_kpa": self.pressure_kpa}


# The fallback: no inflation at all (zero durations, zero pressure), onsets at their lower
# bounds so the command itself is inside Table 4.
SAFE_COMMAND = Command(COMMAND_LOW[0], 0.0, COMMAND_LOW[2], 0.0, 0.0)


def within_bounds(cmd: Command) -> bool:
    """True when `cmd` satisfies Table 4 and the pressure cap (the device-side check)."""
    vals = cmd.as_list()
    ok = all(math.isfinite(v) and lo <= v <= hi
             for v, lo, hi in zip(vals, COMMAND_LOW, COMMAND_HIGH))
    p = cmd.pressure_kpa
    return ok and math.isfinite(p) and 0.0 <= p <= PRESSURE_CAP_KPA


@dataclass
class SafetyCounters:
    """Counts since construction (or `reset_counts`)."""

    commands: int = 0
    nonfinite: int = 0          # commands replaced by SAFE_COMMAND
    clipped_components: int = 0  # timing components clipped to Table 4
    clipped_commands: int = 0    # commands with at least one clipped component
    pressure_capped: int = 0
    out_of_tolerance: int = 0    # gait samples outside Table 5


@dataclass
class SafetyLayer:
    """Table 4 clip + pressure cap + non-finite fallback, with counters (module docs)."""

    pressure_kpa: float = PRESSURE_CAP_KPA
    counters: SafetyCounters = field(default_factory=SafetyCounters)

    def filter(self, u_percent: Sequence[float], pressure_kpa: float | None = None
               ) -> tuple[Command, dict[str, int]]:
        """The command sent for the requested `u_percent` = [t1, d1, t2, d2] (%), and this
        call's counts (`nonfinite`, `clipped`, `pressure_capped`)."""
        c = self.counters
        c.commands += 1
        vals = [float(v) for v in u_percent]
        p = self.pressure_kpa if pressure_kpa is None else float(pressure_kpa)
        if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
            c.nonfinite += 1
            return SAFE_COMMAND, {"nonfinite": 1, "clipped": 0, "pressure_capped": 0}
        clipped = 0
        out = []
        for v, lo, hi in zip(vals, COMMAND_LOW, COMMAND_HIGH):
            w = min(max(v, lo), hi)
            clipped += int(w != v)
            out.append(w)
        capped = 0
        if not math.isfinite(p) or p < 0.0:
            p, capped = 0.0, 1
        elif p > PRESSURE_CAP_KPA:
            p, capped = PRESSURE_CAP_KPA, 1
        c.clipped_components += clipped
        c.clipped_commands += int(clipped > 0)
        c.pressure_capped += capped
        cmd = Command(*out, pressure_kpa=p)
        assert within_bounds(cmd)  # by construction; guards future edits
        return cmd, {"nonfinite": 0, "clipped": clipped, "pressure_capped": capped}

    def check_state(self, state_percent: Sequence[float]) -> list[bool]:
        """Table 5 report for a measured state; counts samples with any violation."""
        bad = tolerance_violations(state_percent)
        self.counters.out_of_tolerance += int(any(bad))
        return bad

    def reset_counts(self) -> None:
        self.counters = SafetyCounters()


def tolerance_violations(state_percent: Sequence[float],
                         target: Sequence[float] = TARGET_STATE) -> list[bool]:
    """Per component of s = [t_A, d_A, t_C, d_C (%), theta_f (deg)]: outside Table 5?"""
    out = []
    for s, t, lo, hi in zip(state_percent, target, TOLERANCE_LOW, TOLERANCE_HIGH):
        e = float(s) - float(t)
        out.append(not (math.isfinite(e) and lo <= e <= hi))
    return out
