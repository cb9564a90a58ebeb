"""MyoSuite's MyoLeg as a loco body: ``python -m loco.assets_build myoleg [--out DIR]``.

Reads the MyoLeg model (80 muscles, free-floating pelvis, passive torso; derived from
Rajagopal et al. 2016, IEEE TBME 63(10)) from the installed ``myo-sim`` package (PyPI
``myo-sim``, Apache-2.0, MyoSuite's model library) through the package's own loader,
``myo_sim.load_spec("myolegs")``, edits that MjSpec and writes into DIR (default
``runs/bodies/myoleg``):

- ``myoleg.xml``, a loco scene: MyoSuite's world geoms (a 1.05 m pedestal the feet stand
  on, a floor 0.4 m below it, scenery) replaced by one plane named ``floor`` at z = 0;
  per foot a net contact force sensor ``grf_r`` / ``grf_l`` (floor against the calcaneus
  subtree, the shipped bodies' sensor); an ``imu`` site at the pelvis' centre of mass
  whose axes are forward, left, up when standing, with ``imu_acc``, ``imu_gyro`` and
  ``imu_quat``; a ``head`` site (the Walk task's ``env.parts.head``); and MyoSuite's
  ``standing`` keyframe turned to face world +x and lowered until the feet touch the floor.
  Mesh and texture files are read from the installed package (the scene's meshdir points
  there): nothing of MyoSuite is copied into this repository.
- ``myoleg.yaml``, its body YAML (`loco.envs.body`): the free root ``root`` (MyoLeg's
  pelvis frame faces its local -y), ``signs: {knee: -1}`` (MyoLeg's knee angle is positive
  in flexion), the 80 muscles in the 11 L2M groups per leg (`MUSCLE_GROUPS`),
  ``effort_muscles: 22`` and the provenance (package, version, licence).

Needs ``pip install --no-deps myo-sim==0.2.4``: the package pins ``mujoco<4`` and a plain
install would replace this repository's MuJoCo (docs/bring_your_own_body.md).
"""

from __future__ import annotations

import argparse
import warnings
from importlib import metadata
from pathlib import Path

import mujoco
import numpy as np
import yaml

from loco.envs.free_root import neutral_orientation

REPO = Path(__file__).resolve().parents[2]
MODEL = "myolegs"
FORWARD, UP = "-y", "z"  # MyoLeg's root body: the pelvis faces its local -y, z up
SIDES = ("r", "l")

# L2M2019 group <- MyoLeg muscles (names without the _r/_l suffix), by the action that
# dominates each muscle's moment arms in the Rajagopal model (Rajagopal et al. 2016,
# Table I; Delp et al. 1990 for the hip), each muscle in exactly one group.
MUSCLE_GROUPS: dict[str, tuple[tuple[str, ...], str]] = {
    "HAB": (("glmed1", "glmed2", "glmed3", "glmin1", "glmin2", "glmin3", "tfl", "piri"),
            "gluteus medius/minimus, tensor fasciae latae and piriformis abduct the hip"),
    "HAD": (("addbrev", "addlong", "addmagDist", "addmagIsch", "addmagMid", "addmagProx",
             "grac"),
            "the adductors brevis/longus/magnus and gracilis adduct the hip"),
    "HFL": (("iliacus", "psoas", "sart"),
            "iliopsoas (L2M's HFL) and sartorius flex the hip"),
    "GLU": (("glmax1", "glmax2", "glmax3"),
            "the three gluteus maximus bundles: L2M's glut_max, hip extension"),
    "HAM": (("semimem", "semiten", "bflh"),
            "semimembranosus, semitendinosus and biceps femoris long head: biarticular hip "
            "extensors and knee flexors (L2M's hamstrings)"),
    "RF": (("recfem",), "rectus femoris: the biarticular hip flexor and knee extensor"),
    "VAS": (("vasint", "vaslat", "vasmed"), "the three vasti: monoarticular knee extensors"),
    "BFSH": (("bfsh",), "biceps femoris short head: the monoarticular knee flexor"),
    "GAS": (("gaslat", "gasmed"), "both gastrocnemius heads: biarticular plantarflexors"),
    "SOL": (("soleus", "tibpost", "perlong", "perbrev", "fdl", "fhl"),
            "soleus and the other monoarticular muscles behind the ankle axis (tibialis "
            "posterior, peronei, long toe flexors) plantarflex the ankle"),
    "TA": (("tibant", "edl", "ehl"),
           "tibialis anterior and the long toe extensors dorsiflex the ankle"),
}
# the articulated joints loco perturbs and logs; MyoLeg's other knee and patella joints
# follow knee_angle through equality constraints and are left to them
JOINTS = ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle", "ankle_angle",
          "subtalar_angle", "mtp_angle")
FOOT_BODIES = ("calcn", "toes")


def load_myoleg_spec() -> mujoco.MjSpec:
    """MyoLeg with its ``standing`` keyframe, from the installed myo-sim package."""
    try:
        import myo_sim
    except ImportError as e:
        raise SystemExit("the MyoLeg converter needs the myo-sim package: pip install --no-deps "
                         "myo-sim==0.2.4 (it pins mujoco<4; --no-deps keeps loco's MuJoCo)"
                         ) from e
    with warnings.catch_warnings():  # "attaching a spec with an empty prefix": its own build
        warnings.simplefilter("ignore")
        return myo_sim.load_spec(MODEL, build_kwargs={"postures": ["standing"]})


def provenance() -> dict[str, str]:
    version = metadata.version("myo-sim")
    return {"package": "myo-sim", "version": version,
            "licence": metadata.metadata("myo-sim").get("License") or "Apache 2.0",
            "model": f"myo_sim.load_spec({MODEL!r}) with its 'standing' posture",
            "source": "MyoSuite MyoLeg, derived from Rajagopal et al. 2016 (IEEE TBME 63(10))",
            "converter": "python -m loco.assets_build myoleg (loco/assets_build/myoleg.py)"}


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(-1))
    return q


def _compile(spec: mujoco.MjSpec) -> mujoco.MjModel:
    with warnings.catch_warnings():  # the same warning, from the spec's attached parts
        warnings.simplefilter("ignore")
        return spec.compile()


def edit_scene(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Floor, sensors, IMU and head sites (see module docs), in place; the model compiled
    with the new floor, before the sites and sensors (which move nothing)."""
    for g in list(spec.worldbody.geoms):
        if g.name != "floor":
            spec.delete(g)
    floor = spec.geom("floor")
    floor.pos = [0.0, 0.0, 0.0]
    floor.size = [50.0, 50.0, 0.1]
    m = _compile(spec)  # at qpos0 the root is at the identity: the pelvis' rest frame
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    pelvis = m.body("pelvis").id
    root = m.body(m.jnt_bodyid[m.joint("root").id]).id
    # the site's world frame at the neutral pose (root = R0) is the identity
    R = (d.xmat[pelvis].reshape(3, 3).T @ d.xmat[root].reshape(3, 3)
         @ neutral_orientation(FORWARD, UP).T)
    spec.body("pelvis").add_site(name="imu", pos=m.body_ipos[pelvis].tolist(),
                                 quat=_quat(R).tolist(), size=[0.02, 0.02, 0.02], group=4)
    spec.body("head").add_site(name="head", pos=m.body_ipos[m.body("head").id].tolist(),
                               size=[0.02, 0.02, 0.02], group=4)
    Sen, Obj = mujoco.mjtSensor, mujoco.mjtObj
    spec.add_sensor(name="imu_acc", type=Sen.mjSENS_ACCELEROMETER, objtype=Obj.mjOBJ_SITE,
                    objname="imu")
    spec.add_sensor(name="imu_gyro", type=Sen.mjSENS_GYRO, objtype=Obj.mjOBJ_SITE, objname="imu")
    spec.add_sensor(name="imu_quat", type=Sen.mjSENS_FRAMEQUAT, objtype=Obj.mjOBJ_SITE,
                    objname="imu")
    for side in SIDES:  # <contact geom1="floor" subtree2="calcn_x" data="force" reduce="netforce">
        spec.add_sensor(name=f"grf_{side}", type=Sen.mjSENS_CONTACT, objtype=Obj.mjOBJ_GEOM,
                        objname="floor", reftype=Obj.mjOBJ_XBODY, refname=f"calcn_{side}",
                        intprm=[2, 3, 1])
    return m


def foot_geoms(m: mujoco.MjModel) -> dict[str, list[str]]:
    """Per side, the colliding geoms of the calcaneus and toes."""
    return {side: [m.geom(g).name for g in range(m.ngeom)
                   if m.body(m.geom_bodyid[g]).name in {f"{b}_{side}" for b in FOOT_BODIES}
                   and (m.geom_contype[g] or m.geom_conaffinity[g])]
            for side in SIDES}


def place_keyframe(spec: mujoco.MjSpec, m: mujoco.MjModel) -> float:
    """Turn the standing keyframe to face +x and lower it onto the floor (``m``: the model
    with that floor); its pelvis height."""
    key = spec.key("standing")
    qpos = np.array(key.qpos, float)
    adr = m.jnt_qposadr[m.joint("root").id]
    qpos[adr + 3:adr + 7] = _quat(neutral_orientation(FORWARD, UP))
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    floor, fromto = m.geom("floor").id, np.zeros(6)
    gap = min(mujoco.mj_geomDistance(m, d, floor, m.geom(g).id, 1.0, fromto)
              for gs in foot_geoms(m).values() for g in gs)
    qpos[adr + 2] -= gap
    key.qpos = qpos.tolist()
    return float(qpos[adr + 2])


def body_yaml(m: mujoco.MjModel, scene: Path, name: str) -> dict:
    """The body YAML of the written scene (`loco.envs.body`)."""
    muscles = [m.actuator(a).name for a in range(m.nu)]
    groups = {side: {g: [f"{n}_{side}" for n in names]
                     for g, (names, _) in MUSCLE_GROUPS.items()} for side in SIDES}
    return {
        "name": name,
        "provenance": provenance(),
        "mjcf": {"flat": scene.name},  # next to the YAML (`loco.envs.tasks.load_task_body`)
        "root_joints": ["root"],
        "root": {"free": "root", "forward": FORWARD, "up": UP},
        "joints": [f"{j}_{side}" for side in SIDES for j in JOINTS],
        "muscles": muscles,
        "motors": [],
        "feet": foot_geoms(m),
        "floor_geom": "floor",
        "grf_sensors": {"r": "grf_r", "l": "grf_l"},
        "imu": {"site": "imu", "accelerometer": "imu_acc", "gyro": "imu_gyro",
                "framequat": "imu_quat"},
        "keyframe": "standing",
        "leg_joints": {side: [f"hip_adduction_{side}", f"hip_flexion_{side}",
                              f"knee_angle_{side}", f"ankle_angle_{side}"] for side in SIDES},
        "signs": {"knee": -1},
        "muscle_groups": groups,
        "effort_muscles": 22,
    }


def convert(out: Path, name: str = "myoleg") -> tuple[Path, Path]:
    """Write ``<name>.xml`` and ``<name>.yaml`` into ``out``; their paths."""
    spec = load_myoleg_spec()
    m = edit_scene(spec)
    height = place_keyframe(spec, m)
    out.mkdir(parents=True, exist_ok=True)
    scene, spec_path = out / f"{name}.xml", out / f"{name}.yaml"
    p = provenance()
    header = (f"<!-- {name}: MyoSuite MyoLeg from {p['package']} {p['version']} "
              f"({p['licence']}), converted by `python -m loco.assets_build myoleg`; "
              "meshes are read from the installed package. -->\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene.write_text(header + spec.to_xml())
    doc = (f"# Body spec for {name} (generated by `python -m loco.assets_build myoleg`; "
           "keys: loco/envs/body.py).\n# Standing pelvis height "
           f"{height:.4f} m; muscle groups by anatomy (loco/assets_build/myoleg.py):\n"
           + "".join(f"#   {g}: {why}\n" for g, (_, why) in MUSCLE_GROUPS.items()))
    spec_path.write_text(doc + yaml.safe_dump(body_yaml(m, scene, name), sort_keys=False))
    return scene, spec_path


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m loco.assets_build myoleg",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "runs/bodies/myoleg",
                    help="folder for the scene and its body YAML (default runs/bodies/myoleg)")
    ap.add_argument("--name", default="myoleg")
    args = ap.parse_args(argv)
    scene, spec = convert(args.out, args.name)
    print(f"wrote {scene}\nwrote {spec}\nnext: python -m loco.assets_build check {spec}")


if __name__ == "__main__":
    main()
