"""The generated URDF, its loop closures, and the loop-closing tree state."""

from __future__ import annotations

from importlib.metadata import distribution

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_apc.errors import InputError
from stewart_apc.model.kinematics import leg_geometry, leg_motion
from stewart_apc.model.multibody import load_multibody, tree_state
from stewart_apc.model.platform_files import load_platform, platform_from_urdf
from stewart_apc.model.presets import URDF_DIR
from stewart_apc.model.urdf import write_urdf
from tests.data import PLATFORMS, PRESETS, THREE_LEGS, TWO_UPPER, spec_id

ROBOTS = distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots"
)


@pytest.fixture(scope="module", params=PLATFORMS, ids=spec_id)
def platform(request):
    return load_platform(request.param)


@pytest.fixture(scope="module")
def multibody(platform):
    return load_multibody(write_urdf(platform))


def _state(platform, seed):
    rng = np.random.default_rng(seed)
    pose = platform.home + rng.uniform(-1, 1, 6) * [0.03, 0.03, 0.03, 0.08, 0.08, 0.08]
    return pose, rng.normal(size=6) * [0.2, 0.2, 0.2, 0.5, 0.5, 0.5], rng.normal(size=6) * 2


@pytest.mark.parametrize("name", PRESETS)
def test_committed_urdf_is_what_the_generator_writes(name):
    assert (URDF_DIR / f"{name}.urdf").read_text() == write_urdf(load_platform(name))


def test_generator_is_deterministic(platform):
    assert write_urdf(platform) == write_urdf(load_platform(platform.source))


@pytest.mark.parametrize("name", PRESETS)
def test_yourdfpy_loads_and_validates_the_committed_file(name):
    robot = yourdfpy.URDF.load(str(URDF_DIR / f"{name}.urdf"), build_scene_graph=False)
    assert robot.validate()
    # 6 free-flyer coordinates and (u1, u2, actuator) for each of the seven legs
    assert robot.num_dofs == 6 + 3 * 7
    assert {"base", "platform", "leg7_piston"} <= set(robot.link_map)


@pytest.mark.parametrize("spec", [TWO_UPPER, THREE_LEGS], ids=spec_id)
def test_urdf_of_several_redundant_legs_validates_and_rebuilds_its_platform(spec, tmp_path):
    platform = load_platform(spec)
    path = tmp_path / f"{platform.name}.urdf"
    path.write_text(write_urdf(platform))
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=False)
    assert robot.validate()
    n = 6 + platform.n_redundant
    assert robot.num_dofs == 6 + 3 * n
    assert f"leg{n}_piston" in robot.link_map and f"leg{n + 1}_piston" not in robot.link_map
    assert load_platform(str(path)).to_toml_dict() == platform.to_toml_dict()


@pytest.mark.parametrize("name", PRESETS)
def test_urdf_rebuilds_the_platform_it_was_written_from(name):
    platform = load_platform(str(URDF_DIR / f"{name}.urdf"))
    assert platform.to_toml_dict() == load_platform(name).to_toml_dict()
    assert platform.source.endswith(f"{name}.urdf")


def test_pinocchio_tree_has_the_loop_convention(platform, multibody):
    model = multibody.model
    n = len(platform.all_base_joints)
    assert (model.nq, model.nv) == (7 + 3 * n, 6 + 3 * n)
    assert [c.name for c in multibody.closures] == [f"leg{k}" for k in range(1, n + 1)]
    legs = multibody.legs
    for k in range(n):
        for j, joint in enumerate(("u1", "u2", "actuator")):
            jid = model.getJointId(f"leg{k + 1}_{joint}")
            assert legs.leg_q[k, j] == model.idx_qs[jid]
            assert legs.leg_v[k, j] == model.idx_vs[jid]
    np.testing.assert_allclose(legs.base_joints, platform.all_base_joints, atol=1e-15)
    np.testing.assert_allclose(legs.platform_joints, platform.all_platform_joints, atol=1e-15)
    assert multibody.platform.to_toml_dict() == platform.to_toml_dict()


def test_massless_legs_give_a_tree_of_massless_leg_bodies(platform):
    multibody = load_multibody(write_urdf(platform.with_massless_legs()))
    model = multibody.model
    total = sum(model.inertias[j].mass for j in range(1, model.njoints))
    assert total == pytest.approx(platform.platform_mass)
    forward = multibody.forward_model()
    assert min(forward.inertias[j].mass for j in range(1, forward.njoints)) > 0.0


@pytest.mark.parametrize(
    "path",
    [
        "panda_description/urdf/panda.urdf",
        "z1_description/urdf/z1.urdf",
        "anymal_c_simple_description/urdf/anymal.urdf",
    ],
)
def test_urdf_without_loop_closures_loads_as_an_open_chain(path):
    multibody = load_multibody(ROBOTS / path)
    reference = pin.buildModelFromUrdf(str(ROBOTS / path))
    assert multibody.closures == ()
    assert multibody.legs is None and multibody.platform is None
    assert (multibody.model.nq, multibody.model.nv) == (reference.nq, reference.nv)
    q = pin.neutral(multibody.model)
    np.testing.assert_allclose(
        pin.rnea(
            multibody.model,
            multibody.model.createData(),
            q,
            0 * q[: reference.nv],
            0 * q[: reference.nv],
        ),
        pin.rnea(
            reference, reference.createData(), q, 0 * q[: reference.nv], 0 * q[: reference.nv]
        ),
    )
    with pytest.raises(InputError, match="not a Stewart tree"):
        tree_state(multibody, np.zeros(6), np.zeros(6), np.zeros(6))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<robot name='x'><link name='a'", "malformed XML"),
        ("<robt name='x'/>", "expected <robot>"),
        (
            "<robot name='x'><link name='a'/><loop_closure name='c' link1='a' link2='zz'/></robot>",
            r"loop_closure\[c\].link2",
        ),
        (
            "<robot name='x'><link name='a'/><loop_closure name='c' link1='a' point1='1 2'"
            " link2='a'/></robot>",
            r"loop_closure\[c\].point1",
        ),
        (
            "<robot name='x'><link name='a'/><stewart_apc>name = </stewart_apc></robot>",
            "malformed TOML",
        ),
    ],
)
def test_malformed_urdf_gives_one_input_error_naming_the_problem(text, match):
    with pytest.raises(InputError, match=match):
        load_multibody(text)


def test_urdf_without_description_cannot_be_a_platform(tmp_path):
    path = tmp_path / "plain.urdf"
    path.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(InputError, match="no <stewart_apc>"):
        platform_from_urdf(path)
    with pytest.raises(InputError, match="no such file"):
        load_platform(str(tmp_path / "missing.urdf"))


def _point_kinematics(data, joint, placement):
    """World position, velocity and classical acceleration of a point on a joint."""
    oMi, v, a = data.oMi[joint], data.v[joint], data.a[joint]
    p = placement.translation
    vel = v.linear + np.cross(v.angular, p)
    acc = a.linear + np.cross(a.angular, p) + np.cross(v.angular, vel)
    return oMi.act(p), oMi.rotation @ vel, oMi.rotation @ acc


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_tree_state_closes_every_loop_in_position_velocity_and_acceleration(seed):
    for name in PLATFORMS:
        platform = load_platform(name)
        multibody = _MULTIBODIES[name]
        pose, twist, accel = _state(platform, seed)
        q, v, a = (x[0] for x in tree_state(multibody, pose, twist, accel))
        model = multibody.model
        data = model.createData()
        pin.forwardKinematics(model, data, q, v, a)
        for c in multibody.closures:
            p1, v1, a1 = _point_kinematics(data, c.joint1, c.placement1)
            p2, v2, a2 = _point_kinematics(data, c.joint2, c.placement2)
            assert np.linalg.norm(p1 - p2) < 1e-12
            assert np.linalg.norm(v1 - v2) < 1e-12
            assert np.linalg.norm(a1 - a2) < 1e-11
        # the same through Pinocchio's constraint Jacobian (calc refreshes it first)
        cmodels = multibody.constraint_models()
        cdatas = pin.StdVec_RigidConstraintData()
        for cm in cmodels:
            cdatas.append(cm.createData())
        pin.computeJointJacobians(model, data, q)
        for cm, cd in zip(cmodels, cdatas, strict=True):
            cm.calc(model, data, cd)
        assert np.abs(pin.getConstraintsJacobian(model, data, cmodels, cdatas) @ v).max() < 1e-12


_MULTIBODIES = {name: load_multibody(write_urdf(load_platform(name))) for name in PLATFORMS}


def test_tree_state_agrees_with_leg_kinematics(platform, multibody):
    pose, twist, accel = _state(platform, 7)
    q, v, a = (x[0] for x in tree_state(multibody, pose, twist, accel))
    geo = leg_geometry(platform, pose)
    motion = leg_motion(geo, twist, accel)
    legs = multibody.legs
    np.testing.assert_allclose(q[legs.leg_q[:, 2]], geo.lengths[0], atol=1e-14)
    np.testing.assert_allclose(v[legs.leg_v[:, 2]], motion.rates[0], atol=1e-13)
    np.testing.assert_allclose(a[legs.leg_v[:, 2]], motion.accelerations[0], atol=1e-12)
    # the cylinder's angular velocity normal to its axis is Eq. 6's omega_i
    model = multibody.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v)
    for k in range(len(platform.all_base_joints)):
        jid = int(model.parents[model.getJointId(f"leg{k + 1}_actuator")])
        w = data.oMi[jid].rotation @ data.v[jid].angular
        s = geo.units[0, k]
        np.testing.assert_allclose(w - (w @ s) * s, motion.omega[0, k], atol=1e-13)
    # the platform's free-flyer placement is the pose
    M = data.oMi[legs.platform_joint]
    np.testing.assert_allclose(M.translation, pose[:3], atol=1e-15)
    np.testing.assert_allclose(M.rotation, geo.R[0], atol=1e-15)


def test_tree_state_of_a_batch_is_the_batch_of_tree_states(platform, multibody):
    states = [_state(platform, seed) for seed in range(4)]
    batch = tree_state(multibody, *(np.array(x) for x in zip(*states, strict=True)))
    for n, state in enumerate(states):
        for whole, one in zip(batch, tree_state(multibody, *state), strict=True):
            np.testing.assert_array_equal(whole[n], one[0])
