"""Characters: spec validation, model conventions, rest pose, symmetry, moment-arm signs, cache."""

from __future__ import annotations

import copy
import os

import mujoco
import numpy as np
import pytest
import yaml

from freemusco_envs.characters import (
    CharacterSpec,
    MorphologyError,
    build_mjcf,
    build_model,
    list_characters,
    load_character,
    lowest_point,
    mirror_name,
)
from freemusco_envs.characters import lengthrange

CHARACTERS = {
    # name: (min muscles, mass range kg, root height range m)
    "humanoid": (40, (70, 76), (0.93, 0.97)),
    "chimanoid": (40, (64, 72), (0.62, 0.75)),
    "ostrich": (30, (60, 80), (1.0, 1.25)),
}


@pytest.fixture(scope="module", autouse=True)
def _cache_dir(tmp_path_factory):
    old = os.environ.get("FREEMUSCO_CACHE_DIR")
    os.environ["FREEMUSCO_CACHE_DIR"] = str(tmp_path_factory.mktemp("fmcache"))
    yield
    if old is None:
        os.environ.pop("FREEMUSCO_CACHE_DIR", None)
    else:
        os.environ["FREEMUSCO_CACHE_DIR"] = old


_MODELS: dict = {}


def _get(name):
    if name not in _MODELS:
        spec = load_character(name)
        _MODELS[name] = (spec, build_model(spec))
    return _MODELS[name]


def _rest_data(spec, model):
    data = mujoco.MjData(model)
    data.qpos[:] = spec.rest_qpos(model)
    mujoco.mj_forward(model, data)
    return data


def _id(model, obj, name):
    i = mujoco.mj_name2id(model, obj, name)
    assert i >= 0, f"{name} missing"
    return i


def test_list_characters():
    assert set(CHARACTERS) <= set(list_characters())


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_model_conventions(name):
    spec, model = _get(name)
    min_m, (mlo, mhi), _ = CHARACTERS[name]
    assert isinstance(spec, CharacterSpec)
    assert model.nu == len(spec.muscles) >= min_m
    assert [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)] == spec.muscle_names
    assert [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, model.nbody)] == spec.bone_names
    root = _id(model, mujoco.mjtObj.mjOBJ_JOINT, "root")
    assert model.jnt_type[root] == mujoco.mjtJoint.mjJNT_FREE and model.jnt_bodyid[root] == 1
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    assert names[1:] == spec.pose_joints
    floor = _id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert model.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE
    _id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
    assert spec.end_effectors
    for ee in spec.end_effectors:
        g = _id(model, mujoco.mjtObj.mjOBJ_GEOM, ee.name)
        assert model.geom_bodyid[g] == _id(model, mujoco.mjtObj.mjOBJ_BODY, ee.bone)
        assert ee.kind in ee.name
    assert any(e.kind == "foot" for e in spec.end_effectors)
    assert mlo <= spec.total_mass <= mhi
    assert model.body_subtreemass[1] == pytest.approx(spec.total_mass, rel=1e-4)
    np.testing.assert_array_equal(model.actuator_ctrlrange, np.tile([0.0, 1.0], (model.nu, 1)))
    assert model.actuator_ctrllimited.all() and model.actuator_actlimited.all()
    np.testing.assert_array_equal(model.actuator_actrange, np.tile([0.0, 1.0], (model.nu, 1)))
    lr = model.actuator_lengthrange
    assert np.isfinite(lr).all() and (lr[:, 0] < lr[:, 1]).all() and (lr[:, 0] > 0).all()
    assert (model.actuator_gainprm[:, 2] > 0).all()  # explicit peak force
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # contacts only against the floor
    body = [g for g in range(model.ngeom) if g != floor and model.geom_contype[g]]
    assert all(model.geom_conaffinity[g] == 0 for g in body)
    assert model.geom_contype[floor] == 0 and model.geom_conaffinity[floor] == 1
    # every hinge is damped and limited
    hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    assert (model.dof_damping[model.jnt_dofadr[hinge]] > 0).all() and model.jnt_limited[hinge].all()


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_rest_pose_stands_on_floor(name):
    spec, model = _get(name)
    data = _rest_data(spec, model)
    _, _, (hlo, hhi) = CHARACTERS[name]
    assert hlo <= spec.root_height <= hhi
    q = spec.rest_qpos(model)
    np.testing.assert_allclose(q[:7], [0, 0, spec.root_height, 1, 0, 0, 0])
    for jn, ang in spec.rest_pose.items():
        assert q[model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, jn)]] == pytest.approx(ang)
    low, _ = lowest_point(model, data)
    assert -0.005 <= low <= 0.005
    feet = [_id(model, mujoco.mjtObj.mjOBJ_GEOM, e.name) for e in spec.end_effectors if e.kind == "foot"]
    foot_low, _ = lowest_point(model, data, feet)
    assert -0.005 <= foot_low <= 0.005, "feet must touch the floor at the rest pose"
    # centre of mass above the feet's support region (bounding box of the foot geoms)
    com = data.subtree_com[1]
    lo = np.min([data.geom_xpos[g, :2] - np.abs(data.geom_xmat[g].reshape(3, 3)[:2]) @ model.geom_size[g]
                 for g in feet], axis=0)
    hi = np.max([data.geom_xpos[g, :2] + np.abs(data.geom_xmat[g].reshape(3, 3)[:2]) @ model.geom_size[g]
                 for g in feet], axis=0)
    assert (lo < com[:2]).all() and (com[:2] < hi).all(), (com, lo, hi)


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_passive_rest_is_stable(name):
    spec, model = _get(name)
    data = mujoco.MjData(model)
    data.qpos[:] = spec.rest_qpos(model)
    data.ctrl[:] = 0.2
    rng = np.random.default_rng(0)
    for i in range(150):
        if i == 75:
            data.ctrl[:] = rng.uniform(0.1, 0.3, model.nu)
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all() and np.isfinite(data.act).all()
    assert data.qpos[2] > 0.5 * spec.root_height
    assert np.abs(data.qvel).max() < 50
    assert ((data.act >= 0) & (data.act <= 1)).all()


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_mirror_symmetry(name):
    spec, model = _get(name)
    rng = np.random.default_rng(1)
    data = mujoco.MjData(model)
    q = spec.rest_qpos(model)
    joints = {j.name: j for j in spec.joints}
    twins = {n: mirror_name(n) for n in joints if mirror_name(n) != n and mirror_name(n) in joints}
    assert twins
    for jn, j in joints.items():
        adr = model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, jn)]
        q[adr] = 0.0 if mirror_name(jn) == jn and jn not in twins.values() else q[adr]
    for r, left in twins.items():
        lo, hi = joints[r].range
        v = rng.uniform(lo, hi)
        q[model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, r)]] = v
        q[model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, left)]] = v
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    M = np.diag([1.0, -1.0, 1.0])
    lefts = {mirror_name(b) for b in spec.bone_names} - set(spec.bone_names[:0])
    for b in spec.bone_names:
        t = mirror_name(b)
        if t == b and b in lefts and any(mirror_name(x) == b and x != b for x in spec.bone_names):
            continue  # a left twin: checked from its right original
        i, k = _id(model, mujoco.mjtObj.mjOBJ_BODY, b), _id(model, mujoco.mjtObj.mjOBJ_BODY, t)
        np.testing.assert_allclose(data.xpos[k], M @ data.xpos[i], atol=1e-9)
        np.testing.assert_allclose(data.xmat[k].reshape(3, 3), M @ data.xmat[i].reshape(3, 3) @ M, atol=1e-9)
    rest = spec.rest_pose
    for r, left in twins.items():
        assert rest.get(r, 0.0) == rest.get(left, 0.0)
    # mirrored muscles have equal length ranges
    lr = {n: model.actuator_lengthrange[i] for i, n in enumerate(spec.muscle_names)}
    for n in lr:
        if mirror_name(n) != n:
            np.testing.assert_allclose(lr[n], lr[mirror_name(n)], atol=1e-12)


# (muscle, joint, sign of d length / d angle): a muscle lengthens when the joint moves against it
SIGNS = {
    "humanoid": [
        ("vas_lat_r", "knee_r", +1), ("rect_fem_r", "knee_r", +1), ("rect_fem_r", "hip_flex_r", -1),
        ("semimem_r", "knee_r", -1), ("semimem_r", "hip_flex_r", +1), ("bifem_sh_r", "knee_r", -1),
        ("iliopsoas_r", "hip_flex_r", -1), ("glut_max_sup_r", "hip_flex_r", +1), ("glut_med_ant_r", "hip_add_r", +1),
        ("add_mag_r", "hip_add_r", -1), ("gastroc_med_r", "knee_r", -1), ("gastroc_med_r", "ankle_r", +1),
        ("soleus_r", "ankle_r", +1), ("tib_ant_r", "ankle_r", -1), ("peroneus_r", "ankle_inv_r", +1),
        ("tib_post_r", "ankle_inv_r", -1), ("erector_r", "lumbar_flex", +1), ("rect_abd_r", "lumbar_flex", -1),
        ("biceps_r", "elbow_r", -1), ("triceps_r", "elbow_r", +1), ("delt_mid_r", "shoulder_abd_r", -1),
        ("delt_ant_r", "shoulder_flex_r", -1), ("delt_post_r", "shoulder_flex_r", +1),
        ("vas_lat_l", "knee_l", +1), ("glut_med_ant_l", "hip_add_l", +1), ("tib_post_l", "ankle_inv_l", -1),
    ],
    "chimanoid": [
        ("vas_lat_r", "knee_r", +1), ("soleus_r", "ankle_r", +1), ("triceps_r", "elbow_r", +1),
        ("delt_ant_l", "shoulder_flex_l", -1),
    ],
    "ostrich": [
        ("femorotib_r", "knee_r", +1), ("iliofib_r", "knee_r", -1), ("iliofib_r", "hip_flex_r", +1),
        ("iliotib_cran_r", "hip_flex_r", -1), ("gastroc_lat_r", "intertarsal_r", +1),
        ("gastroc_med_r", "intertarsal_r", +1), ("tib_cran_r", "intertarsal_r", -1), ("flex_dig_r", "toe_r", -1),
        ("ext_dig_r", "toe_r", +1), ("iliofem_ext_r", "hip_add_r", +1), ("neck1_dorsal", "neck1_pitch", +1),
        ("neck2_ventral", "neck2_pitch", -1), ("neck3_lat_r", "neck3_lat", -1), ("head_lat_l", "head_yaw", -1),
        ("femorotib_l", "knee_l", +1), ("iliofem_ext_l", "hip_add_l", +1),
    ],
}


@pytest.mark.parametrize("name", sorted(SIGNS))
def test_moment_arm_signs(name):
    spec, model = _get(name)
    data = _rest_data(spec, model)
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr,
                            data.moment_colind)
    for muscle, joint, sign in SIGNS[name]:
        a = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, muscle)
        dof = model.jnt_dofadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)]
        dl = moment[a, dof]  # d length / d angle
        assert np.sign(dl) == sign and abs(dl) > 0.005, (muscle, joint, dl)


def test_lengthrange_cache_is_used(monkeypatch, tmp_path):
    monkeypatch.setenv("FREEMUSCO_CACHE_DIR", str(tmp_path / "cache"))
    spec = load_character("humanoid")
    m1 = build_model(spec)
    path = lengthrange.cache_path(spec)
    assert path.is_file()
    assert not list(path.parent.glob("*.tmp"))

    def boom(*a, **k):
        raise AssertionError("length ranges were sampled again")

    monkeypatch.setattr(lengthrange, "sample_lengthranges", boom)
    m2 = build_model(load_character("humanoid"), timestep=0.001)
    np.testing.assert_array_equal(m1.actuator_lengthrange, m2.actuator_lengthrange)
    assert m2.opt.timestep == pytest.approx(0.001)
    # a corrupt cache file is recomputed, not trusted
    monkeypatch.undo()
    monkeypatch.setenv("FREEMUSCO_CACHE_DIR", str(tmp_path / "cache"))
    path.write_text("{not json")
    m3 = build_model(spec)
    np.testing.assert_allclose(m3.actuator_lengthrange, m1.actuator_lengthrange)


def test_sampled_lengthranges_cover_rest_pose():
    spec, model = _get("humanoid")
    data = _rest_data(spec, model)
    lr = model.actuator_lengthrange
    assert ((data.actuator_length > lr[:, 0]) & (data.actuator_length < lr[:, 1])).all()


def test_build_mjcf_and_load_from_path(tmp_path):
    spec = load_character("ostrich")
    xml = build_mjcf(spec)
    assert 'integrator="implicitfast"' in xml and 'name="track"' in xml
    p = tmp_path / "bird.yaml"
    p.write_text(yaml.safe_dump(spec.raw))
    s2 = load_character(p)
    assert s2.content_hash == spec.content_hash and s2.source == p.resolve()


# ----------------------------------------------------------------------------- validation

BASE = {
    "name": "tiny",
    "root_height": 0.5,
    "bones": [
        {"name": "pelvis", "parent": None, "mass": 5.0,
         "geoms": [{"type": "sphere", "size": [0.1]}]},
        {"name": "leg_r", "parent": "pelvis", "mirror": True, "pos": [0, -0.1, -0.05], "mass": 2.0,
         "joints": [{"name": "hip_r", "axis": [0, -1, 0], "range": [-30, 90]},
                    {"name": "hip_add_r", "axis": [1, 0, 0], "range": [-20, 20]}],
         "geoms": [{"type": "capsule", "fromto": [0, 0, 0, 0, 0, -0.4], "size": [0.04]}]},
    ],
    "end_effectors": [{"name": "foot_r", "bone": "leg_r", "kind": "foot", "mirror": True,
                       "geom": {"type": "box", "pos": [0.03, 0, -0.43], "size": [0.06, 0.03, 0.02]}}],
    "muscles": [
        {"name": "flexor_r", "mirror": True, "force": 500,
         "path": [{"bone": "pelvis", "pos": [0.05, -0.1, 0.05]}, {"bone": "leg_r", "pos": [0.03, 0, -0.1]}]},
        {"name": "extensor_r", "mirror": True, "force": 500,
         "path": [{"bone": "pelvis", "pos": [-0.05, -0.1, 0.05]}, {"bone": "leg_r", "pos": [-0.03, 0, -0.1]}]},
    ],
    "rest_pose": {"hip_r": 10},
}


def _write(tmp_path, doc, fname="bad.yaml"):
    p = tmp_path / fname
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def test_minimal_spec_builds(tmp_path):
    spec = load_character(_write(tmp_path, BASE, "tiny.yaml"))
    assert spec.bone_names == ["pelvis", "leg_r", "leg_l"]
    assert spec.muscle_names == ["flexor_r", "flexor_l", "extensor_r", "extensor_l"]
    assert spec.rest_pose["hip_l"] == spec.rest_pose["hip_r"] == pytest.approx(np.radians(10))
    leg_l = spec.bone("leg_l")
    assert leg_l.pos == (0, 0.1, -0.05) and leg_l.joints[1].axis == (-1.0, 0.0, -0.0)
    model = build_model(spec)
    assert model.nu == 4 and model.nq == 7 + 4


def _mut(path, value):
    doc = copy.deepcopy(BASE)
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    if value is _DELETE:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return doc


_DELETE = object()

BAD = [
    # (path to mutate, new value, expected fragments of the message)
    (("muscles", 0, "path", 1, "bone"), "lgr", ["muscles[0] 'flexor_r'", "path[1].bone 'lgr' does not exist"]),
    (("muscles", 1, "path"), [{"bone": "pelvis", "pos": [0, 0, 0]}], ["muscles[1] 'extensor_r'", "at least 2"]),
    (("muscles", 1, "path", 1, "bone"), "pelvis", ["muscles[1]", "two bones"]),
    (("bones", 1, "mass"), 0, ["bones[1] 'leg_r'", "mass must be positive"]),
    (("bones", 0, "mass"), -3, ["bones[0] 'pelvis'", "mass"]),
    (("muscles", 0, "force"), -10, ["muscles[0] 'flexor_r'", "force must be positive"]),
    (("bones", 1, "joints", 0, "range"), [90, -30], ["bones[1] 'leg_r'", "joints[0].range", "inverted"]),
    (("bones", 1, "parent"), "torso", ["bones[1] 'leg_r'", "parent 'torso' does not exist"]),
    (("bones", 0, "name"), "leg_r", ["bones[1] 'leg_r'", "duplicate bone name 'leg_r'"]),
    (("muscles", 1, "name"), "flexor_r", ["duplicate muscle name 'flexor_r'"]),
    (("bones", 1, "colour"), "red", ["bones[1] 'leg_r'", "unknown key 'colour'"]),
    (("bones", 1, "joints", 0, "dampng"), 1.0, ["bones[1] 'leg_r'", "joints[0].", "unknown key 'dampng'"]),
    (("muscles", 0, "path", 0, "site"), "x", ["muscles[0]", "path[0].", "unknown key 'site'"]),
    (("gravity",), 9.8, ["unknown key 'gravity'"]),
    (("end_effectors", 0, "kind"), "paw", ["end_effectors[0] 'foot_r'", "kind 'paw' is invalid"]),
    (("end_effectors", 0, "name"), "sole_r", ["end_effectors[0] 'sole_r'", "must contain its kind 'foot'"]),
    (("end_effectors", 0, "bone"), "shin_r", ["end_effectors[0] 'foot_r'", "bone 'shin_r' does not exist"]),
    (("rest_pose",), {"knee_r": 10}, ["rest_pose", "joint 'knee_r' does not exist"]),
    (("rest_pose",), {"hip_r": 120}, ["rest_pose", "hip_r", "outside its range"]),
    (("muscles", 0, "name"), "flexor", ["muscles[0] 'flexor'", "mirror: true requires"]),
    (("bones", 1, "joints", 0, "axis"), [0, 0, 0], ["joints[0].axis", "non-zero"]),
    (("bones", 1, "geoms", 0, "type"), "mesh", ["geoms[0].type 'mesh'"]),
    (("root_height",), _DELETE, ["root_height is required"]),
]


@pytest.mark.parametrize("path,value,fragments", BAD, ids=[f"{i}-{b[0][-1]}" for i, b in enumerate(BAD)])
def test_validation_errors(tmp_path, path, value, fragments):
    p = _write(tmp_path, _mut(path, value))
    with pytest.raises(MorphologyError) as ei:
        load_character(p)
    msg = str(ei.value)
    assert msg.startswith("bad.yaml: "), msg
    for f in fragments:
        assert f in msg, (f, msg)


def test_parent_cycle(tmp_path):
    doc = copy.deepcopy(BASE)
    for b in doc["bones"][1:]:
        b.pop("mirror")
    doc["bones"].append({"name": "a", "parent": "b", "mass": 1, "geoms": [{"type": "sphere", "size": [0.05]}]})
    doc["bones"].append({"name": "b", "parent": "a", "mass": 1, "geoms": [{"type": "sphere", "size": [0.05]}]})
    for m in doc["muscles"]:
        m.pop("mirror")
    doc["end_effectors"][0].pop("mirror")
    doc["rest_pose"] = {}
    with pytest.raises(MorphologyError, match=r"bad\.yaml: bones\[2\] 'a': parent cycle: a -> b -> a"):
        load_character(_write(tmp_path, doc))


def test_mirror_twin_reference_error(tmp_path):
    doc = copy.deepcopy(BASE)
    doc["bones"][1].pop("mirror")  # no leg_l, but the mirrored muscles need it
    doc["end_effectors"][0].pop("mirror")
    doc["rest_pose"] = {}
    with pytest.raises(MorphologyError, match=r"'flexor_l' \(mirror of 'flexor_r'\): path\[1\]\.bone 'leg_l'"):
        load_character(_write(tmp_path, doc))


def test_config_dir_env(monkeypatch, tmp_path):
    d = tmp_path / "characters"
    d.mkdir()
    _write(d, BASE, "tiny.yaml")
    monkeypatch.setenv("FREEMUSCO_CONFIG_DIR", str(tmp_path))
    assert list_characters() == ["tiny"]
    spec = load_character("tiny")
    assert spec.name == "tiny" and list(spec.rest_pose) == spec.pose_joints


def test_unknown_character_name():
    with pytest.raises(MorphologyError, match="no such character"):
        load_character("dragon")
