"""The MJCF twin: Pinocchio's MJCF loader gives the same closed-chain inverse dynamics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from stewart_apc.dynamics.affine import affine_from_platform_wrench
from stewart_apc.dynamics.rigid import RigidModel, platform_force
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.model.mjcf import write_mjcf
from stewart_apc.model.multibody import chain_state
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.pose import rotation_matrix
from stewart_apc.model.presets import URDF_DIR
from tests.data import PLATFORMS, PRESETS, spec_id


@pytest.fixture(scope="module", params=PLATFORMS, ids=spec_id)
def twin(request, tmp_path_factory):
    """A preset's committed MJCF, or the generator's for a test platform."""
    platform = load_platform(request.param)
    path = URDF_DIR / f"{request.param}.xml"
    if request.param not in PRESETS:
        path = tmp_path_factory.mktemp("mjcf") / f"{platform.name}.xml"
        path.write_text(write_mjcf(platform))
    model, constraints = pin.buildModelAndLegacyConstraintsFromMJCF(str(path))
    model.gravity = pin.Motion(platform.gravity, np.zeros(3))
    return platform, RigidModel(platform), model, constraints, str(path)


def _to_mjcf(platform, urdf_multibody, model, q, v, a):
    """The URDF tree state in the MJCF model's coordinates (same joint names; the MJCF reads
    zero in the home pose)."""
    legs = urdf_multibody.legs
    home = leg_geometry(platform, platform.home).lengths[0]
    qm, vm, am = pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv)
    for k in range(len(home)):
        for j, joint in enumerate(("u1", "u2", "actuator")):
            jid = model.getJointId(f"leg{k + 1}_{joint}")
            offset = home[k] if joint == "actuator" else 0.0
            qm[model.idx_qs[jid]] = q[legs.leg_q[k, j]] - offset
            vm[model.idx_vs[jid]] = v[legs.leg_v[k, j]]
            am[model.idx_vs[jid]] = a[legs.leg_v[k, j]]
    jid = model.getJointId("platform_free")
    pose = pin.XYZQUATToSE3(q[legs.platform_q])
    relative = model.jointPlacements[jid].actInv(pose)
    qm[model.idx_qs[jid] : model.idx_qs[jid] + 7] = pin.SE3ToXYZQUAT(relative)
    vm[model.idx_vs[jid] : model.idx_vs[jid] + 6] = v[legs.platform_v]
    am[model.idx_vs[jid] : model.idx_vs[jid] + 6] = a[legs.platform_v]
    return qm, vm, am


def _to_urdf_order(urdf_multibody, model, tau_m):
    legs = urdf_multibody.legs
    tau = np.zeros(urdf_multibody.model.nv)
    for k in range(len(legs.leg_v)):
        for j, joint in enumerate(("u1", "u2", "actuator")):
            tau[legs.leg_v[k, j]] = tau_m[model.idx_vs[model.getJointId(f"leg{k + 1}_{joint}")]]
    jid = model.getJointId("platform_free")
    tau[legs.platform_v] = tau_m[model.idx_vs[jid] : model.idx_vs[jid] + 6]
    return tau


@pytest.mark.parametrize("name", PRESETS)
def test_committed_mjcf_is_what_the_generator_writes(name):
    assert (URDF_DIR / f"{name}.xml").read_text() == write_mjcf(load_platform(name))


def test_mjcf_loads_the_same_tree_with_one_point_anchor_per_leg(twin):
    _, rigid, model, constraints, path = twin
    urdf = rigid.multibody.model
    assert (model.nq, model.nv) == (urdf.nq, urdf.nv)
    assert {model.names[j] for j in range(model.njoints)} == {
        urdf.names[j] for j in range(urdf.njoints)
    }
    n = len(rigid.platform.all_base_joints)
    assert len(constraints) == n
    assert all(c.type == pin.ContactType.CONTACT_3D for c in constraints)
    _, anchors, frames = pin.buildModelAndConstraintsFromMJCF(path)
    assert (len(anchors), len(frames)) == (n, 0)
    masses = sorted(model.inertias[j].mass for j in range(1, model.njoints))
    assert masses == sorted(urdf.inertias[j].mass for j in range(1, urdf.njoints))


def test_mjcf_inverse_dynamics_equals_the_urdf_rigid_model(twin):
    platform, rigid, model, constraints, _ = twin
    data = model.createData()
    rng = np.random.default_rng(11)
    for _ in range(10):
        pose = platform.home + rng.uniform(-1, 1, 6) * [0.03, 0.03, 0.03, 0.08, 0.08, 0.08]
        twist = rng.normal(size=6) * [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]
        accel = rng.normal(size=6) * 2.0
        wrench = rng.normal(size=6) * 200.0
        state = chain_state(rigid.multibody, pose, twist, accel)
        qm, vm, am = _to_mjcf(platform, rigid.multibody, model, state.q[0], state.v[0], state.a[0])
        # the MJCF's own connect constraints hold in that state
        pin.forwardKinematics(model, data, qm, vm, am)
        cdatas = [c.createData() for c in constraints]
        for c, cd in zip(constraints, cdatas, strict=True):
            c.calc(model, data, cd)
            assert np.linalg.norm(cd.c1Mc2.translation) < 1e-12
        tau = _to_urdf_order(rigid.multibody, model, pin.rnea(model, data, qm, vm, am))
        legs = rigid.multibody.legs
        W = platform_force(state, tau[None], legs.leg_v, legs.platform_v[:3], legs.platform_v[3:])
        r_e = rotation_matrix(pose[3:]) @ platform.interaction_point
        W[0] -= np.concatenate([wrench[:3], wrench[3:] + np.cross(r_e, wrench[:3])])
        mjcf = affine_from_platform_wrench(state.rows[:, :, 2, :], W)
        urdf = rigid.affine(pose, twist, accel, wrench)
        assert np.abs(mjcf.a - urdf.a).max() <= 1e-9 * np.abs(urdf.a).max()
        np.testing.assert_allclose(mjcf.B, urdf.B, rtol=0, atol=1e-12)
