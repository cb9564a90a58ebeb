"""The generated musculoskeletal bodies in assets/models/ (issue 3).

Checks compile, mass, segment lengths, moment-arm signs and magnitudes (against the
OpenSim path geometry, committed in assets/models/reference/osim_moment_arms.json and
recomputed from the .osim when ../shared/reference/osim is present), muscle operating
lengths, passive and excited stability, contact sink depth, the amputee's actuators and
the bring-your-own-body loader.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from loco.assets_build import terrain, validate
from loco.envs.body import BodySpecError, foot_grf, load_body, scale_muscle_strength

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "assets/models"
OSIM_DIR = REPO.parent / "shared/reference/osim"
BODIES = ["gait14dof22musc", "gait14dof22musc_planar", "transfemoral_amputee",
          "gait14dof22musc_et", "gait14dof22musc_planar_et", "transfemoral_amputee_et"]
SCENES = [f"{b}{s}.xml" for b in BODIES for s in ("", "_uneven")]
# From gait14dof22musc_20170320.osim: sum of body masses; joint-centre distances at the
# default pose (hip offset, femur length incl. the knee spline at 0, tibia, lumbar offset).
OSIM_MASS = 75.1646
OSIM_SEGMENTS = {"pelvis-hip": 0.127828, "thigh": 0.395846, "shank": 0.43,
                 "pelvis-lumbar": 0.129548}


@pytest.fixture(scope="module")
def models() -> dict[str, mujoco.MjModel]:
    return {s: mujoco.MjModel.from_xml_path(str(MODELS / s)) for s in SCENES}


@pytest.fixture(scope="module")
def osim():
    from loco.assets_build.osim import load_osim

    path = OSIM_DIR / "gait14dof22musc_20170320.osim"
    if not path.exists():
        pytest.skip(f"{path} not available")
    return load_osim(path)


def _ctrl_mid(model: mujoco.MjModel, data: mujoco.MjData, level: float = 0.5) -> None:
    for a in range(model.nu):
        data.ctrl[a] = level if model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE else 0.0


def test_compile_and_timestep(models):
    for name, m in models.items():
        n = 0.01 / m.opt.timestep
        assert abs(n - round(n)) < 1e-9, f"{name}: 10 ms is {n} physics steps"
        assert m.key("standing") is not None


def test_total_mass(models):
    for b in ("gait14dof22musc", "gait14dof22musc_planar"):
        mass = models[f"{b}.xml"].body_subtreemass[0]
        assert abs(mass - OSIM_MASS) / OSIM_MASS < 0.01, (b, mass)
    amp = models["transfemoral_amputee.xml"].body_subtreemass[0]
    assert 60.0 < amp < OSIM_MASS, amp  # lighter prosthesis replaces shank + foot


def test_segment_lengths(models):
    for b in ("gait14dof22musc", "gait14dof22musc_planar"):
        seg = validate.segment_lengths_mj(models[f"{b}.xml"])
        for key, ref in OSIM_SEGMENTS.items():
            for k, v in seg.items():
                if k.startswith(key):
                    assert abs(v - ref) / ref < 0.01, (b, k, v, ref)


def test_segment_lengths_recomputed_from_osim(models, osim):
    ref = validate.segment_lengths_osim(osim)
    got = validate.segment_lengths_mj(models["gait14dof22musc.xml"])
    for k, v in ref.items():
        assert abs(got[k] - v) / v < 0.01, (k, got[k], v)
    assert abs(osim.total_mass() - OSIM_MASS) < 1e-3


GAIT_RANGE_DEG = {"hip_flexion": (-30, 90), "hip_adduction": (-40, 30),
                  "knee_angle": (-120, 0), "ankle_angle": (-40, 20)}


def test_moment_arm_signs_gait_range(models):
    """Anatomical signs everywhere in the gait range, no OpenSim needed."""
    for b in BODIES:
        m = models[f"{b}.xml"]
        probe = validate.TendonProbe(m)
        for a in range(m.nu):
            if m.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_MUSCLE:
                continue
            t = m.actuator_trnid[a, 0]
            stem, side = validate.stem_side(m.tendon(t).name)
            for jstem, sgn in validate.ANATOMY[stem].items():
                jname = f"{jstem}_{side}"
                if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jname) < 0:
                    continue
                for deg in np.linspace(*GAIT_RANGE_DEG[jstem], 12):
                    r = probe.moment_arm(t, jname, {jname: np.radians(deg)})
                    assert r * sgn > 0, f"{b}: {m.tendon(t).name} {jname} {deg:.0f} deg: {r}"


@pytest.mark.slow  # every body over its joints' range against OpenSim's (~12 s)
def test_moment_arm_signs_full_range_vs_osim(models, osim):
    for b in BODIES:
        bad, _ = validate.sign_violations(models[f"{b}.xml"], osim)
        assert not bad, f"{b}: {bad}"


def test_moment_arm_magnitudes_at_neutral(models):
    ref = json.loads((MODELS / "reference/osim_moment_arms.json").read_text())["neutral"]
    m = models["gait14dof22musc.xml"]
    probe = validate.TendonProbe(m)
    worst = 0.0
    checked = 0
    for muscle, arms in ref.items():
        for joint, r_os in arms.items():
            if abs(r_os) < 0.005:  # secondary actions below 5 mm: reported, not tested
                continue
            r = probe.moment_arm(m.tendon(muscle).id, joint, {})
            err = abs(r - r_os) / abs(r_os)
            worst = max(worst, err)
            checked += 1
            assert err <= 0.30, f"{muscle} {joint}: MuJoCo {r:.4f} vs OpenSim {r_os:.4f}"
    assert checked >= 30 and worst < 0.30


def test_reference_table_matches_osim(osim):
    """The committed OpenSim reference is what the geometry code computes now."""
    from loco.assets_build.__main__ import reference_table

    ref = json.loads((MODELS / "reference/osim_moment_arms.json").read_text())
    now = reference_table(OSIM_DIR)
    for muscle, arms in ref["neutral"].items():
        for joint, r in arms.items():
            assert abs(now["neutral"][muscle][joint] - r) < 1e-9


def test_muscle_lengths_within_lmin_lmax(models):
    for b in BODIES:
        for name, (lo, hi, lmin, lmax) in validate.normalized_length_extremes(
                models[f"{b}.xml"], n=4).items():
            assert lmin < lo and hi < lmax, f"{b}: {name} L in [{lo:.3f}, {hi:.3f}]"


def test_passive_model_falls(models):
    m = models["gait14dof22musc.xml"]
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    h0 = d.qpos[m.joint("pelvis_ty").qposadr[0]]
    for _ in range(int(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert d.qpos[m.joint("pelvis_ty").qposadr[0]] < h0 - 0.3


@pytest.mark.parametrize("scene", ["gait14dof22musc.xml", "gait14dof22musc_planar.xml",
                                   "transfemoral_amputee.xml", "gait14dof22musc_uneven.xml",
                                   "gait14dof22musc_et.xml"])
def test_mid_excitation_5s_stable(models, scene):
    m = models[scene]
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    _ctrl_mid(m, d)
    for _ in range(int(5.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert d.warning.number.sum() == 0, [w for w in d.warning.number]
    assert np.all(np.abs(d.qvel) < 100)


@pytest.mark.parametrize("scene", ["gait14dof22musc.xml", "gait14dof22musc_uneven.xml",
                                   "transfemoral_amputee.xml"])
def test_quiet_standing_sink_below_1cm(scene):
    sink = validate.rigid_standing_sink(str(MODELS / scene))
    assert 0.0 <= sink < 0.01, sink


def test_grf_sensors_carry_body_weight():
    spec = load_body(MODELS / "gait14dof22musc.xml", MODELS / "bodies/gait14dof22musc.yaml")
    m = spec.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    for _ in range(4):  # 20 ms: contacts engaged, posture not yet collapsed
        mujoco.mj_step(m, d)
    weight = m.body_subtreemass[0] * 9.81
    fz = foot_grf(spec, d, "r")[2] + foot_grf(spec, d, "l")[2]
    assert 0.5 * weight < fz < 1.5 * weight, (fz, weight)
    # the contact-summing fallback agrees with the sensor
    spec.grf_sensors = {}
    fz2 = foot_grf(spec, d, "r")[2] + foot_grf(spec, d, "l")[2]
    assert abs(fz2 - fz) < 1e-6 * weight + 1e-6
    acc = d.sensor("imu_acc").data
    assert acc.shape == (3,) and np.isfinite(acc).all()
    assert d.sensor("imu_quat").data.shape == (4,)


def test_amputee_actuators(models):
    m = models["transfemoral_amputee.xml"]
    muscles = [a for a in range(m.nu) if m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE]
    motors = [a for a in range(m.nu) if a not in muscles]
    assert len(muscles) == 15 and len(motors) == 2
    left = sorted(m.actuator(a).name for a in muscles if m.actuator(a).name.endswith("_l"))
    assert left == ["abd_l", "add_l", "glut_max_l", "iliopsoas_l"]
    for a in motors:
        assert m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_FILTER
        assert m.actuator_dynprm[a, 0] == pytest.approx(0.02)
        assert tuple(m.actuator_ctrlrange[a]) == (-1.0, 1.0)
    joints = {m.joint(m.actuator_trnid[a, 0]).name for a in motors}
    assert joints == {"knee_angle_l", "ankle_angle_l"}
    assert m.nv == 14
    # first-order activation: after one tau at u=1 the activation is 1 - 1/e
    d = mujoco.MjData(m)
    d.ctrl[motors[0]] = 1.0
    for _ in range(round(0.02 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    act = d.act[m.actuator_actadr[motors[0]]]
    assert act == pytest.approx(1 - np.exp(-1), abs=0.06)


def test_strength_scaling(models):
    m = mujoco.MjModel.from_xml_path(str(MODELS / "transfemoral_amputee.xml"))
    f0 = m.actuator_gainprm[0, 2]
    scale_muscle_strength(m, 1.5)
    assert m.actuator_gainprm[0, 2] == pytest.approx(1.5 * f0)


def test_uneven_terrain():
    h = terrain.uneven_heights()
    x = terrain.X_START + np.arange(h.shape[1]) * terrain.GRID
    assert h.shape[1] == round(terrain.LENGTH / terrain.GRID) + 1
    assert h.max() == pytest.approx(1.0) and h.min() == 0.0
    assert np.all(h[:, x < terrain.START_FLAT_UNTIL] == 0.0)  # flat start area
    m = mujoco.MjModel.from_xml_path(str(MODELS / "gait14dof22musc_uneven.xml"))
    assert m.hfield_size[0][2] == pytest.approx(0.006)  # 0.6 cm peaks
    assert tuple(m.hfield_size[0][:2]) == (4.0, 3.0)  # 8 m x 6 m
    assert m.geom_friction[m.geom("floor").id][0] == pytest.approx(0.9)


def test_body_yamls_load():
    for b in BODIES:
        spec = load_body(MODELS / f"{b}.xml", MODELS / f"bodies/{b}.yaml")
        assert spec.n_actions == spec.model.nu
        assert len(spec.joint_qpos) == len(spec.joints)


def test_bodyspec_reports_every_missing_name():
    import yaml

    raw = yaml.safe_load((MODELS / "bodies/gait14dof22musc.yaml").read_text())
    raw["joints"] = raw["joints"] + ["elbow_r"]
    raw["muscles"] = raw["muscles"] + ["biceps_r"]
    raw["imu"] = dict(raw["imu"], site="chest_imu")
    with pytest.raises(BodySpecError) as e:
        load_body(MODELS / "gait14dof22musc.xml", raw)
    msg = str(e.value)
    for name in ("elbow_r", "biceps_r", "chest_imu"):
        assert name in msg
    assert "add" in msg  # says what to do
    raw2 = yaml.safe_load((MODELS / "bodies/transfemoral_amputee.yaml").read_text())
    raw2["muscles"] = raw2["muscles"] + raw2["motors"][:1]
    with pytest.raises(BodySpecError, match="move it to 'motors'"):
        load_body(MODELS / "transfemoral_amputee.xml", raw2)
    with pytest.raises(BodySpecError, match="missing top-level keys"):
        load_body(MODELS / "gait14dof22musc.xml", {"name": "x"})


def _passive_ankle_moment(m: mujoco.MjModel) -> float:
    """Passive plantarflexion moment (N m) about the right ankle at the standing keyframe
    (activation 0): the actuator forces times their moment arms (central differences)."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("standing").id)
    mujoco.mj_forward(m, d)
    q = m.joint("ankle_angle_r").qposadr[0]
    lengths = []
    for h in (1e-5, -1e-5):
        d2 = mujoco.MjData(m)
        d2.qpos[:] = d.qpos
        d2.qpos[q] += h
        mujoco.mj_fwdPosition(m, d2)
        lengths.append(d2.actuator_length.copy())
    arm = -(lengths[0] - lengths[1]) / 2e-5
    return float((arm * d.actuator_force).sum())


def test_elastic_tendon_bodies_drop_the_rigid_tendons_passive_ankle_moment(models):
    """The rigid-tendon mapping stretches the plantarflexors' fibres by what OpenSim's
    elastic tendons take: ~225 N m of passive plantarflexion at quiet standing (OpenSim's
    Thelen muscles: ~20, experiments/results/passive_forces.md); the *_et bodies, fitted to
    the elastic-tendon force-length curves, keep it small."""
    rigid = _passive_ankle_moment(models["gait14dof22musc.xml"])
    elastic = _passive_ankle_moment(models["gait14dof22musc_et.xml"])
    assert rigid > 150 and 0 <= elastic < 30, (rigid, elastic)
    for b in ("gait14dof22musc", "gait14dof22musc_planar"):  # same geometry and strength
        a, e = models[f"{b}.xml"], models[f"{b}_et.xml"]
        np.testing.assert_allclose(a.actuator_gainprm[:, 2], e.actuator_gainprm[:, 2])
        np.testing.assert_allclose(a.body_mass, e.body_mass)


def _muscle(**kw):
    from loco.assets_build.osim import Muscle

    base = dict(name="gastroc_like", fmax=4690.0, l_opt=0.051, l_slack=0.384, pennation=0.2967,
                vmax=15.0, tau_act=0.01, tau_deact=0.04, tendon_strain=0.1, muscle_strain=0.6,
                k_passive=4.0, points=[])
    return Muscle(**(base | kw))


def test_thelen_equilibrium_limits():
    """A nearly rigid tendon puts the fibre at its optimum at l* = l_slack + l_opt cos a0
    (force Fmax cos a0 at full activation, none passive); an elastic one shares the stretch."""
    from loco.assets_build.muscles import thelen_mtu_force

    stiff = _muscle(tendon_strain=1e-4)
    l_star = stiff.l_slack + stiff.l_opt * np.cos(stiff.pennation)
    assert thelen_mtu_force(stiff, l_star, 1.0) == pytest.approx(
        stiff.fmax * np.cos(stiff.pennation), rel=0.01)
    assert thelen_mtu_force(stiff, l_star - 0.001, 0.0) == pytest.approx(0.0, abs=1e-6)
    soft = _muscle()
    lengths = l_star + np.linspace(0.0, 0.05, 6)
    passive = [thelen_mtu_force(soft, x, 0.0) for x in lengths]
    assert np.all(np.diff(passive) > 0) and passive[-1] < thelen_mtu_force(stiff, lengths[-1], 0.0)


def test_elastic_mapping_fits_the_elastic_tendon_curves_better():
    from loco.assets_build.muscles import (
        LMAX,
        LMIN,
        _mj_curves,
        map_muscle,
        map_muscle_elastic,
        thelen_mtu_force,
    )

    m = _muscle()
    lr = (0.42, 0.50)  # about gastrocnemius' MTU excursion over the joint box
    ls = np.linspace(*lr, 30)
    f0 = m.fmax * np.cos(m.pennation)
    target = np.array([thelen_mtu_force(m, x, 0.0) for x in ls]) / f0

    def passive_rms(p) -> float:
        return float(np.sqrt(((_mj_curves((ls - p.LT) / p.L0, p.fpmax)[1] - target) ** 2).mean()))

    rigid, elastic = map_muscle(m, lr), map_muscle_elastic(m, lr)
    assert passive_rms(elastic) < 0.3 * passive_rms(rigid)
    assert LMIN < elastic.range[0] < elastic.range[1] < LMAX


def test_foot_contact_gives_the_model_of_the_edited_scene(tmp_path):
    """env.foot_contact={condim: 4, friction: [0.8, 0.02, 0.0001]} on the generated 3D scene
    gives the model of the scene file with its foot class edited that way (sessions 23-25's
    torsional feet): the same contact arrays and the same steps; bad keys and values named."""
    from loco.envs.tasks.base import load_task_body

    src = Path(__file__).resolve().parents[2] / "assets/models/gait14dof22musc_et.xml"
    text = src.read_text()
    old = 'condim="3" friction="0.8 0.005 0.0001"'
    assert text.count(old) == 1  # the foot class
    edited = tmp_path / "torsion.xml"
    edited.write_text(text.replace(old, 'condim="4" friction="0.8 0.02 0.0001"'))
    spec = {"condim": 4, "friction": [0.8, 0.02, 0.0001]}
    body = load_task_body({"body": "gait14dof22musc_et", "foot_contact": spec})
    ref = load_task_body({"body": "gait14dof22musc_et", "mjcf": str(edited)})
    plain = load_task_body({"body": "gait14dof22musc_et"})
    np.testing.assert_array_equal(body.model.geom_condim, ref.model.geom_condim)
    np.testing.assert_array_equal(body.model.geom_friction, ref.model.geom_friction)
    assert (plain.model.geom_condim != ref.model.geom_condim).any()
    runs = []
    for m in (body.model, ref.model):
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.qvel[0] = 1.0  # moving forward on planted feet: torsion and sliding both act
        for _ in range(200):
            mujoco.mj_step(m, d)
        runs.append(d.qpos.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    for bad, match in (({"condim": 2}, "condim=2"), ({"friction": [0.8, -1, 0]}, "friction"),
                       ({"torsion": 0.02}, "unknown keys")):
        with pytest.raises((KeyError, ValueError), match=match):
            load_task_body({"body": "gait14dof22musc_et", "foot_contact": bad})


def test_check_builds_each_task_on_a_body_and_names_the_problem(tmp_path, capsys):
    from loco.assets_build.check import check_body, main

    assert check_body("gait14dof22musc") == {"stand": None, "walk": None}
    bad = tmp_path / "mine.yaml"
    bad.write_text("name: mine\njoints: [a\n")
    with pytest.raises(SystemExit) as e:
        main([str(bad), "--tasks", "walk"])
    assert e.value.code == 1
    assert capsys.readouterr().out.startswith(f"walk: {bad}: not valid YAML at line")
