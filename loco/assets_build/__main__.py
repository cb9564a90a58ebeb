"""Regenerate every file in ``assets/models/``: ``python -m loco.assets_build``.

Writes, for each body (3D, planar, transfemoral amputee, and each of them with
elastic-tendon-fitted muscles, ``*_et``) and terrain (flat, uneven), one
self-contained MJCF scene; the uneven heightfield; the OpenSim reference moment arms the
tests compare against (``reference/osim_moment_arms.json``); and ``VALIDATION.md``.
Options: ``--osim-dir`` (default ``../shared/reference/osim`` next to the repository),
``--out`` (default ``assets/models``), ``--amputee-strength`` (paper 002's 1.5 writes
``transfemoral_amputee_strong*.xml`` in addition). ``python -m loco.assets_build check
<body yaml>`` checks a body against the tasks instead (`loco.assets_build.check`);
``python -m loco.assets_build myoleg [--out DIR]`` converts MyoSuite's MyoLeg from the
installed myo-sim package into a loco body (`loco.assets_build.myoleg`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import yaml

from loco.assets_build import terrain, validate
from loco.assets_build.fibre_table import fibre_table
from loco.assets_build.moment_arms import OsimKinematics
from loco.assets_build.osim import load_osim
from loco.assets_build.osim_to_mjcf import BuildInfo, Variant, build_mjcf

REPO = Path(__file__).resolve().parents[2]
OSIM_3D = "gait14dof22musc_20170320.osim"
OSIM_PLANAR = "gait14dof22musc_planar_20170320.osim"


def bodies(strength: float | None) -> list[tuple[Variant, str]]:
    out = [
        (Variant("gait14dof22musc"), OSIM_3D),
        (Variant("gait14dof22musc_planar", planar=True), OSIM_PLANAR),
        (Variant("transfemoral_amputee", amputee=True), OSIM_3D),
        # rigid-tendon muscles fitted to OpenSim's elastic-tendon force-length curves
        (Variant("gait14dof22musc_et", tendon="elastic"), OSIM_3D),
        (Variant("gait14dof22musc_planar_et", planar=True, tendon="elastic"), OSIM_PLANAR),
        (Variant("transfemoral_amputee_et", amputee=True, tendon="elastic"), OSIM_3D),
    ]
    if strength is not None:
        out.append((Variant("transfemoral_amputee_strong", amputee=True, strength=strength),
                    OSIM_3D))
    return out


def scene_name(body: str, kind: str) -> str:
    return f"{body}.xml" if kind == "flat" else f"{body}_{kind}.xml"


def body_yaml(model_path: Path, name: str) -> dict:
    """The bring-your-own-body YAML for one of our generated bodies."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(model_path))
    joints = [m.joint(j).name for j in range(m.njnt)]
    muscles = [m.actuator(a).name for a in range(m.nu)
               if m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE]
    feet = {side: [m.geom(g).name for g in range(m.ngeom)
                   if m.geom_group[g] == 2 and m.body(m.geom_bodyid[g]).name.endswith(f"_{side}")]
            for side in ("r", "l")}
    return {
        "name": name,
        "mjcf": {kind: scene_name(name, kind) for kind in terrain.TERRAINS},
        "root_joints": [j for j in joints if j.startswith("pelvis")],
        "height_joint": "pelvis_ty",
        "joints": [j for j in joints if not j.startswith("pelvis")],
        "muscles": muscles,
        "motors": [m.actuator(a).name for a in range(m.nu) if m.actuator(a).name not in muscles],
        "feet": feet,
        "grf_sensors": {"r": "grf_r", "l": "grf_l"},
        "imu": {"site": "imu", "accelerometer": "imu_acc", "gyro": "imu_gyro",
                "framequat": "imu_quat"},
        "keyframe": "standing",
    }


def reference_table(osim_dir: Path) -> dict:
    """OpenSim-geometry moment arms/lengths at neutral and along each joint's range."""
    osim = load_osim(osim_dir / OSIM_3D)
    kin = OsimKinematics(osim)
    q0 = kin.default_q()
    out: dict = {"source": OSIM_3D, "convention": "r = -dl/dq [m]", "neutral": {}, "length": {}}
    for name, mus in osim.muscles.items():
        out["length"][name] = kin.length(mus, q0)
        out["neutral"][name] = {
            c: kin.moment_arm(mus, c, q0)
            for c in osim.coordinates
            if not c.startswith(("pelvis", "lumbar", "hip_rotation"))
            and abs(kin.moment_arm(mus, c, q0)) > 1e-6
        }
    return out


def _report(rows: list[str], name: str, xml: Path, info: BuildInfo, osim_dir: Path) -> None:
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(xml))
    osim = load_osim(osim_dir / (OSIM_PLANAR if "planar" in name else OSIM_3D))
    rows.append(f"\n## {name}\n")
    rows.append(f"- nq={model.nq}, nv={model.nv}, muscles="
                f"{sum(model.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON)}, "
                f"actuators={model.nu},"
                f" timestep={model.opt.timestep} s")
    rows.append(f"- total mass: {model.body_subtreemass[0]:.4f} kg "
                f"(OpenSim {osim.total_mass():.4f})")
    if "amputee" not in name:
        seg_mj, seg_os = validate.segment_lengths_mj(model), validate.segment_lengths_osim(osim)
        worst = max(abs(seg_mj[k] - seg_os[k]) / seg_os[k] for k in seg_os)
        rows.append(f"- segment lengths (hip, thigh, shank, lumbar): worst relative error "
                    f"{worst * 100:.4f} %")
    for k, (emax, emean) in info.knee_fit_err.items():
        rows.append(f"- {k}: fixed-pivot knee reproduces the OpenSim tibia origin path within "
                    f"{emax * 1000:.1f} mm (mean {emean * 1000:.1f} mm) over the knee range")
    rows.append(f"- standing keyframe pelvis height: {info.standing_height:.4f} m; rigid-posture "
                f"quiet-standing sink: {validate.rigid_standing_sink(str(xml)) * 1000:.3f} mm")
    bad, exempt = validate.sign_violations(model, osim)
    rows.append(f"- anatomical moment-arm signs over joint ranges: {len(bad)} violations, "
                f"{len(exempt)} exempt samples (OpenSim itself non-anatomical/|r|<3 mm, or knee "
                f"flexion > 130 deg)")
    for r in exempt:
        rows.append(f"  - exempt: {r[0]} {r[1]} at {r[2]:.0f} deg: MuJoCo {r[3] * 100:.2f} cm, "
                    f"OpenSim {r[4] * 100:.2f} cm")
    rows.append("\n| muscle | joint | MuJoCo r [cm] | OpenSim r [cm] | error |\n"
                "|---|---|---|---|---|")
    for r in validate.neutral_moment_arms(model, osim):
        err = abs(r["mujoco"] - r["opensim"]) / abs(r["opensim"]) * 100
        rows.append(f"| {r['muscle']} | {r['joint']} | {r['mujoco'] * 100:.2f} | "
                    f"{r['opensim'] * 100:.2f} | {err:.0f} % |")
    rows.append("\n| muscle | L range over joint box | [lmin, lmax] | L0/L0_phys | F0 [N] |"
                " vmax [L0/s] | fpmax |\n|---|---|---|---|---|---|---|")
    ext = validate.normalized_length_extremes(model)
    for mname, mp in info.muscles.items():
        lo, hi, lmin, lmax = ext[mname]
        rows.append(f"| {mname} | [{lo:.3f}, {hi:.3f}] | [{lmin:g}, {lmax:g}] | {mp.scale_s:.3f} | "
                    f"{mp.force:.1f} | {mp.vmax:.2f} | {mp.fpmax:.3f} |")


def main(argv: list[str] | None = None) -> None:
    import sys

    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["check"]:  # python -m loco.assets_build check <body yaml>
        from loco.assets_build.check import main as check

        return check(argv[1:])
    if argv[:1] == ["myoleg"]:  # python -m loco.assets_build myoleg [--out DIR]
        from loco.assets_build.myoleg import main as myoleg

        return myoleg(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--osim-dir", type=Path, default=REPO.parent / "shared/reference/osim")
    ap.add_argument("--out", type=Path, default=REPO / "assets/models")
    ap.add_argument("--amputee-strength", type=float, default=None)
    ap.add_argument("--no-report", action="store_true")
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    terrain.write_hfield(out / terrain.HFIELD_FILE, terrain.uneven_heights())
    (out / "reference").mkdir(exist_ok=True)
    ref = reference_table(args.osim_dir)
    (out / "reference/osim_moment_arms.json").write_text(json.dumps(ref, indent=1) + "\n")
    fibres = fibre_table(args.osim_dir / OSIM_3D)
    (out / "reference/l2m2019_fibres.json").write_text(json.dumps(fibres, indent=1) + "\n")
    rows = ["# Validation report (generated by `python -m loco.assets_build`)\n",
            f"MuJoCo {__import__('mujoco').__version__}; numbers below are measured on the "
            "generated files."]
    for variant, osim_file in bodies(args.amputee_strength):
        osim = load_osim(args.osim_dir / osim_file)
        info = None
        for kind in terrain.TERRAINS:
            t0 = time.time()
            xml, info, _ = build_mjcf(osim, variant, terrain=kind)
            path = out / scene_name(variant.name, kind)
            path.write_text(xml)
            print(f"wrote {path.relative_to(REPO) if path.is_relative_to(REPO) else path} "
                  f"({time.time() - t0:.2f} s)")
        (out / "bodies").mkdir(exist_ok=True)
        spec = body_yaml(out / scene_name(variant.name, "flat"), variant.name)
        header = (f"# Body spec for {variant.name} (generated by `python -m loco.assets_build`).\n"
                  "# mjcf paths are relative to assets/models/; see loco/envs/body.py.\n")
        (out / f"bodies/{variant.name}.yaml").write_text(
            header + yaml.safe_dump(spec, sort_keys=False))
        if not args.no_report:
            _report(rows, variant.name, out / scene_name(variant.name, "flat"), info,
                    args.osim_dir)
    if not args.no_report:
        (out / "VALIDATION.md").write_text("\n".join(rows) + "\n")
        print(f"wrote {out / 'VALIDATION.md'}")
    np.set_printoptions()


if __name__ == "__main__":
    main()
