"""Write MuJoCo MJCF bodies from the OpenSim L2M2019 gait model.

The OpenSim file is parsed by :mod:`loco.assets_build.osim` (``xml.etree``); this module
turns it into MJCF with :mod:`xml.etree.ElementTree`, compiles it with MuJoCo to measure
tendon lengths, and writes the final file with muscles, sensors and a ``standing`` keyframe.

Frames. Every OpenSim body keeps its own frame (Y up, X forward, Z to the right), so site,
inertial and joint coordinates are copied verbatim from the ``.osim`` file. A static root
body ``osim_ground`` rotates OpenSim's ground (Y up) into MuJoCo's world (Z up) by +90 deg
about X: OpenSim ``x`` -> world ``x`` (forward), ``y`` -> ``z`` (up), ``z`` -> ``-y``.

Joints. The pelvis gets OpenSim's six coordinates as three slides and three hinges in
OpenSim's order (tilt about z, list about x, rotation about y, body-fixed), so ``qpos``
holds the same generalised coordinates as OpenSim. Locked coordinates (hip rotation,
lumbar extension at -5 deg) become fixed transforms. The knee's coupled rotation and
spline translation (Yamaguchi & Zajac planar knee) is replaced by a single hinge through
the fixed pivot that best reproduces the tibia's motion over the knee range (least squares,
see :func:`fit_knee_pivot`; the residual is reported).
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

from loco.assets_build import terrain as terrain_mod
from loco.assets_build.fit_sites import fit_path
from loco.assets_build.moment_arms import OsimKinematics, axis_angle, body_fixed_xyz
from loco.assets_build.muscles import MjMuscleParams, map_muscle, map_muscle_elastic
from loco.assets_build.osim import Body, Joint, OsimModel

TIMESTEP = 0.005  # 2 physics steps per 10 ms control step
ROOT_QUAT = (np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)  # +90 deg about x: OpenSim Y-up -> Z-up
IMU_SITE_QUAT = (np.sqrt(0.5), -np.sqrt(0.5), 0.0, 0.0)  # site frame = world frame at neutral

# Contact: MuJoCo soft contact on the OpenSim contact spheres. solref (timeconst 0.01 s,
# critical damping) keeps quiet-standing sink well below 1 cm at a 5 ms timestep.
FOOT_FRICTION = 0.8
FOOT_SOLREF = (0.01, 1.0)
FOOT_SOLIMP = (0.95, 0.99, 0.002)

# Paper 002 (Table 2.2) joint ranges for the transfemoral amputee, degrees.
AMPUTEE_RANGES_DEG = {
    "pelvis_tilt": (-90, 90),
    "pelvis_list": (-90, 90),
    "pelvis_rotation": (-90, 90),
    "hip_flexion": (-120, 120),
    "hip_adduction": (-45, 45),
    "knee_angle": (-120, 10),
    "ankle_angle": (-60, 30),
}
AMPUTEE_KEPT_LEFT = ("glut_max_l", "abd_l", "iliopsoas_l", "add_l")
# Prosthesis (left, transfemoral). Shank and foot masses/inertias are the prosthetic
# segments of osim-rl's gait14dof22musc_pros_20180507.osim (pros_tibia_r, pros_foot_r),
# mirrored; the residual thigh keeps the proximal 60 % of the femur segment's mass and a
# 0.9 kg socket + knee-actuator housing sits at the stump end. Peak motor torques are an
# engineering choice (above the ~1.6 Nm/kg biological peak ankle moment in walking).
RESIDUAL_THIGH_FRACTION = 0.6
SOCKET_MASS = 0.9
PROS_PEAK_TORQUE = {"knee": 150.0, "ankle": 150.0}
PROS_TAU = 0.02
PSOAS_WRAP_RADIUS = 0.035

# Path points that OpenSim moves or switches with joint angle. Their fixed MuJoCo sites are
# fitted to the OpenSim moment arm about ``joint`` (see fit_sites.py). (Knee wrapping
# cylinders were tried and rejected: the quadriceps insertion and the gastrocnemius origin lie
# within the ~5 cm / ~2 cm radius such a cylinder would need, and MuJoCo does not wrap a
# segment whose end point is inside the wrapping geom.)
FITS = {
    "rect_fem": {"joint": "knee_angle", "sites": ["rect_fem_{s}-P3"]},
    "vasti": {"joint": "knee_angle", "sites": ["vas_int_{s}-P4"]},
    "hamstrings": {"joint": "knee_angle", "sites": ["semimem_{s}-P2"]},
    "gastroc": {"joint": "knee_angle", "sites": ["med_gas_{s}-P2"]},
    "iliopsoas": {"joint": "hip_flexion", "sites": ["psoas_{s}-P3"]},
}


@dataclass
class Variant:
    """Which body to build."""

    name: str
    planar: bool = False
    amputee: bool = False
    strength: float = 1.0  # global muscle-force factor (paper 002 used 1.5)
    tendon: str = "rigid"  # rigid: `map_muscle`; elastic: `map_muscle_elastic` (fitted to the
    #                        OpenSim muscle's elastic-tendon force-length curves)


@dataclass
class BuildInfo:
    """What the build measured, for the validation report."""

    knee_pivot: dict[str, np.ndarray] = field(default_factory=dict)
    knee_fit_err: dict[str, tuple[float, float]] = field(default_factory=dict)
    muscles: dict[str, MjMuscleParams] = field(default_factory=dict)
    standing_height: float = 0.0
    dropped_points: list[str] = field(default_factory=list)
    frozen_points: list[str] = field(default_factory=list)
    fitted_sites: dict[str, np.ndarray] = field(default_factory=dict)


def _f(x: float) -> str:
    return f"{x:.6g}"


def _v(a) -> str:
    return " ".join(_f(float(x)) for x in a)


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).reshape(-1))
    return q


def fit_knee_pivot(joint: Joint, coord: str, q_range: tuple[float, float]):
    """Fixed hinge pivot (in the femur frame) best reproducing the OpenSim knee motion.

    OpenSim moves the tibia origin along ``T(q)`` (splines) while rotating it by ``q`` about
    z. A hinge about a fixed point ``p`` moves it along ``p + R(q)(T(0) - p)``; ``p`` solves
    the linear least-squares problem over ``q_range``. Returns ``(T0, p, max_err, mean_err)``.
    """

    def T(q: float) -> np.ndarray:
        t = np.zeros(3)
        for ax in joint.axes:
            if ax.kind == "translation":
                t += ax.value({coord: q}) * ax.axis
        return t

    T0 = T(0.0)
    qs = np.linspace(q_range[0], q_range[1], 141)
    A, b = [], []
    for q in qs:
        R = axis_angle(np.array([0.0, 0, 1]), q)
        A.append((np.eye(3) - R)[:2, :2])
        b.append((T(q) - R @ T0)[:2])
    p2, *_ = np.linalg.lstsq(np.vstack(A), np.concatenate(b), rcond=None)
    p = np.array([p2[0], p2[1], 0.0])
    err = [
        np.linalg.norm(p + axis_angle(np.array([0.0, 0, 1]), q) @ (T0 - p) - T(q)) for q in qs
    ]
    return T0, p, float(np.max(err)), float(np.mean(err))


def joint_ranges_deg(osim: OsimModel, variant: Variant) -> dict[str, tuple[float, float]]:
    """Joint limits per coordinate: OpenSim's CoordinateLimitForce ranges (the effective
    limits; the .osim coordinate ranges are unclamped GUI bounds), or paper 002's table."""
    out: dict[str, tuple[float, float]] = {}
    for name in osim.coordinates:
        base = name.rsplit("_", 1)[0] if name.endswith(("_r", "_l")) else name
        if variant.amputee and base in AMPUTEE_RANGES_DEG:
            out[name] = AMPUTEE_RANGES_DEG[base]
        elif name in osim.limits:
            lf = osim.limits[name]
            out[name] = (lf.lower_deg, lf.upper_deg)
    return out


class _Builder:
    def __init__(self, osim: OsimModel, variant: Variant, timestep: float):
        self.osim = osim
        self.variant = variant
        self.timestep = timestep
        self.info = BuildInfo()
        self.ranges = joint_ranges_deg(osim, variant)
        self.children: dict[str, list[Body]] = {}
        for b in osim.bodies.values():
            if b.joint is not None:
                self.children.setdefault(b.joint.parent, []).append(b)
        self.muscle_names = [
            n
            for n in osim.muscles
            if not (variant.amputee and n.endswith("_l") and n not in AMPUTEE_KEPT_LEFT)
        ]
        self.sites_by_body: dict[str, list[tuple[str, np.ndarray]]] = {}
        self._collect_sites()
        self.knee_T0: dict[str, np.ndarray] = {}
        for side in "rl":
            cname = f"knee_angle_{side}"
            lf = osim.limits[cname]
            lo, hi = np.radians((lf.lower_deg, lf.upper_deg))
            T0, p, emax, emean = fit_knee_pivot(osim.bodies[f"tibia_{side}"].joint, cname, (lo, hi))
            self.knee_T0[cname] = T0
            self.info.knee_pivot[cname] = p
            self.info.knee_fit_err[cname] = (emax, emean)

    # ----- muscle path points -----------------------------------------------------------
    def _collect_sites(self) -> None:
        """Fixed sites for every path point that is active at the neutral posture.

        Conditional points active at neutral are kept (always on); those active only in deep
        flexion are dropped. Moving points are frozen at their neutral (q = 0) location.
        """
        q0 = {n: 0.0 for n in self.osim.coordinates}
        for mname in self.muscle_names:
            for pp in self.osim.muscles[mname].points:
                if not pp.active(q0):
                    self.info.dropped_points.append(pp.name)
                    continue
                if pp.kind == "moving":
                    self.info.frozen_points.append(pp.name)
                self.sites_by_body.setdefault(pp.body, []).append((pp.name, pp.position(q0)))

    # ----- XML skeleton -----------------------------------------------------------------
    def header(self, root: ET.Element) -> None:
        ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
        ET.SubElement(
            root, "option", timestep=_f(self.timestep), integrator="implicitfast", cone="pyramidal"
        )
        vis = ET.SubElement(root, "visual")
        ET.SubElement(vis, "global", offwidth="1280", offheight="720")
        d = ET.SubElement(root, "default")
        ET.SubElement(d, "geom", contype="0", conaffinity="0", group="1")
        ET.SubElement(d, "site", size="0.006", group="3", rgba="0.8 0.2 0.2 1")
        ET.SubElement(d, "joint", armature="0.01", limited="true")
        ET.SubElement(d, "tendon", width="0.004", rgba="0.8 0.2 0.2 1")
        dv = ET.SubElement(d, "default", attrib={"class": "bone"})
        # bones collide with the ground only (contype 1 vs the floor's conaffinity 1), so a
        # fall ends on the ground instead of through it; they never touch each other
        ET.SubElement(dv, "geom", type="capsule", size="0.03", rgba="0.9 0.87 0.8 1",
                      contype="1", conaffinity="0", condim="3")
        df = ET.SubElement(d, "default", attrib={"class": "foot"})
        ET.SubElement(
            df,
            "geom",
            type="sphere",
            contype="1",
            conaffinity="0",
            condim="3",
            friction=f"{FOOT_FRICTION} 0.005 0.0001",
            solref=_v(FOOT_SOLREF),
            solimp=_v(FOOT_SOLIMP),
            group="2",
            rgba="0.2 0.4 0.8 1",
        )
        dp = ET.SubElement(d, "default", attrib={"class": "prosthesis"})
        ET.SubElement(dp, "geom", type="capsule", size="0.02", rgba="0.3 0.3 0.35 1")

    def world(self, root: ET.Element) -> ET.Element:
        wb = ET.SubElement(root, "worldbody")
        ET.SubElement(wb, "light", name="sun", pos="0 0 4", dir="0 0 -1", directional="true")
        g = ET.SubElement(wb, "body", name="osim_ground", quat=_v(ROOT_QUAT))
        self.body(g, self.osim.bodies["pelvis"])
        return wb

    def _pelvis_joints(self, el: ET.Element) -> None:
        specs = [
            ("pelvis_tx", "slide", (1, 0, 0)),
            ("pelvis_ty", "slide", (0, 1, 0)),
            ("pelvis_tz", "slide", (0, 0, 1)),
            ("pelvis_tilt", "hinge", (0, 0, 1)),
            ("pelvis_list", "hinge", (1, 0, 0)),
            ("pelvis_rotation", "hinge", (0, 1, 0)),
        ]
        keep = {"pelvis_tx", "pelvis_ty", "pelvis_tilt"} if self.variant.planar else None
        for name, typ, axis in specs:
            if keep is not None and name not in keep:
                continue
            attrs = {"name": name, "type": typ, "axis": _v(axis), "armature": "0"}
            if name in self.ranges:
                attrs["range"] = _v(np.radians(self.ranges[name]))
            else:
                attrs["limited"] = "false"
            ET.SubElement(el, "joint", attrs)

    def _hinge(self, el: ET.Element, name: str, axis, pos=None) -> None:
        attrs = {"name": name, "type": "hinge", "axis": _v(axis)}
        if pos is not None:
            attrs["pos"] = _v(pos)
        rng = self.ranges.get(name)
        if rng is None:
            attrs["limited"] = "false"
        else:
            attrs["range"] = _v(np.radians(rng))
        ET.SubElement(el, "joint", attrs)

    def _inertial(self, el: ET.Element, mass: float, com, I6) -> None:
        ET.SubElement(el, "inertial", pos=_v(com), mass=_f(mass), fullinertia=_v(I6))

    def body(self, parent_el: ET.Element, b: Body) -> None:
        j = b.joint
        if np.any(j.loc_in_child) or np.any(j.ori_in_child):
            raise NotImplementedError(f"{j.name}: joint frame offset in child not supported")
        pos = j.loc_in_parent.copy()
        R = body_fixed_xyz(j.ori_in_parent)
        side = b.name[-1] if b.name.endswith(("_r", "_l")) else ""
        amputated = self.variant.amputee and side == "l" and b.name.startswith(
            ("tibia", "talus", "calcn", "toes")
        )
        if amputated:
            if b.name.startswith("tibia"):
                self._prosthesis(parent_el, b)
            return
        coords = [c for c in j.coordinates if not c.locked]
        locked = [c for c in j.coordinates if c.locked]
        if j.kind == "PinJoint" and locked:  # e.g. lumbar extension: bake in the rotation
            R = R @ axis_angle(np.array([0.0, 0, 1]), locked[0].default)
        knee = b.name.startswith("tibia")
        if knee:
            cname = coords[0].name
            T0 = self.knee_T0[cname]
            pos = pos + T0
        attrs = {"name": b.name, "pos": _v(pos)}
        if not np.allclose(R, np.eye(3)):
            attrs["quat"] = _v(_quat_from_matrix(R))
        el = ET.SubElement(parent_el, "body", attrs)
        # joints
        if j.name == "ground_pelvis":
            self._pelvis_joints(el)
        elif j.kind == "CustomJoint" and not knee:
            for ax in j.axes:
                if ax.kind != "rotation" or ax.coordinate is None:
                    continue
                c = self.osim.coordinates[ax.coordinate]
                if c.locked:
                    continue
                if self.variant.planar and c.name.startswith("hip_adduction"):
                    continue
                self._hinge(el, c.name, ax.axis)
        elif knee:
            pivot = self.info.knee_pivot[coords[0].name]
            self._hinge(el, coords[0].name, (0, 0, 1), pos=pivot - T0)
        elif j.kind == "PinJoint" and coords:
            self._hinge(el, coords[0].name, (0, 0, 1))
        # mass
        mass, com, I6 = b.mass, b.com, b.inertia
        if self.variant.amputee and b.name == "femur_l":
            f = RESIDUAL_THIGH_FRACTION
            mass, com = mass * f, com * f
            I6 = I6 * np.array([f**3, f, f**3, 0, 0, 0])
        if mass > 0:
            self._inertial(el, mass, com, I6)
        self._visual(el, b)
        for sname, loc in self.sites_by_body.get(b.name, []):
            ET.SubElement(el, "site", name=sname, pos=_v(loc))
        for cs in self.osim.contacts:
            if cs.body == b.name:
                ET.SubElement(
                    el, "geom", name=cs.name, pos=_v(cs.location), size=_f(cs.radius),
                    attrib={"class": "foot"},
                )
        if b.name == "pelvis":
            self.add_psoas_wrap(el)
            ET.SubElement(el, "site", name="imu", pos=_v(b.com), quat=_v(IMU_SITE_QUAT),
                          size="0.02", group="4", rgba="0.1 0.8 0.1 1")
        if self.variant.amputee and b.name == "femur_l":
            s = ET.SubElement(el, "body", name="pros_socket_l", pos="0 -0.26 0")
            self._inertial(s, SOCKET_MASS, (0, 0, 0), (0.0012, 0.0016, 0.0012, 0, 0, 0))
            ET.SubElement(s, "geom", type="cylinder", size="0.06 0.05", quat="0.7071 0.7071 0 0",
                          rgba="0.3 0.3 0.35 1")
        for c in self.children.get(b.name, []):
            if c.mass == 0 and not self.children.get(c.name):
                continue  # OpenSim's massless head marker body
            self.body(el, c)

    def _visual(self, el: ET.Element, b: Body) -> None:
        for c in self.children.get(b.name, []):
            end = c.joint.loc_in_parent
            if b.name.startswith("femur"):
                end = end + np.array([-0.0045, -0.3958, 0.0])
            if np.linalg.norm(end) > 0.05 and not b.name.startswith(("calcn", "talus")):
                ET.SubElement(el, "geom", fromto=_v(np.r_[np.zeros(3), end]),
                              attrib={"class": "bone"})
        if b.name == "pelvis":
            ET.SubElement(el, "geom", type="ellipsoid", size="0.07 0.07 0.13",
                          pos="-0.07 -0.02 0", attrib={"class": "bone"})
        if b.name == "torso":
            ET.SubElement(el, "geom", type="ellipsoid", size="0.1 0.25 0.17",
                          pos="-0.03 0.3 0", attrib={"class": "bone"})
            ET.SubElement(el, "geom", type="sphere", size="0.1", pos="0 0.62 0",
                          attrib={"class": "bone"})
            ET.SubElement(el, "site", name="head", pos="0 0.55 0", group="4")
        if b.name.startswith("calcn"):
            z = 0.0 if b.name.endswith("_r") else 0.0
            ET.SubElement(el, "geom", type="box", size="0.1 0.02 0.04", pos=f"0.09 0.0 {z}",
                          rgba="0.9 0.87 0.8 1")

    def _prosthesis(self, femur_el: ET.Element, tibia: Body) -> None:
        """Left prosthetic shank + foot replacing the biological tibia/talus/calcn/toes."""
        j = tibia.joint
        cname = "knee_angle_l"
        T0, p = self.knee_T0[cname], self.info.knee_pivot[cname]
        sh = ET.SubElement(femur_el, "body", name="pros_tibia_l", pos=_v(j.loc_in_parent + T0))
        self._hinge(sh, cname, (0, 0, 1), pos=p - T0)
        self._inertial(sh, 1.85375, (0, -0.1867, 0), (0.0252, 0.00255, 0.02555, 0, 0, 0))
        ET.SubElement(sh, "geom", fromto="0 0 0 0 -0.43 0", attrib={"class": "prosthesis"})
        talus = self.osim.bodies["talus_l"].joint
        ft = ET.SubElement(sh, "body", name="pros_foot_l", pos=_v(talus.loc_in_parent))
        self._hinge(ft, "ankle_angle_l", (0, 0, 1))
        self._inertial(ft, 0.426, (0.05123, -0.01195, 0), (0.00048, 0.00133, 0.0014, 0, 0, 0))
        calcn = self.osim.bodies["calcn_l"].joint.loc_in_parent
        toes = calcn + self.osim.bodies["toes_l"].joint.loc_in_parent
        ET.SubElement(ft, "geom", type="box", size="0.1 0.015 0.04",
                      pos=_v(calcn + np.array([0.12, 0.0, 0])), attrib={"class": "prosthesis"})
        for cs in self.osim.contacts:
            if cs.body in ("calcn_l", "toes_l"):
                off = calcn if cs.body == "calcn_l" else toes
                name = cs.name.replace("l_", "pros_", 1)
                ET.SubElement(ft, "geom", name=name, pos=_v(off + cs.location),
                              size=_f(cs.radius), attrib={"class": "foot"})

    def add_psoas_wrap(self, pelvis_el: ET.Element) -> None:
        """Cylinder about each hip's flexion axis standing in for the pelvic brim / femoral
        head that the psoas wraps over (OpenSim drops its via point beyond 45 deg flexion;
        a fixed via point would turn the muscle into an extensor beyond ~80 deg)."""
        for side in "rl":
            if f"iliopsoas_{side}" not in self.muscle_names:
                continue
            hip = self.osim.bodies[f"femur_{side}"].joint.loc_in_parent
            ET.SubElement(pelvis_el, "geom", name=f"psoas_wrap_{side}", type="cylinder",
                          size=f"{PSOAS_WRAP_RADIUS:g} 0.03", pos=_v(hip), group="4",
                          rgba="0.5 0.5 0.9 0.3")
            ET.SubElement(pelvis_el, "site", name=f"psoas_wrap_{side}_side",
                          pos=_v(hip + np.array([0.1, 0.0, 0.0])))

    def tendons(self, root: ET.Element) -> None:
        t = ET.SubElement(root, "tendon")
        q0 = {n: 0.0 for n in self.osim.coordinates}
        for mname in self.muscle_names:
            sp = ET.SubElement(t, "spatial", name=mname)
            prev = None
            for pp in self.osim.muscles[mname].points:
                if not pp.active(q0):
                    continue
                if mname.startswith("iliopsoas") and prev == "pelvis" and pp.body != "pelvis":
                    side = mname[-1]
                    ET.SubElement(sp, "geom", geom=f"psoas_wrap_{side}",
                                  sidesite=f"psoas_wrap_{side}_side")
                ET.SubElement(sp, "site", site=pp.name)
                prev = pp.body

    def actuators(self, root: ET.Element) -> None:
        a = ET.SubElement(root, "actuator")
        for mname in self.muscle_names:
            mp = self.info.muscles[mname]
            ET.SubElement(
                a,
                "muscle",
                name=mname,
                tendon=mname,
                ctrlrange="0 1",
                force=_f(mp.force),
                lengthrange=_v(mp.lengthrange),
                range=_v(mp.range),
                lmin=_f(mp.lmin),
                lmax=_f(mp.lmax),
                vmax=_f(mp.vmax),
                fpmax=_f(mp.fpmax),
                fvmax=_f(mp.fvmax),
                timeconst=_v(mp.timeconst),
            )
        if self.variant.amputee:
            for joint, key in (("knee_angle_l", "knee"), ("ankle_angle_l", "ankle")):
                ET.SubElement(
                    a,
                    "general",
                    name=f"pros_{key}_motor_l",
                    joint=joint,
                    dyntype="filter",
                    dynprm=_f(PROS_TAU),
                    gaintype="fixed",
                    gainprm=_f(PROS_PEAK_TORQUE[key]),
                    biastype="none",
                    ctrlrange="-1 1",
                )

    def sensors(self, root: ET.Element) -> None:
        s = ET.SubElement(root, "sensor")
        ET.SubElement(s, "accelerometer", name="imu_acc", site="imu")
        ET.SubElement(s, "gyro", name="imu_gyro", site="imu")
        ET.SubElement(s, "framequat", name="imu_quat", objtype="site", objname="imu")
        ET.SubElement(s, "velocimeter", name="imu_vel", site="imu")
        feet = {"r": "calcn_r", "l": "pros_foot_l" if self.variant.amputee else "calcn_l"}
        for side, body in feet.items():
            ET.SubElement(s, "contact", name=f"grf_{side}", geom1=terrain_mod.FLOOR_NAME,
                          subtree2=body, data="force", reduce="netforce")


def _compile(root: ET.Element, assets: dict[str, bytes]) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"), assets)


def _tendon_lengths_on_grid(model: mujoco.MjModel, ranges: dict[str, tuple[float, float]],
                            n: int = 7) -> dict[str, tuple[float, float]]:
    """Min/max length of every tendon over the joint-range box of the joints it crosses."""
    data = mujoco.MjData(model)
    out: dict[str, tuple[float, float]] = {}
    for t in range(model.ntendon):
        tname = model.tendon(t).name
        crossed = joints_crossed(model, t)
        axes = [np.linspace(*np.radians(ranges[jn]), n) for jn in crossed]
        lens = []
        for vals in itertools.product(*axes):
            data.qpos[:] = model.qpos0
            for jn, v in zip(crossed, vals):
                data.qpos[model.joint(jn).qposadr[0]] = v
            mujoco.mj_kinematics(model, data)
            mujoco.mj_tendon(model, data)
            lens.append(data.ten_length[t])
        out[tname] = (float(min(lens)), float(max(lens)))
    return out


def joints_crossed(model: mujoco.MjModel, tendon: int) -> list[str]:
    """Hinge joints (not the pelvis) whose motion changes the tendon's length."""
    data = mujoco.MjData(model)
    out = []
    for j in range(model.njnt):
        name = model.joint(j).name
        if name.startswith("pelvis") or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        vals = []
        for v in (-0.3, 0.3):
            data.qpos[:] = model.qpos0
            data.qpos[model.jnt_qposadr[j]] = v
            mujoco.mj_kinematics(model, data)
            mujoco.mj_tendon(model, data)
            vals.append(data.ten_length[tendon])
        if abs(vals[1] - vals[0]) > 1e-7:
            out.append(name)
    return out


def standing_height(model: mujoco.MjModel) -> float:
    """Pelvis height (``pelvis_ty``) at which the lowest foot sphere just touches z = 0."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    lowest = min(
        data.geom_xpos[g][2] - model.geom_size[g][0]
        for g in range(model.ngeom)
        if model.geom_group[g] == 2  # the foot contact spheres
    )
    return float(-lowest)


def _fit_sites(b: _Builder, model: mujoco.MjModel, root: ET.Element) -> None:
    """Fit right-side approximated sites to OpenSim, mirror to the left (z -> -z)."""
    kin = OsimKinematics(b.osim)
    q0 = kin.default_q()
    site_el = {el.get("name"): el for el in root.iter("site") if el.get("name")}
    for stem, fit in FITS.items():
        mname = f"{stem}_r"
        if mname not in b.muscle_names:
            continue
        joint = f"{fit['joint']}_r"
        lf = b.osim.limits[joint]  # OpenSim's ranges, so the biological leg is the same in
        grid = np.radians(np.arange(lf.lower_deg, lf.upper_deg + 1e-9, 10.0))  # every body
        mus = b.osim.muscles[mname]
        ref = np.array([kin.moment_arm(mus, joint, {**q0, joint: q}) for q in grid])
        sites = [x.format(s="r") for x in fit["sites"]]
        fitted = fit_path(model, mname, sites, joint, grid, ref, kin.length(mus, q0))
        for side in ("r", "l"):
            if f"{stem}_{side}" not in b.muscle_names:
                continue
            for x in fit["sites"]:
                pos = fitted[x.format(s="r")].copy()
                if side == "l":
                    pos[2] = -pos[2]
                site_el[x.format(s=side)].set("pos", _v(pos))
                b.info.fitted_sites[x.format(s=side)] = pos


def build_mjcf(osim: OsimModel, variant: Variant, terrain: str = "flat",
               timestep: float = TIMESTEP) -> tuple[str, BuildInfo, mujoco.MjModel]:
    """Build one body on one terrain. Returns (MJCF text, build info, compiled model)."""
    if round(0.01 / timestep) * timestep - 0.01 > 1e-12:
        raise ValueError(f"timestep {timestep} does not divide the 10 ms control step")
    b = _Builder(osim, variant, timestep)
    root = ET.Element("mujoco", model=variant.name)
    root.append(ET.Comment(
        f" Generated by `python -m loco.assets_build` from {osim.path.name} (osim-rl 3.0.11, "
        "Apache-2.0); do not edit by hand. See assets/models/README.md. "
    ))
    b.header(root)
    asset = ET.SubElement(root, "asset")
    wb = b.world(root)
    terrain_mod.add_terrain(asset, wb, terrain)
    b.tendons(root)
    # pass 1: skeleton + tendons: fit the approximated sites, then measure tendon lengths
    assets = terrain_mod.model_assets(terrain)
    m1 = _compile(root, assets)
    _fit_sites(b, m1, root)
    m1 = _compile(root, assets)
    lr = _tendon_lengths_on_grid(m1, b.ranges)
    if variant.tendon not in ("rigid", "elastic"):
        raise ValueError(f"Variant.tendon={variant.tendon!r}: rigid or elastic")
    mapping = map_muscle_elastic if variant.tendon == "elastic" else map_muscle
    for mname in b.muscle_names:
        b.info.muscles[mname] = mapping(osim.muscles[mname], lr[mname], variant.strength)
    b.actuators(root)
    b.sensors(root)
    h = standing_height(m1)
    b.info.standing_height = h
    qpos = m1.qpos0.copy()
    qpos[m1.joint("pelvis_ty").qposadr[0]] = h
    kf = ET.SubElement(root, "keyframe")
    ET.SubElement(kf, "key", name="standing", qpos=_v(qpos))
    ET.indent(root, space="  ")
    xml = ET.tostring(root, encoding="unicode") + "\n"
    model = mujoco.MjModel.from_xml_string(xml, assets)
    return xml, b.info, model
