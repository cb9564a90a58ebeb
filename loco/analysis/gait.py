"""Gait figures from recorded rollouts (`loco.analysis.rollout`): joint kinematics vs the
reference gait over a normalised gait cycle (paper 002, its imitation target), the pelvis
IMU roll/pitch/yaw vs the recorded participant (paper 000 Fig. 8) and the pelvis path in
the ground plane (paper 000 Fig. 7). RMSE tables come with each figure.

`data` arguments take a `Rollout`, an .npz, a run folder (its `rollouts/<name>.npz`), or a
`{label: any of those}` mapping to compare runs (e.g. with / without the IMU terms).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from loco.analysis.plots import _done, figure
from loco.analysis.rollout import (
    Rollout,
    gait_cycles,
    heel_strikes,
    load_rollout,
    normalise_cycle,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from loco.data import GaitReference, ImuReference

PathLike = str | Path
Source = Rollout | PathLike
Many = Source | Mapping[str, Source]
POINTS = 101  # 0..100 % of the gait cycle


def rollouts(data: Many, name: str = "rollout") -> dict[str, Rollout]:
    """`{label: Rollout}` from any accepted `data` (module docs)."""
    if isinstance(data, Rollout):
        return {data.name: data}
    if isinstance(data, Mapping):
        return {str(k): v if isinstance(v, Rollout) else load_rollout(v, name)
                for k, v in data.items()}
    r = load_rollout(data, name)
    label = Path(data).name if Path(data).suffix != ".npz" else r.name
    return {label: r}


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean((np.asarray(a) - np.asarray(b)) ** 2)))


# ---- joint kinematics vs the reference gait (paper 002) --------------------------------
def cycles_of(rollout: Rollout, episode: int = 0, whole_episode_fallback: bool = True
              ) -> tuple[list[tuple[int, int]], bool]:
    """Left-heel-strike gait cycles of an episode, and whether the whole episode stands in
    for one cycle (no complete cycle: e.g. the body fell first; a warning says so)."""
    grf = rollout.episode("grf", episode)
    cycles = gait_cycles(grf[:, 1])
    if cycles:
        return cycles, False
    n = int(rollout.lengths[episode])
    msg = (f"rollout {rollout.name}, episode {episode}: no complete gait cycle in {n} steps "
           "(no two left heel strikes)")
    if not whole_episode_fallback or n < 2:
        raise ValueError(msg + "; record a longer episode of a policy that walks.")
    warnings.warn(msg + "; the whole episode is normalised as one cycle.", stacklevel=3)
    return [(0, n)], True


def _joint_cycles(r: Rollout, ref: GaitReference, joints: Sequence[str] | None,
                  cycles: list[tuple[int, int]], episode: int
                  ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{joint: (simulated cycles [n, POINTS], reference cycle [POINTS])} in degrees."""
    names = [j for j in (joints or ref.names) if j in r.joint_names and j in ref.names]
    if not names:
        raise KeyError(f"no joint in common between the rollout ({r.joint_names}) and the "
                       f"reference ({ref.names}).")
    q = r.episode("joints", episode)
    ref_cycle = normalise_cycle(np.vstack([ref.positions, ref.positions[:1]]), POINTS)
    # q[a:b + 1]: a cycle's samples and the next heel strike (100 %), like the reference
    return {j: (np.degrees(np.stack([normalise_cycle(q[a:b + 1, r.joint_names.index(j)],
                                                     POINTS) for a, b in cycles])),
                np.degrees(ref_cycle[:, ref.index(j)])) for j in names}


def _table(curves: Mapping[str, tuple[np.ndarray, np.ndarray]], whole: bool) -> pd.DataFrame:
    return pd.DataFrame([{"joint": j, "rmse_deg": _rmse(sim.mean(0), target),
                          "cycles": len(sim), "whole_episode": whole,
                          "rom_sim_deg": float(np.ptp(sim.mean(0))),
                          "rom_ref_deg": float(np.ptp(target))}
                         for j, (sim, target) in curves.items()])


def kinematics_table(data: Source, reference: GaitReference | None = None,
                     joints: Sequence[str] | None = None, episode: int = 0,
                     whole_episode_fallback: bool = True) -> pd.DataFrame:
    """Per joint: RMSE (deg) between the mean simulated cycle and the reference cycle over
    0-100 % of the cycle, the range of motion of both, and the number of cycles."""
    from loco.data import load_gait_reference

    r = next(iter(rollouts(data).values()))
    cycles, whole = cycles_of(r, episode, whole_episode_fallback)
    return _table(_joint_cycles(r, reference or load_gait_reference(), joints, cycles,
                                episode), whole)


def joint_kinematics(data: Source, reference: GaitReference | None = None,
                     joints: Sequence[str] | None = None, episode: int = 0,
                     whole_episode_fallback: bool = True,
                     save: PathLike | None = None) -> Figure:
    """Paper 002 style: each joint's angle over a normalised gait cycle (left heel strike
    to left heel strike, 0-100 %), mean +- 1 sd over the episode's cycles, against the
    reference gait (`loco.data.load_gait_reference`, default the committed cycle); RMSE
    in each title. Rows: hip flexion, hip adduction, knee, ankle; columns: right, left."""
    from loco.data import load_gait_reference

    r = next(iter(rollouts(data).values()))
    cycles, whole = cycles_of(r, episode, whole_episode_fallback)
    curves = _joint_cycles(r, reference or load_gait_reference(), joints, cycles, episode)
    table = _table(curves, whole)
    bases = list(dict.fromkeys(n.rsplit("_", 1)[0] for n in curves))
    fig, axes = figure(len(bases), 2, size=(8.0, 2.2 * len(bases) + 0.6), sharex=True)
    phase = np.linspace(0, 100, POINTS)
    for row, base in enumerate(bases):
        for col, side in enumerate(("r", "l")):
            ax, j = axes[row, col], f"{base}_{side}"
            if j not in curves:
                ax.set_visible(False)
                continue
            sim, target = curves[j]
            m, s = sim.mean(0), sim.std(0)
            ax.plot(phase, target, "k--", lw=1.2, label="reference")
            ax.plot(phase, m, color="tab:blue", lw=1.4, label=f"sim (n={len(sim)} cycles)")
            if len(sim) > 1:
                ax.fill_between(phase, m - s, m + s, color="tab:blue", alpha=0.25, lw=0)
            rmse = float(table.loc[table.joint == j, "rmse_deg"].iloc[0])
            ax.set_title(f"{j}: RMSE {rmse:.1f} deg", fontsize="small")
            ax.set_ylabel("angle (deg)")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("gait cycle (%)")
    axes[0, 0].legend(fontsize="x-small")
    if whole:
        fig.suptitle(f"{r.name}: no complete gait cycle, whole episode normalised",
                     fontsize="small")
    return _done(fig, save)


# ---- pelvis IMU vs reference (paper 000 Fig. 8) ----------------------------------------
IMU_AXES = ("roll", "pitch", "yaw")


def _imu_reference(r: Rollout) -> ImuReference:
    from loco.data import load_imu_reference

    path = (r.env_cfg or {}).get("imu_reference")
    return load_imu_reference(path)


def imu_table(data: Many, reference: ImuReference | None = None, seconds: float | None = 5.0,
              episode: int = 0) -> pd.DataFrame:
    """RMSE (deg) of the simulated pelvis IMU roll/pitch/yaw against the reference over the
    first `seconds` (paper 000: 5 s, 500 frames) or the whole episode (None), per rollout."""
    rows = []
    for label, r in rollouts(data).items():
        ref = reference or _imu_reference(r)
        sim = r.episode("imu_rpy", episode)
        n = len(sim) if seconds is None else min(len(sim), int(round(seconds / r.dt)))
        target = ref.at_step(np.arange(n))
        if not np.isfinite(sim[:n]).all():
            raise ValueError(f"rollout {label} has no IMU angles (the body has no imu "
                             "framequat sensor).")
        row = {"rollout": label, "steps": n}
        for k, axis in enumerate(IMU_AXES):
            row[f"rmse_{axis}_deg"] = _rmse(np.degrees(sim[:n, k]), np.degrees(target[:, k]))
        rows.append(row)
    return pd.DataFrame(rows)


def imu_tracking(data: Many, reference: ImuReference | None = None,
                 seconds: float | None = 5.0, episode: int = 0,
                 save: PathLike | None = None) -> Figure:
    """Paper 000 Fig. 8: the pelvis IMU roll, pitch and yaw of the simulated body vs the
    recorded participant (`loco.data.load_imu_reference`, the env's `imu_reference`) over
    the first `seconds`, one line per rollout, RMSE (deg) in the legend."""
    runs = rollouts(data)
    table = imu_table(runs, reference, seconds, episode)
    fig, axes = figure(3, 1, size=(7.0, 6.4), sharex=True)
    first = next(iter(runs.values()))
    ref = reference or _imu_reference(first)
    horizon = max(int(table["steps"].max()), 1)
    t_ref = np.arange(min(horizon, len(ref))) * ref.dt
    target = ref.at_step(np.arange(len(t_ref)))
    for k, axis in enumerate(IMU_AXES):
        ax = axes[k, 0]
        ax.plot(t_ref, np.degrees(target[:, k]), "k--", lw=1.2, label="reference (participant)")
        for (label, r), (_, row) in zip(runs.items(), table.iterrows()):
            sim = r.episode("imu_rpy", episode)[: int(row["steps"])]
            ax.plot(np.arange(len(sim)) * r.dt, np.degrees(sim[:, k]), lw=1.2,
                    label=f"{label}: RMSE {row[f'rmse_{axis}_deg']:.2f} deg")
        ax.set_ylabel(f"{axis} (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small")
    axes[-1, 0].set_xlabel("time (s)")
    return _done(fig, save)


# ---- pelvis path (paper 000 Fig. 7) ----------------------------------------------------
def path_table(data: Many, target: tuple[float, float] | None = (5.0, 0.0),
               episode: int = 0) -> pd.DataFrame:
    """Per rollout: distance walked forward, final / max lateral deviation from the straight
    line to `target`, the final distance to it (m), the foot steps (`foot_steps`) and the
    forward distance at the last one (`stepped_m`: what stepping covered, without the fall
    that ends an episode)."""
    rows = []
    for label, r in rollouts(data).items():
        xy = r.episode("ground_xy", episode)
        xy = xy - xy[0]
        strikes = foot_steps(r, episode)
        row: dict[str, Any] = {"rollout": label, "steps": len(xy),
                               "forward_m": float(xy[-1, 0]),
                               "lateral_final_m": float(xy[-1, 1]),
                               "lateral_max_m": float(np.abs(xy[:, 1]).max()),
                               "foot_steps": len(strikes),
                               "stepped_m": float(xy[strikes[-1], 0]) if len(strikes) else 0.0}
        if target is not None:
            row["to_target_m"] = float(np.hypot(*(np.asarray(target) - xy[-1])))
        rows.append(row)
    return pd.DataFrame(rows)


def foot_steps(r: Rollout, episode: int = 0, min_swing_s: float = 0.2) -> np.ndarray:
    """Steps (indices) where a foot lands after at least `min_swing_s` in the air and it is
    the other foot than at the previous landing: alternating steps, so that a falling
    body's bouncing or scuffing feet (contact chatter, short hops) are not counted."""
    grf = r.episode("grf", episode)
    swing = max(1, round(min_swing_s / r.dt))
    events = sorted((int(k), foot) for foot in range(2)
                    for k in heel_strikes(grf[:, foot], min_swing=swing))
    out, last = [], None
    for k, foot in events:
        if foot != last:
            out.append(k)
            last = foot
    return np.asarray(out, int)


def pelvis_path(data: Many, target: tuple[float, float] | None = (5.0, 0.0),
                episode: int = 0, save: PathLike | None = None) -> Figure:
    """Paper 000 Fig. 7 (a, c): the pelvis path in the ground plane (forward x, left y,
    from the start), one line per rollout, the straight line to `target` (difficulty 1:
    5 m ahead) and the largest lateral deviation in the legend."""
    runs = rollouts(data)
    table = path_table(runs, target, episode)
    fig, axes = figure(1, 1, size=(7.0, 3.2))
    ax = axes[0, 0]
    if target is not None:
        ax.plot([0, target[0]], [0, target[1]], color="0.6", lw=1, ls=":",
                label="straight path")
        ax.plot(*target, marker="*", ms=12, color="tab:red", ls="none", label="target")
    for (label, r), (_, row) in zip(runs.items(), table.iterrows()):
        xy = r.episode("ground_xy", episode)
        xy = xy - xy[0]
        line = ax.plot(xy[:, 0], xy[:, 1], lw=1.4,
                       label=f"{label}: max |lateral| {row['lateral_max_m']:.2f} m")[0]
        ax.plot(*xy[-1], marker="o", color=line.get_color(), ls="none")
    ax.set_xlabel("forward (m)")
    ax.set_ylabel("left (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small")
    return _done(fig, save)


# ---- excitations over the gait cycle (paper 004 Fig. 3 style) --------------------------
def excitation_cycle(data: Source, episode: int = 0, names: Sequence[str] | None = None,
                     whole_episode_fallback: bool = True,
                     save: PathLike | None = None) -> Figure:
    """Muscle excitations over a normalised gait cycle (mean over the episode's left heel
    strike cycles) as a heat map per leg (muscles split by their `_r`/`_l` names, from the
    rollout or `names`), and the mean +- 1 sd of the most modulated muscles below."""
    from loco.analysis.plots import _sides

    r = next(iter(rollouts(data).values()))
    cycles, whole = cycles_of(r, episode, whole_episode_fallback)
    act = r.episode("action", episode)
    names = list(names or r.action_names or [f"a{i}" for i in range(act.shape[1])])
    if len(names) != act.shape[1]:
        raise ValueError(f"{len(names)} names for {act.shape[1]} actions in {r.name}.")
    per = np.stack([normalise_cycle(act[a:b + 1], POINTS) for a, b in cycles])
    mean, sd = per.mean(0), per.std(0)
    sides = _sides(names)
    phase = np.linspace(0, 100, POINTS)
    fig, axes = figure(len(sides) + 1, 1,
                       size=(7.0, 1.2 + 0.12 * len(names) + 2.2 * len(sides)))
    image = None
    for ax, (side, idx) in zip(axes[:, 0], sides):
        image = ax.imshow(mean[:, idx].T, aspect="auto", origin="lower", vmin=0, vmax=1,
                          cmap="viridis", interpolation="nearest",
                          extent=(0, 100, -0.5, len(idx) - 0.5))
        ax.set_yticks(range(len(idx)), [names[i] for i in idx], fontsize=6)
        ax.set_title(f"{r.name}: mean of {len(cycles)} cycle(s)" + (f", {side}" if side else "")
                     + (" (whole episode)" if whole else ""), fontsize="small")
    fig.colorbar(image, ax=axes[:-1, 0].tolist(), label="excitation")
    ax = axes[-1, 0]
    for i in np.argsort(-np.ptp(mean, 0))[: min(4, len(names))]:
        line = ax.plot(phase, mean[:, i], lw=1.2, label=names[i])[0]
        ax.fill_between(phase, mean[:, i] - sd[:, i], mean[:, i] + sd[:, i],
                        color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("gait cycle (%)")
    ax.set_ylabel("excitation")
    ax.set_xlim(0, 100)
    ax.legend(fontsize="x-small", ncols=4)
    return _done(fig, save)
