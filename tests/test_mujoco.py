r"""MuJoCo, an independent engine, against the ``static`` and ``rigid`` dynamics models.

The MJCF twin is loaded in MuJoCo, and everything on MuJoCo's side comes from MuJoCo: the
closed-chain state from the ``connect`` residuals and Jacobian (``efc_pos``, ``efc_J``) and
``mj_jacDot``, the inverse dynamics from ``mj_rne``, the external wrench's generalised force
from ``mj_applyFT``. The loops are closed rigidly here, not by MuJoCo's soft constraint
solver: with the leg forces :math:`f` on the slides and the connect forces :math:`\lambda`,

.. math:: \tau_{\mathrm{rne}}(q, \dot q, \ddot q) - \tau_e = S_6^T f_{1..6} + S_r^T f_r
          + J_c^T \lambda

is nv = 6 + 3(6+m) equations in the 6 + 3(6+m) unknowns :math:`(f_{1..6}, \lambda)` once the
redundant preload :math:`f_r` is given: solved with :math:`f_r = 0` it gives ``a``, with the
right-hand side :math:`-S_r^T` it gives ``B``.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stewart_apc.dynamics import make_model
from stewart_apc.model.mjcf import BALLAST, write_mjcf
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.pose import rotation_matrix
from stewart_apc.model.presets import URDF_DIR
from stewart_apc.model.trajectories import LoadCase, platform_trajectory
from tests.data import PLATFORMS, PRESETS, spec_id

RTOL = 1e-9
SPREAD = np.array([0.03, 0.03, 0.03, 0.08, 0.08, 0.08])  # m, rad about home


class MujocoChain:
    """The twin in MuJoCo with its loops closed for a prescribed platform motion: a preset's
    committed MJCF, or the generator's for a test platform."""

    def __init__(self, platform):
        self.platform = platform
        if platform.name in PRESETS:
            self.model = mujoco.MjModel.from_xml_path(str(URDF_DIR / f"{platform.name}.xml"))
        else:
            self.model = mujoco.MjModel.from_xml_string(write_mjcf(platform))
        self.model.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.n_legs = m.neq
        self.platform_body = m.body("platform").id
        free = m.joint("platform_free")
        self.platform_q = free.qposadr[0]
        self.platform_v = np.arange(free.dofadr[0], free.dofadr[0] + 6)
        joints = [
            [m.joint(f"leg{k + 1}_{j}") for j in ("u1", "u2", "actuator")]
            for k in range(self.n_legs)
        ]
        # hinges and slides: one coordinate and one velocity each
        self.leg_q = np.array([[j.qposadr[0] for j in leg] for leg in joints]).ravel()
        self.leg_v = np.array([[j.dofadr[0] for j in leg] for leg in joints])
        self.slides = np.zeros((m.nv, self.n_legs))
        self.slides[self.leg_v[:, 2], np.arange(self.n_legs)] = 1.0

    def connects(self) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's residuals (3(6+m),) and Jacobian (3(6+m), nv) of the connect equalities."""
        m, d = self.model, self.data
        mujoco.mj_fwdPosition(m, d)
        rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        return d.efc_pos[rows].copy(), d.efc_J.reshape(d.nefc, m.nv)[rows].copy()

    def anchor_points(self) -> np.ndarray:
        """(6+m, 2, 3): each connect's point on the piston and on the platform, in O."""
        m, d = self.model, self.data
        return np.array(
            [
                [
                    d.xpos[body]
                    + d.xmat[body].reshape(3, 3) @ m.eq_data[k, 3 * side : 3 * side + 3]
                    for side, body in enumerate((m.eq_obj1id[k], m.eq_obj2id[k]))
                ]
                for k in range(self.n_legs)
            ]
        )

    def close_loops(self, pose, twist, accel) -> np.ndarray:
        """Set qpos, qvel and qacc so that every connect holds with the platform at ``pose``
        moving with ``twist`` and ``accel`` (of o, in O); returns the connect Jacobian."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        R = rotation_matrix(pose[3:])
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, R.ravel())
        d.qpos[self.platform_q : self.platform_q + 3] = pose[:3]
        d.qpos[self.platform_q + 3 : self.platform_q + 7] = quat
        legs, P = self.leg_v.ravel(), self.platform_v
        for _ in range(30):
            residual, J = self.connects()
            if np.abs(residual).max() < 1e-14:
                break
            d.qpos[self.leg_q] -= np.linalg.solve(J[:, legs], residual)
        residual, J = self.connects()
        assert np.abs(residual).max() < 1e-12
        # MuJoCo's free joint: linear velocity in O, angular velocity in the body frame
        d.qvel[P] = np.concatenate([twist[:3], R.T @ twist[3:]])
        d.qvel[legs] = np.linalg.solve(J[:, legs], -J[:, P] @ d.qvel[P])
        mujoco.mj_fwdVelocity(m, d)
        Jdot = np.zeros_like(J)
        jac = np.zeros((3, m.nv))
        for k, points in enumerate(self.anchor_points()):
            for sign, body, point in zip(
                (1, -1), (m.eq_obj1id[k], m.eq_obj2id[k]), points, strict=True
            ):
                mujoco.mj_jacDot(m, d, jac, None, point, body)
                Jdot[3 * k : 3 * k + 3] += sign * jac
        d.qacc[P] = np.concatenate([accel[:3], R.T @ accel[3:]])
        d.qacc[legs] = np.linalg.solve(J[:, legs], -J[:, P] @ d.qacc[P] - Jdot @ d.qvel)
        return J

    def leg_forces(self, pose, twist, accel, wrench) -> tuple[np.ndarray, np.ndarray]:
        """``(a, B)`` of legs 1-6 from MuJoCo's inverse dynamics, loops closed rigidly; the
        external wrench (force, moment in O) acts at the interaction point."""
        m, d = self.model, self.data
        J = self.close_loops(pose, twist, accel)
        tau = np.zeros(m.nv)
        mujoco.mj_rne(m, d, 1, tau)
        body = self.platform_body
        point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ self.platform.interaction_point
        tau_e = np.zeros(m.nv)
        mujoco.mj_applyFT(m, d, wrench[:3].copy(), wrench[3:].copy(), point, body, tau_e)
        unknowns = np.hstack([self.slides[:, :6], J.T])
        solution = np.linalg.solve(unknowns, np.column_stack([tau - tau_e, -self.slides[:, 6:]]))
        return solution[:6, 0], solution[:6, 1:]


@pytest.fixture(scope="module", params=PLATFORMS, ids=spec_id)
def twin(request):
    platform = load_platform(request.param)
    return MujocoChain(platform), make_model("static", platform), make_model("rigid", platform)


def _assert_close(mujoco_side, model_side):
    scale = np.abs(mujoco_side).max()
    assert np.abs(model_side - mujoco_side).max() <= RTOL * scale


def _sine_motion(platform, axis, frequency, samples=16):
    """One cycle of a sine on ``axis`` (0-5: tx ty tz rx ry rz; 10 mm or 5 deg) of the
    interaction point, the rotations about it."""
    case = LoadCase("sine", axis, 0.01 if axis < 3 else np.radians(5.0), frequency, 1.0)
    return platform_trajectory(platform, case, np.arange(samples) / (samples * frequency))


def test_mujoco_loads_the_twin_with_the_description_masses_and_one_connect_per_leg(twin):
    chain, _, _ = twin
    m, platform = chain.model, chain.platform
    n = len(platform.all_base_joints)
    assert (m.nq, m.nv, m.neq) == (7 + 3 * n, 6 + 3 * n, n)
    assert all(m.eq_type == mujoco.mjtEq.mjEQ_CONNECT)
    # the free joint's body hangs from the world (the static base is fused into it)
    assert m.body_parentid[chain.platform_body] == 0
    body = chain.platform_body
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[body])
    R = R.reshape(3, 3)
    assert m.body_mass[body] == platform.platform_mass
    np.testing.assert_allclose(m.body_ipos[body], platform.platform_com, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        R @ np.diag(m.body_inertia[body]) @ R.T, platform.platform_inertia, rtol=0, atol=1e-15
    )
    for k, leg in enumerate(platform.leg_inertias()):
        name = f"leg{k + 1}"
        assert m.body(f"{name}_cross").mass[0] == BALLAST
        assert m.body(f"{name}_cylinder").mass[0] == leg.cylinder_mass
        assert m.body(f"{name}_piston").mass[0] == leg.piston_mass
    # at home the crosses sit on A_k, and each connect's anchor on the platform is b_k
    mujoco.mj_kinematics(m, chain.data)
    crosses = [m.body(f"leg{k + 1}_cross").id for k in range(n)]
    np.testing.assert_allclose(
        chain.data.xpos[crosses], platform.all_base_joints, rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(m.eq_data[:, 3:6], platform.all_platform_joints, rtol=0, atol=1e-15)


def test_closed_loops_put_every_piston_tip_on_its_platform_joint(twin):
    chain, _, _ = twin
    platform = chain.platform
    rng = np.random.default_rng(3)
    for _ in range(10):
        pose = platform.home + rng.uniform(-1, 1, 6) * SPREAD
        J = chain.close_loops(pose, rng.normal(size=6), rng.normal(size=6))
        points = chain.anchor_points()
        B = pose[:3] + platform.all_platform_joints @ rotation_matrix(pose[3:]).T
        np.testing.assert_allclose(points[:, 0], B, rtol=0, atol=1e-13)
        np.testing.assert_allclose(points[:, 1], B, rtol=0, atol=1e-13)
        # the connect rows are the difference of the two points' Jacobians
        m, d = chain.model, chain.data
        jac1, jac2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for k in range(chain.n_legs):
            mujoco.mj_jac(m, d, jac1, None, points[k, 0], m.eq_obj1id[k])
            mujoco.mj_jac(m, d, jac2, None, points[k, 1], m.eq_obj2id[k])
            np.testing.assert_allclose(J[3 * k : 3 * k + 3], jac1 - jac2, rtol=0, atol=1e-14)
        assert np.abs(J @ d.qvel).max() < 1e-12


def test_static_model_matches_mujoco_statics_at_random_poses(twin):
    chain, static, _ = twin
    platform = chain.platform
    rng = np.random.default_rng(5)
    zero = np.zeros(6)
    for _ in range(12):
        pose = platform.home + rng.uniform(-1, 1, 6) * SPREAD
        for wrench in (zero, rng.normal(size=6) * 200.0, rng.normal(size=6) * 2000.0):
            a, B = chain.leg_forces(pose, zero, zero, wrench)
            model = static.affine(pose, wrench=wrench)
            _assert_close(a, model.a[0])
            _assert_close(B, model.B[0])


def test_rigid_model_matches_mujoco_inverse_dynamics_at_random_states(twin):
    chain, _, rigid = twin
    platform = chain.platform
    rng = np.random.default_rng(7)
    for _ in range(20):
        pose = platform.home + rng.uniform(-1, 1, 6) * SPREAD
        twist = rng.normal(size=6) * [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]
        accel = rng.normal(size=6) * [5.0, 5.0, 5.0, 20.0, 20.0, 20.0]
        wrench = rng.normal(size=6) * 200.0
        a, B = chain.leg_forces(pose, twist, accel, wrench)
        model = rigid.affine(pose, twist, accel, wrench)
        _assert_close(a, model.a[0])
        _assert_close(B, model.B[0])


@pytest.mark.parametrize("frequency", [1.0, 5.0])
@pytest.mark.parametrize("axis", range(6))
def test_rigid_model_matches_mujoco_along_sines_on_every_axis(twin, axis, frequency):
    chain, _, rigid = twin
    poses, twists, accels = _sine_motion(chain.platform, axis, frequency)
    model = rigid.affine(poses, twists, accels, np.zeros_like(poses))
    for k in range(len(poses)):
        a, B = chain.leg_forces(poses[k], twists[k], accels[k], np.zeros(6))
        _assert_close(a, model.a[k])
        _assert_close(B, model.B[k])


@pytest.mark.parametrize("axis", range(6))
def test_static_model_misses_the_inertia_mujoco_sees_at_5_hz(twin, axis):
    chain, static, _ = twin
    poses, twists, accels = _sine_motion(chain.platform, axis, 5.0)
    model = static.affine(poses, twists, accels, np.zeros_like(poses))
    gap = max(
        np.abs(chain.leg_forces(p, v, a, np.zeros(6))[0] - model.a[k]).max()
        / np.abs(model.a[k]).max()
        for k, (p, v, a) in enumerate(zip(poses, twists, accels, strict=True))
    )
    assert gap > 1e-2
