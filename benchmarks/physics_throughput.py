"""Raw MuJoCo physics throughput of the generated bodies (the floor of every task's speed).

For each scene: ``mj_step`` calls per wall-clock second on one thread with constant mid
muscle excitation from the ``standing`` keyframe (reset when the pelvis drops below 0.5 m so
the measurement is not of a body lying on the floor), and the simulated seconds per wall
second that gives. Writes a Markdown table to ``benchmarks/results/physics_throughput.md``.

    python benchmarks/physics_throughput.py [--seconds 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import mujoco

from loco.machine import cpu_name

REPO = Path(__file__).resolve().parents[1]
SCENES = [
    "gait14dof22musc.xml",
    "gait14dof22musc_uneven.xml",
    "gait14dof22musc_planar.xml",
    "transfemoral_amputee.xml",
    "transfemoral_amputee_uneven.xml",
]


def measure(path: Path, seconds: float) -> dict:
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    key = m.key("standing").id
    ty = m.joint("pelvis_ty").qposadr[0]

    def reset() -> None:
        mujoco.mj_resetDataKeyframe(m, d, key)
        for a in range(m.nu):
            muscle = m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE
            d.ctrl[a] = 0.5 if muscle else 0.0

    reset()
    for _ in range(200):  # warm-up
        mujoco.mj_step(m, d)
    steps, resets = 0, 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            mujoco.mj_step(m, d)
        steps += 100
        if d.qpos[ty] < 0.5:
            reset()
            resets += 1
    wall = time.perf_counter() - t0
    return {"scene": path.name, "nv": m.nv, "nu": m.nu, "dt": m.opt.timestep,
            "steps_per_s": steps / wall, "sim_s_per_wall_s": steps * m.opt.timestep / wall,
            "resets": resets}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks/results/physics_throughput.md")
    args = ap.parse_args()
    rows = [measure(REPO / "assets/models" / s, args.seconds) for s in SCENES]
    lines = [
        "# Physics throughput (single thread, `python benchmarks/physics_throughput.py`)",
        "",
        f"- machine: {platform.machine()}, {os.cpu_count()} logical cores visible, "
        f"{cpu_name()}; Python {platform.python_version()}; "
        f"MuJoCo {mujoco.__version__}",
        f"- {args.seconds:g} s per scene, constant 0.5 excitation from `standing`, "
        "reset when pelvis < 0.5 m; integrator implicitfast",
        "",
        "| scene | nv | actuators | timestep [s] | mj_step/s | simulated s / wall s |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['nv']} | {r['nu']} | {r['dt']:g} | "
                     f"{r['steps_per_s']:,.0f} | {r['sim_s_per_wall_s']:,.0f} |")
        print(lines[-1])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
