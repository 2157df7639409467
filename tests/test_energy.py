"""Tests of freemusco_envs.energy: muscle curves vs MuJoCo, heat terms by hand, vectorisation."""

import ast
import math
import pathlib
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from freemusco_envs import energy as E

ENERGY_PY = pathlib.Path(E.__file__)

# Tiny model: a slider driven through a fixed tendon by two muscles and one motor.
# m1 has an explicit force; m2 has force=-1 (MuJoCo derives it as scale / acc0).
MJCF = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <body name="slider" pos="0 0 1">
      <joint name="slide" type="slide" axis="1 0 0" range="-1 1"/>
      <geom type="box" size="0.05 0.05 0.05" mass="2.0"/>
    </body>
    <body name="extra" pos="0 1 1">
      <geom type="sphere" size="0.05" mass="1.5"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="t1"><joint joint="slide" coef="1"/></fixed>
    <fixed name="t2"><joint joint="slide" coef="-1"/></fixed>
  </tendon>
  <actuator>
    <general name="m1" tendon="t1" dyntype="muscle" gaintype="muscle" biastype="muscle"
             dynprm="0.01 0.04 0" ctrllimited="true" ctrlrange="0 1" lengthrange="0.2 0.5"
             gainprm="0.7 1.1 800 200 0.4 1.7 2.0 1.4 1.3"
             biasprm="0.7 1.1 800 200 0.4 1.7 2.0 1.4 1.3"/>
    <motor name="mot" joint="slide" gear="1" ctrllimited="true" ctrlrange="-1 1"/>
    <general name="m2" tendon="t2" dyntype="muscle" gaintype="muscle" biastype="muscle"
             dynprm="0.01 0.04 0" ctrllimited="true" ctrlrange="0 1" lengthrange="-0.5 -0.1"
             gainprm="0.75 1.05 -1 150 0.5 1.6 1.5 1.3 1.2"
             biasprm="0.75 1.05 -1 150 0.5 1.6 1.5 1.3 1.2"/>
  </actuator>
</mujoco>
"""


@pytest.fixture(scope="module")
def tiny_model():
    return mujoco.MjModel.from_xml_string(MJCF)


# --------------------------------------------------------------------------- module hygiene


def test_energy_module_imports_neither_mujoco_nor_torch():
    tree = ast.parse(ENERGY_PY.read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert imported <= {"__future__", "numpy"}, imported
    # Load the file on its own (not through the package __init__) and check sys.modules.
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('energy_alone', {str(ENERGY_PY)!r})\n"
        "mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)\n"
        "assert 'mujoco' not in sys.modules and 'torch' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# ------------------------------------------------------------------------ geometry and mass


def test_muscle_mass_by_hand():
    # m = 1059.7 kg/m³ · 1000 N · 0.1 m / 0.25e6 N/m² = 105.97 / 250 = 0.42388 kg
    assert E.muscle_mass(1000.0, 0.1) == pytest.approx(0.42388, rel=1e-12)
    got = E.muscle_mass(np.array([1000.0, 2000.0]), np.array([0.1, 0.05]), density=1000.0,
                        specific_tension=0.5e6)
    # 1000·1000·0.1/0.5e6 = 0.2 ; 1000·2000·0.05/0.5e6 = 0.2
    np.testing.assert_allclose(got, [0.2, 0.2], rtol=1e-12)


def test_normalized_fiber_state_by_hand():
    # L0 = (0.35 - 0.2) / (1.05 - 0.75) = 0.15 / 0.3 = 0.5 m
    # l̃ = 0.75 + (0.275 - 0.2) / 0.5 = 0.75 + 0.15 = 0.9 ; ṽ = -0.25 / 0.5 = -0.5 L0/s
    lnorm, L0, vnorm = E.normalized_fiber_state(0.275, -0.25, [0.2, 0.35])
    assert L0 == pytest.approx(0.5)
    assert lnorm == pytest.approx(0.9)
    assert vnorm == pytest.approx(-0.5)
    # per-muscle ranges broadcast over a (T, N) stack
    lr = np.array([[0.2, 0.35], [0.1, 0.4]])
    rg = np.array([[0.75, 1.05], [0.5, 1.5]])
    lnorm, L0, vnorm = E.normalized_fiber_state(np.array([[0.275, 0.25]] * 3), np.ones((3, 2)), lr, rg)
    assert lnorm.shape == (3, 2)
    np.testing.assert_allclose(L0, [0.5, 0.3])
    np.testing.assert_allclose(lnorm[0], [0.9, 0.5 + 0.15 / 0.3])
    np.testing.assert_allclose(vnorm[0], [2.0, 1.0 / 0.3])


# ---------------------------------------------------------------------- curves vs MuJoCo


@pytest.mark.parametrize(
    "prm",
    [
        (0.75, 1.05, 1000.0, 200.0, 0.5, 1.6, 1.5, 1.3, 1.2),  # MuJoCo defaults, explicit force
        (0.7, 1.1, 350.0, 200.0, 0.4, 1.8, 4.0, 1.0, 1.6),
        (0.6, 1.2, 50.0, 200.0, 0.7, 1.3, 10.0, 2.0, 1.0),  # fvmax = 1: no eccentric rise
    ],
)
def test_curves_match_mujoco_gain_and_bias(prm):
    prm = np.array(prm, dtype=float)
    lengthrange = np.array([0.15, 0.42])
    L0 = (lengthrange[1] - lengthrange[0]) / (prm[1] - prm[0])
    # lengths covering l̃ from ~0.2 to ~2.0 and velocities from -1.5 vmax to +1.5 vmax (in m/s)
    lens = lengthrange[0] + (np.linspace(0.2, 2.0, 37) - prm[0]) * L0
    vels = np.linspace(-1.5, 1.5, 31) * prm[6] * L0
    gain = np.array([[mujoco.mju_muscleGain(l, v, lengthrange, 1.0, prm) for v in vels] for l in lens])
    bias = np.array([mujoco.mju_muscleBias(l, lengthrange, 1.0, prm) for l in lens])

    LL, VV = np.meshgrid(lens, vels, indexing="ij")
    lnorm, L0_np, vnorm = E.normalized_fiber_state(LL, VV, lengthrange, prm[0:2])
    assert L0_np == pytest.approx(L0)
    act = 0.7
    F = E.active_fiber_force(act, lnorm, vnorm, prm[2], prm[4], prm[5], prm[6], prm[8])
    # MuJoCo's gain is negative (tension < 0): active tension = -gain · act
    np.testing.assert_allclose(F, -gain * act, rtol=1e-12, atol=1e-9)
    assert np.all(F >= 0)
    fl = E.active_force_length(lnorm, prm[4], prm[5])
    fv = E.force_velocity(vnorm, prm[6], prm[8])
    np.testing.assert_allclose(prm[2] * fl * fv, -gain, rtol=1e-12, atol=1e-9)
    passive = E.passive_fiber_force(lnorm[:, 0], prm[2], prm[5], prm[7])
    np.testing.assert_allclose(passive, -bias, rtol=1e-12, atol=1e-9)


def test_force_length_and_velocity_landmarks():
    # FL: 1 at l̃ = 1, 0.5 at the joins a = (lmin+1)/2 and b = (1+lmax)/2, 0 at/outside lmin, lmax
    np.testing.assert_allclose(
        E.active_force_length([0.4, 0.5, 0.75, 1.0, 1.3, 1.6, 1.7], 0.5, 1.6),
        [0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0],
        atol=1e-15,
    )
    # FV (vmax = 2 L0/s, fvmax = 1.2): 0 at ṽ <= -2, 0.25 at -1, 1 isometric, fvmax beyond 0.4
    # (V = ṽ/vmax; (V+1)² at V = -0.5 is 0.25; at V = 0.1 = y/2: 1.2 - 0.1²/0.2 = 1.15)
    np.testing.assert_allclose(
        E.force_velocity([-3.0, -2.0, -1.0, 0.0, 0.2, 0.4, 1.0], vmax=2.0, fvmax=1.2),
        [0.0, 0.0, 0.25, 1.0, 1.15, 1.2, 1.2],
        atol=1e-15,
    )
    # negative activation (integration undershoot) produces no force
    assert E.active_fiber_force(-0.1, 1.0, 0.0, 500.0) == 0.0


# --------------------------------------------------------------------- heat terms by hand


def test_activation_heat_by_hand():
    m = 0.5  # kg, r = 0.5
    # u = 1: sin(π/2) = 1, 1 - cos(π/2) = 1 → Ȧ = 0.5·(40·0.5·1 + 133·0.5·1) = 0.5·86.5 = 43.25 W
    t = E.energy_terms(1.0, 0.0, 1.0, 0.0, 0.0, m)
    assert t["activation"] == pytest.approx(43.25, rel=1e-12)
    # u = 0.5: sin(π/4) = √2/2, 1 - cos(π/4) = 1 - √2/2
    # → Ȧ = 0.5·(20·√2/2 + 66.5·(1 - √2/2)) = 0.5·(14.1421 + 19.4773) = 16.8097 W
    s2 = math.sqrt(2.0) / 2.0
    expect = 0.5 * (40 * 0.5 * s2 + 133 * 0.5 * (1 - s2))
    t = E.energy_terms(0.5, 0.0, 1.0, 0.0, 0.0, m)
    assert t["activation"] == pytest.approx(expect, rel=1e-12)
    assert expect == pytest.approx(16.8097, abs=1e-4)
    # all slow twitch (r = 1), u = 1: 0.5·40 = 20 W; all fast (r = 0): 0.5·133 = 66.5 W
    assert E.energy_terms(1.0, 0.0, 1.0, 0.0, 0.0, m, slow_twitch_fraction=1.0)["activation"] == pytest.approx(20.0)
    assert E.energy_terms(1.0, 0.0, 1.0, 0.0, 0.0, m, slow_twitch_fraction=0.0)["activation"] == pytest.approx(66.5)
    # excitation is clipped to [0, 1]
    assert E.energy_terms(1.3, 0.0, 1.0, 0.0, 0.0, m)["activation"] == pytest.approx(43.25)
    assert E.energy_terms(-0.2, 0.0, 1.0, 0.0, 0.0, m)["activation"] == 0.0


def test_maintenance_heat_by_hand():
    m = 0.5  # kg, r = 0.5, a = 1
    # l̃ = 1 → g = 1: Ṁ = 0.5·1·(74·0.5 + 111·0.5) = 0.5·92.5 = 46.25 W
    assert E.energy_terms(0.0, 1.0, 1.0, 0.0, 0.0, m)["maintenance"] == pytest.approx(46.25, rel=1e-12)
    # l̃ = 0.75 → g = 0.75: 34.6875 W ; l̃ = 1.25 → g = 0.5: 23.125 W ; l̃ = 1.6 → g = 0: 0 W
    assert E.energy_terms(0.0, 1.0, 0.75, 0.0, 0.0, m)["maintenance"] == pytest.approx(34.6875)
    assert E.energy_terms(0.0, 1.0, 1.25, 0.0, 0.0, m)["maintenance"] == pytest.approx(23.125)
    assert E.energy_terms(0.0, 1.0, 1.6, 0.0, 0.0, m)["maintenance"] == 0.0
    # a = 0.5 at l̃ = 1: 0.5·(37·√2/2 + 55.5·(1 - √2/2)) = 0.5·(26.163 + 16.255) = 21.209 W
    s2 = math.sqrt(2.0) / 2.0
    expect = 0.5 * (74 * 0.5 * s2 + 111 * 0.5 * (1 - s2))
    assert E.energy_terms(0.0, 0.5, 1.0, 0.0, 0.0, m)["maintenance"] == pytest.approx(expect, rel=1e-12)
    assert expect == pytest.approx(21.209, abs=1e-3)
    # maintenance follows activation, not excitation
    assert E.energy_terms(1.0, 0.0, 1.0, 0.0, 0.0, m)["maintenance"] == 0.0


def test_maintenance_length_dependence_breakpoints():
    # OpenSim Bhargava2004 default: (0,0.5) (0.5,0.5) (1,1) (1.5,0) (2,0), flat beyond the ends
    lnorm = [-1.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 3.0]
    expect = [0.5, 0.5, 0.5, 0.5, 0.75, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(E.maintenance_length_dependence(lnorm), expect, atol=1e-15)


def test_shortening_heat_and_work_by_hand():
    m, F = 0.5, 100.0  # kg, N
    # shortening at 0.2 m/s (v = -0.2): Ṡ = 0.25·100·0.2 = 5 W, Ẇ = 100·0.2 = 20 W
    t = E.energy_terms(0.0, 0.0, 1.0, -0.2, F, m)
    assert t["shortening"] == pytest.approx(5.0)
    assert t["work"] == pytest.approx(20.0)
    assert t["total"] == pytest.approx(25.0)
    # lengthening at 0.2 m/s: no shortening heat, negative work returns no energy
    t = E.energy_terms(0.0, 0.0, 1.0, 0.2, F, m)
    assert t["shortening"] == 0.0 and t["work"] == 0.0 and t["lengthening"] == 0.0
    # options: Bhargava's eccentric heat -0.157·100·0.2 = -3.14 W ; negative work -100·0.2 = -20 W
    t = E.energy_terms(0.0, 0.0, 1.0, 0.2, F, m, lengthening_heat_coef=0.157, count_negative_work=True)
    assert t["lengthening"] == pytest.approx(-3.14)
    assert t["work"] == pytest.approx(-20.0)


def test_all_terms_together_and_whole_body_rate():
    m, F, body = 0.5, 100.0, 75.0
    # u = a = 1, l̃ = 1, v = -0.2 m/s: 43.25 + 46.25 + 5 + 20 = 114.5 W
    t = E.energy_terms(1.0, 1.0, 1.0, -0.2, F, m)
    assert t["total"] == pytest.approx(114.5)
    # W/kg: 114.5 / 75 + 1.2 = 1.526667 + 1.2 = 2.726667
    rate = E.metabolic_rate(1.0, 1.0, 1.0, -0.2, F, m, body)
    assert rate == pytest.approx(114.5 / 75.0 + 1.2)
    assert rate == pytest.approx(2.726667, abs=1e-6)
    # two muscles sum before dividing by body mass; custom basal
    rate2 = E.metabolic_rate([1.0, 1.0], [1.0, 0.0], [1.0, 1.0], [-0.2, 0.0], [F, 0.0], [m, m], body,
                             basal_rate=1.5)
    # (114.5 + 43.25) / 75 + 1.5
    assert rate2 == pytest.approx((114.5 + 43.25) / 75.0 + 1.5)
    # resting: nothing but basal
    assert E.metabolic_rate(np.zeros(3), np.zeros(3), np.ones(3), np.zeros(3), np.zeros(3), np.ones(3), 60.0) == pytest.approx(1.2)


def test_per_muscle_clamp_at_zero():
    m, F, v = 0.5, 200.0, 0.5  # kg, N, m/s (lengthening)
    u = a = 0.05  # low activation
    # Ȧ = 0.5·(20·sin(0.025π) + 66.5·(1 - cos(0.025π))) ; Ṁ = 0.5·(37·sin(0.025π) + 55.5·(1 - cos(0.025π)))
    s, c = math.sin(0.025 * math.pi), 1 - math.cos(0.025 * math.pi)
    heat = 0.5 * (20 * s + 66.5 * c) + 0.5 * (37 * s + 55.5 * c)  # ≈ 0.887 + 1.538 = 2.42 W
    # negative work -200·0.5 = -100 W → raw total ≈ -97.6 W → clamped to 0
    t = E.energy_terms(u, a, 1.0, v, F, m, count_negative_work=True)
    assert t["activation"] + t["maintenance"] == pytest.approx(heat)
    assert t["work"] == pytest.approx(-100.0)
    assert t["total"] == 0.0
    # Bhargava's eccentric heat alone: 2.42 - 0.157·200·0.5 = 2.42 - 15.7 < 0 → 0
    assert E.energy_terms(u, a, 1.0, v, F, m, lengthening_heat_coef=0.157)["total"] == 0.0
    # the clamp is per muscle: a clamped muscle does not cancel another one's cost
    rate = E.metabolic_rate([u, 1.0], [a, 0.0], [1.0, 1.0], [v, 0.0], [F, 0.0], [m, m], 75.0,
                            count_negative_work=True)
    assert rate == pytest.approx(43.25 / 75.0 + 1.2)


# ------------------------------------------------------------------------- vectorisation


def _random_state(rng, T, N):
    return dict(
        excitation=rng.uniform(-0.1, 1.1, (T, N)),
        activation=rng.uniform(-0.05, 1.05, (T, N)),
        lnorm=rng.uniform(0.2, 2.0, (T, N)),
        fiber_velocity_mps=rng.normal(0.0, 0.5, (T, N)),
        active_force=rng.uniform(0.0, 2000.0, (T, N)),
    )


@pytest.mark.parametrize("options", [{}, {"lengthening_heat_coef": 0.157, "count_negative_work": True}])
def test_vectorised_terms_equal_loop(options):
    rng = np.random.default_rng(1)
    T, N = 7, 5
    s = _random_state(rng, T, N)
    mass = rng.uniform(0.05, 1.5, N)
    r = rng.uniform(0.0, 1.0, N)
    terms = E.energy_terms(**s, muscle_mass=mass, slow_twitch_fraction=r, **options)
    rate = E.metabolic_rate(**s, muscle_mass=mass, body_mass=70.0, slow_twitch_fraction=r, **options)
    assert rate.shape == (T,)
    for i in range(T):
        row = 0.0
        for j in range(N):
            one = E.energy_terms(*(float(s[k][i, j]) for k in s), float(mass[j]), float(r[j]), **options)
            for key, val in one.items():
                assert terms[key][i, j] == pytest.approx(float(val), rel=1e-12, abs=1e-12)
            row += float(one["total"])
        assert rate[i] == pytest.approx(row / 70.0 + 1.2, rel=1e-12)


# -------------------------------------------------------------------- MuscleEnergyModel


def _random_model(rng, N, **kw):
    lo = rng.uniform(0.1, 0.3, N)
    lr = np.stack([lo, lo + rng.uniform(0.05, 0.3, N)], axis=1)
    return E.MuscleEnergyModel(
        fmax=rng.uniform(100.0, 4000.0, N),
        lengthrange=lr,
        body_mass=72.0,
        range_=np.stack([rng.uniform(0.6, 0.8, N), rng.uniform(1.0, 1.2, N)], axis=1),
        lmin=rng.uniform(0.4, 0.7, N),
        lmax=rng.uniform(1.3, 1.8, N),
        vmax=rng.uniform(1.0, 10.0, N),
        fvmax=rng.uniform(1.0, 1.6, N),
        slow_twitch=rng.uniform(0.0, 1.0, N),
        basal=1.3,
        **kw,
    ), lr


def _random_raw(rng, lr, shape):
    return (
        rng.uniform(-0.1, 1.1, shape),  # ctrl
        rng.uniform(-0.05, 1.05, shape),  # act
        rng.uniform(lr[:, 0] - 0.1, lr[:, 1] + 0.1, shape),  # actuator_length
        rng.normal(0.0, 1.0, shape),  # actuator_velocity
    )


@pytest.mark.parametrize("options", [{}, {"lengthening_heat_coef": 0.157}, {"count_negative_work": True}])
def test_model_rate_equals_reference_pipeline(options):
    rng = np.random.default_rng(2)
    N = 13
    model, lr = _random_model(rng, N, **options)
    ctrl, act, length, vel = _random_raw(rng, lr, (4, 15, N))
    rate = model.rate(ctrl, act, length, vel)
    assert rate.shape == (4, 15)
    # reference: the public functions, step by step
    lnorm, L0, vnorm = E.normalized_fiber_state(length, vel, lr, model.range_)
    np.testing.assert_allclose(L0, model.optimal_fiber_length)
    F = E.active_fiber_force(act, lnorm, vnorm, model.fmax, model.lmin, model.lmax, model.vmax, model.fvmax)
    mass = E.muscle_mass(model.fmax, L0)
    ref = E.metabolic_rate(ctrl, act, lnorm, vel, F, mass, 72.0, model.slow_twitch, 1.3, **options)
    np.testing.assert_allclose(rate, ref, rtol=1e-12)
    # leading shapes: (N,) and looping over rows give the same numbers
    np.testing.assert_allclose(model.rate(ctrl[1, 3], act[1, 3], length[1, 3], vel[1, 3]), rate[1, 3], rtol=1e-12)
    loop = np.array([[model.rate(ctrl[b, t], act[b, t], length[b, t], vel[b, t]) for t in range(15)] for b in range(4)])
    np.testing.assert_allclose(loop, rate, rtol=1e-12)
    terms = model.terms(ctrl, act, length, vel)
    np.testing.assert_allclose(terms["total"].sum(-1) / 72.0 + 1.3, rate, rtol=1e-12)


def test_model_validates_parameters():
    with pytest.raises(ValueError):
        E.MuscleEnergyModel([100.0], [[0.2, 0.4]], body_mass=0.0)
    with pytest.raises(ValueError):
        E.MuscleEnergyModel([100.0], [[0.4, 0.4]], body_mass=70.0)
    with pytest.raises(ValueError):
        E.MuscleEnergyModel([100.0], [[0.2, 0.4]], body_mass=70.0, slow_twitch=1.5)


def test_from_mujoco_reads_muscle_params(tiny_model):
    m = tiny_model
    em = E.MuscleEnergyModel.from_mujoco(m)
    assert em.n_muscles == 2
    np.testing.assert_array_equal(em.actuator_ids, [0, 2])  # the motor is skipped
    np.testing.assert_array_equal(em.act_ids, [0, 1])
    assert em.body_mass == pytest.approx(3.5)  # 2.0 + 1.5 kg
    # m1 explicit force 800 N; m2 force = scale / acc0 = 150 / acc0
    assert em.fmax[0] == pytest.approx(800.0)
    assert em.fmax[1] == pytest.approx(150.0 / m.actuator_acc0[2])
    np.testing.assert_allclose(em.lengthrange, [[0.2, 0.5], [-0.5, -0.1]])
    np.testing.assert_allclose(em.range_, [[0.7, 1.1], [0.75, 1.05]])
    np.testing.assert_allclose(em.lmin, [0.4, 0.5])
    np.testing.assert_allclose(em.lmax, [1.7, 1.6])
    np.testing.assert_allclose(em.vmax, [2.0, 1.5])
    np.testing.assert_allclose(em.fvmax, [1.3, 1.2])
    # L0 = 0.3 / 0.4 = 0.75 m and 0.4 / 0.3 m ; m = 1059.7·F·L0 / 0.25e6
    np.testing.assert_allclose(em.optimal_fiber_length, [0.75, 0.4 / 0.3])
    assert em.muscle_mass[0] == pytest.approx(1059.7 * 800.0 * 0.75 / 0.25e6)
    assert em.slow_twitch.tolist() == [0.5, 0.5] and em.basal == 1.2
    # the env's keyword names
    em2 = E.MuscleEnergyModel.from_mujoco(m, body_mass=70.0, slow_twitch_fraction=0.3, basal_rate=1.4)
    assert em2.body_mass == 70.0 and em2.basal == 1.4
    np.testing.assert_allclose(em2.slow_twitch, [0.3, 0.3])


def test_from_mujoco_forces_match_simulation(tiny_model):
    m = tiny_model
    d = mujoco.MjData(m)
    em = E.MuscleEnergyModel.from_mujoco(m)
    ids = em.actuator_ids
    for qpos, qvel, act in [(0.35, -0.3, (0.6, 0.2)), (0.45, 0.4, (1.0, 0.9)), (0.25, 0.1, (0.3, 0.0))]:
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.act[:] = act
        d.ctrl[:] = [0.5, 0.0, 0.5]
        mujoco.mj_forward(m, d)
        length, vel, a = d.actuator_length[ids], d.actuator_velocity[ids], d.act[em.act_ids]
        lnorm, _ = em.fiber_state(length, vel)
        active = em.active_force(a, length, vel)
        passive = E.passive_fiber_force(lnorm, em.fmax, em.lmax, m.actuator_gainprm[ids, 7])
        # MuJoCo's actuator force is gain·act + bias, negative when pulling
        np.testing.assert_allclose(active + passive, -d.actuator_force[ids], rtol=1e-10, atol=1e-9)
        rate = em.rate(d.ctrl[ids], a, length, vel)
        assert np.isfinite(rate) and rate >= em.basal


def test_from_mujoco_without_muscles_raises():
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='j' type='hinge'/><geom size='0.1' mass='1'/></body>"
        "</worldbody><actuator><motor joint='j' ctrlrange='-1 1'/></actuator></mujoco>"
    )
    with pytest.raises(ValueError):
        E.MuscleEnergyModel.from_mujoco(m)


def test_gain_constant_matches_mujoco_enum():
    assert E._MJ_GAIN_MUSCLE == int(mujoco.mjtGain.mjGAIN_MUSCLE)


# ---------------------------------------------------------------------- cost of transport


def test_cost_of_transport_by_hand():
    rates = np.full(4, 3.2)  # W/kg, 4 samples 0.5 s apart → 3.2·4·0.5 = 6.4 J/kg
    assert E.cost_of_transport(rates, 0.5, 2.0) == pytest.approx(3.2)  # 6.4 / 2 m
    # net: (3.2 - 1.2)·2 s / 2 m = 2.0 J/kg/m ; custom basal 1.5: 1.7·2/2 = 1.7
    assert E.cost_of_transport(rates, 0.5, 2.0, net=True) == pytest.approx(2.0)
    assert E.cost_of_transport(rates, 0.5, 2.0, net=True, basal_rate=1.5) == pytest.approx(1.7)
    # batched episodes, summed over the last axis
    batch = np.array([[2.0, 4.0], [1.2, 1.2]])
    np.testing.assert_allclose(E.cost_of_transport(batch, 0.03, [0.06, 0.03]), [3.0, 2.4])


@pytest.mark.parametrize("distance", [0.0, -1.0, [1.0, 0.0]])
def test_cost_of_transport_rejects_nonpositive_distance(distance):
    with pytest.raises(ValueError):
        E.cost_of_transport(np.ones((2, 3)), 0.03, distance)


def test_measured_cost_of_transport_has_none_for_a_walk_that_did_not_move():
    rates = np.full(4, 3.2)
    assert E.measured_cost_of_transport(rates, 0.5, 2.0) == pytest.approx((3.2, 2.0))
    for distance in (0.0, 0.04, float("nan")):  # stood still (or no distance): no cost per metre
        assert all(np.isnan(E.measured_cost_of_transport(rates, 0.5, distance)))
    assert all(np.isnan(E.measured_cost_of_transport([3.2, np.inf], 0.5, 2.0)))  # a blown-up rate
    assert all(np.isnan(E.measured_cost_of_transport([], 0.5, 2.0)))
