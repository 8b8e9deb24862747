r"""The static model's kernel (Eq. 15), compiled: gravity of the platform, the legs and the
pistons and the external wrench, balanced by the legs' axial forces and split into
``a + B f_r`` for a batch of poses.

A control tick is a batch of one, and at that size numpy costs its call overhead, not its
arithmetic; so the model is written once, as loops over samples and legs compiled by
numba, and serves the tick and the batch alike. The caller validates its inputs
(:func:`stewart_apc.model.kinematics.as_batch`); outputs and scratch are allocated once per
call, never per sample. Conventions as in :mod:`stewart_apc.model.kinematics`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics.affine_kernel import split_affine
from stewart_apc.model.compiled_geometry import (
    cross,
    dot,
    leg_unit,
    rotate,
    rotation,
    subtract_wrench_at_origin,
)


@njit(cache=True)
def static_affine(
    pose: FloatArray,
    wrench: FloatArray,
    base_joints: FloatArray,
    platform_joints: FloatArray,
    moment_const: FloatArray,
    piston_mass: FloatArray,
    platform_mass: float,
    platform_moment: FloatArray,
    gravity: FloatArray,
    interaction_point: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r"""Eq. 15, ``f_{1..6} = a + B f_r``, for poses and external wrenches ``(N, 6)``.

    Leg ``i`` (Eq. 4: :math:`l_i s_i = t + R b_i - A_i`) hands the platform
    :math:`P_i = c_i (g - (g \cdot s_i) s_i)` at :math:`B_i`, where
    :math:`c_i l_i = d\, m_l + (l_i - c_p) m_{pst}` is its first moment about :math:`A_i`
    (``moment_const`` holds :math:`d\, m_l - c_p m_{pst}`), and its piston adds
    :math:`-m_{pst}\, g \cdot s_i` to the actuator force. The legs' axial forces balance

    .. math:: W = -\Big(m g + \sum_i P_i,\; R (m c) \times g + \sum_i R b_i \times P_i\Big)
              - \big(F_e,\; M_e + R r_e \times F_e\big),

    ``platform_moment`` being :math:`m c`, split into ``a`` (N, 6) and ``B`` (N, 6, m) by
    :func:`stewart_apc.dynamics.affine_kernel.split_affine`.

    :implements: Eq. 15
    """
    N, n = pose.shape[0], base_joints.shape[0]
    a = np.empty((N, 6))
    B = np.empty((N, 6, n - 6))
    R = np.empty((3, 3))
    J = np.empty((n, 6))
    W = np.empty(6)
    piston = np.empty(n)
    Rb = np.empty(3)
    P = np.empty(3)
    arm = np.empty(3)
    A = np.empty((6, 6))
    X = np.empty((6, n - 5))
    for k in range(N):
        rotation(pose[k, 3], pose[k, 4], pose[k, 5], R)
        W[:] = 0.0
        for i in range(n):
            rotate(R, platform_joints[i], Rb)
            # row i of the leg Jacobian (Eq. 5): [s_i, R b_i x s_i]
            l = leg_unit(pose[k], Rb, base_joints[i], J[i, :3])
            cross(Rb, J[i, :3], J[i, 3:])
            g_axial = dot(gravity, J[i, :3])
            carried = moment_const[i] / l + piston_mass[i]
            for j in range(3):
                P[j] = carried * (gravity[j] - g_axial * J[i, j])
            cross(Rb, P, arm)
            for j in range(3):
                W[j] -= P[j]
                W[3 + j] -= arm[j]
            piston[i] = -piston_mass[i] * g_axial
        # the platform's own weight, hung at R c
        rotate(R, platform_moment, arm)
        cross(arm, gravity, P)
        for j in range(3):
            W[j] -= platform_mass * gravity[j]
            W[3 + j] -= P[j]
        subtract_wrench_at_origin(R, interaction_point, wrench[k], W)
        split_affine(J, W, piston, A, X, a[k], B[k])
    return a, B
