"""The static model (Eq. 15) against its closed form evaluated leg by leg."""

import numpy as np
import pytest

from stewart_apc.dynamics.static import StaticModel
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.pose import rotation_matrix
from tests.data import PLATFORMS, spec_id

SCALE = np.array([0.03, 0.03, 0.03, 0.1, 0.1, 0.1])


@pytest.fixture(scope="module", params=PLATFORMS, ids=spec_id)
def platform(request):
    """The presets (m = 1) and the test platforms with two and three redundant legs."""
    return load_platform(request.param)


def static_closed_form(platform, pose, wrench):
    """``(a, B)`` of one pose: each leg hands the platform
    ``P_i = c_i (g - (g . s_i) s_i)``, ``c_i l_i = d m_l + (l_i - c_p) m_pst``, and its
    piston ``-m_pst g . s_i`` along the axis; ``J^T (f - p) = W`` is solved for legs 1-6."""
    g = platform.gravity
    R = rotation_matrix(pose[3:])
    force = -platform.platform_mass * g
    moment = -np.cross(R @ platform.platform_com, platform.platform_mass * g)
    rows, piston = [], []
    for A, b, leg in zip(
        platform.all_base_joints, platform.all_platform_joints, platform.leg_inertias(), strict=True
    ):
        Rb = R @ b
        l_s = pose[:3] + Rb - A
        l = np.linalg.norm(l_s)
        s = l_s / l
        c = (leg.cylinder_com * leg.cylinder_mass + (l - leg.piston_com) * leg.piston_mass) / l
        P = c * (g - (g @ s) * s)
        force = force - P
        moment = moment - np.cross(Rb, P)
        rows.append(np.r_[s, np.cross(Rb, s)])
        piston.append(-leg.piston_mass * (g @ s))
    r_e = R @ platform.interaction_point
    W = np.r_[force, moment] - np.r_[wrench[:3], wrench[3:] + np.cross(r_e, wrench[:3])]
    J, p = np.array(rows), np.array(piston)
    a = np.linalg.solve(J[:6].T, W + J[6:].T @ p[6:]) + p[:6]
    return a, -np.linalg.solve(J[:6].T, J[6:].T)


def test_static_model_is_the_closed_form_of_eq_15_on_random_batches(platform, rng):
    model = StaticModel(platform)
    for n in (1, 2, 17):
        poses = platform.home + rng.uniform(-1, 1, (n, 6)) * SCALE
        wrenches = rng.normal(size=(n, 6)) * [300, 300, 300, 30, 30, 30]
        ours = model.affine(poses, wrench=wrenches)
        for k in range(n):
            a, B = static_closed_form(platform, poses[k], wrenches[k])
            np.testing.assert_allclose(ours.a[k], a, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(ours.B[k], B, rtol=0, atol=1e-12)


def test_one_tick_is_one_sample_of_the_batch(platform, rng):
    model = StaticModel(platform)
    poses = platform.home + rng.uniform(-1, 1, (5, 6)) * SCALE
    wrenches = rng.normal(size=(5, 6)) * 100
    batch = model.affine(poses, wrench=wrenches)
    for k in range(5):
        tick = model.affine(poses[k], wrench=wrenches[k])
        np.testing.assert_array_equal(tick.a[0], batch.a[k])
        np.testing.assert_array_equal(tick.B[0], batch.B[k])


def test_one_wrench_serves_every_pose_and_none_is_no_wrench(platform, rng):
    model = StaticModel(platform)
    poses = platform.home + rng.uniform(-1, 1, (4, 6)) * SCALE
    wrench = rng.normal(size=6) * 100
    shared = model.affine(poses, wrench=wrench)
    repeated = model.affine(poses, wrench=np.tile(wrench, (4, 1)))
    np.testing.assert_array_equal(shared.a, repeated.a)
    np.testing.assert_array_equal(
        model.affine(poses).a, model.affine(poses, wrench=np.zeros((4, 6))).a
    )
