"""Checks that the L2M tasks can read a body's ground reaction forces, run before training.

Static: each ``grf_sensors`` entry is a 3-D ``<contact data="force" reduce="netforce">``
sensor whose ``geom1`` is the body's ``floor_geom`` (what `loco.envs.l2m_state` reads as the
world-frame force on that foot). Dynamic: the body is held at its keyframe with zero
excitation for `SETTLE_S` (`settle`); if its feet touch a geom other than the floor (an
unnamed ground, a pedestal), or touch the floor while the sensors read nothing, the GRF
observations and the footstep reward would be silently zero - a BYO body's first mistake
(docs/bring_your_own_body.md). Each problem is one line naming the YAML key and the fix.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from loco.envs.body import BodySpec

SETTLE_S = 0.1
NETFORCE = 3  # mjtConReduce netforce (MuJoCo sensor_intprm[1] of a contact sensor)
FORCE_FIRST = 2  # the dataspec bit of "force", alone among the first fields


def grf_example(side: str, floor: str) -> str:
    foot = "calcn_r" if side == "r" else "calcn_l"
    return (f'<contact name="grf_{side}" geom1="{floor}" subtree2="{foot}" data="force" '
            'reduce="netforce"/>')


def grf_sensor_problems(body: BodySpec) -> list[str]:
    """Lines for each GRF sensor that is not a floor-vs-foot net contact force."""
    m, floor = body.model, getattr(body, "floor_geom", "floor")
    fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, floor)
    out = []
    if fid < 0:
        return [f"floor_geom: the MJCF has no geom named {floor!r}; name the geom the feet "
                'stand on (e.g. <geom name="floor" type="plane" size="50 50 0.1"/>) and set '
                "floor_geom: floor"]
    for side in ("r", "l"):
        name = body.grf_sensors.get(side)
        if name is None:
            out.append(f"grf_sensors.{side}: missing; the L2M state needs a contact force "
                       f"sensor per foot, e.g. grf_sensors: {{{side}: grf_{side}}} and "
                       f"{grf_example(side, floor)}")
            continue
        s = m.sensor(name).id
        ok = (m.sensor_type[s] == mujoco.mjtSensor.mjSENS_CONTACT and m.sensor_dim[s] >= 3
              and (m.sensor_intprm[s, 0] & 3) == FORCE_FIRST and m.sensor_intprm[s, 1] == NETFORCE)
        if not ok:
            out.append(f"grf_sensors.{side}: sensor {name!r} is not a 3-D net contact force; "
                       f"make it {grf_example(side, floor)}")
        elif not (m.sensor_objtype[s] == mujoco.mjtObj.mjOBJ_GEOM and m.sensor_objid[s] == fid):
            out.append(f"grf_sensors.{side}: sensor {name!r} does not measure contacts with "
                       f"the floor geom {floor!r} (floor_geom); set geom1=\"{floor}\"")
    return out


@dataclass
class Settled:
    """What the feet did over `SETTLE_S` from the keyframe at zero excitation, as mean
    forces over the steps in body weights."""

    touched: dict[int, float]  # world geom id -> mean normal force the feet put on it
    grf: float  # mean of the GRF sensors' summed |vertical| reading


def settle(body: BodySpec, grf_adr: dict[str, int], weight: float,
           seconds: float = SETTLE_S) -> Settled:
    """Step one world from the keyframe (or qpos0) with zero controls; ``grf_adr``: the
    sensordata address of each side's GRF sensor, ``weight``: the body weight (N)."""
    m = body.model
    d = mujoco.MjData(m)
    if body.keyframe is not None:
        mujoco.mj_resetDataKeyframe(m, d, m.key(body.keyframe).id)
    feet = set(np.concatenate([np.asarray(g, int) for g in body.foot_geoms.values()]).tolist())
    touched: dict[int, float] = {}
    grf, f6 = 0.0, np.zeros(6)
    steps = max(1, int(round(seconds / m.opt.timestep)))
    for _ in range(steps):
        mujoco.mj_step(m, d)
        for i, (g1, g2) in enumerate(np.asarray(d.contact.geom[:d.ncon], int).tolist()):
            other = g2 if g1 in feet else g1 if g2 in feet else -1
            if other < 0 or other in feet or m.geom_bodyid[other] != 0:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            touched[other] = touched.get(other, 0.0) + abs(f6[0]) / weight / steps
        grf += sum(abs(float(d.sensordata[a + 2])) for a in grf_adr.values()) / weight / steps
    return Settled(touched, grf)


def _geom_label(m: mujoco.MjModel, g: int) -> str:
    name = m.geom(g).name
    kind = mujoco.mjtGeom(int(m.geom_type[g])).name.removeprefix("mjGEOM_").lower()
    body = m.body(int(m.geom_bodyid[g])).name or "world"
    return f"{name!r}" if name else f"#{g} (an unnamed {kind} of body {body!r})"


def standing_problems(body: BodySpec, grf_adr: dict[str, int], weight: float) -> list[str]:
    """Lines for feet that stand on something else than the floor, or GRF that read 0."""
    m, floor = body.model, getattr(body, "floor_geom", "floor")
    fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, floor)
    s = settle(body, grf_adr, weight)
    on_floor = s.touched.get(fid, 0.0)
    others = [g for g, f in s.touched.items() if g != fid and f > max(on_floor, 0.05)]
    if others:
        return [f"floor_geom: at the keyframe the feet stand on geom "
                f"{', '.join(_geom_label(m, g) for g in others)}, not on the floor geom "
                f"{floor!r} the grf_sensors measure; give the ground one named geom (e.g. "
                f"<geom name=\"floor\" type=\"plane\" size=\"50 50 0.1\"/>) and set floor_geom"]
    if on_floor > 0.05 and s.grf < 0.05 * on_floor:
        return [f"grf_sensors: the feet put {on_floor:.2f} body weights on {floor!r} but the "
                f"sensors read {s.grf:.2f}; make them {grf_example('r', floor)} (and _l)"]
    return []
