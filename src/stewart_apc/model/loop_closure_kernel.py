r"""The loop-closing tree state of the multibody, compiled: for a batch of platform
states, the configuration, velocity and acceleration of every joint of the Stewart tree
(Eqs. 4, 5, 14 and the universal-joint angles of :mod:`stewart_apc.model.leg_frames`).

Loops over samples and legs compiled by numba: a control tick is a batch of one, where
numpy would cost its call overhead rather than its arithmetic. The caller validates its
inputs (:func:`stewart_apc.model.kinematics.as_batch`); outputs and scratch are allocated
once per call, never per sample. Conventions as in :mod:`stewart_apc.model.kinematics`:
poses ``(x, y, z, rx, ry, rz)`` with ``R = Rz Ry Rx``, twists and accelerations of point o
in O, legs 1-6 first and the ``m`` redundant legs last.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from stewart_apc.arrays import FloatArray, IntArray
from stewart_apc.model.compiled_geometry import cross, dot, leg_unit, quaternion, rotate, rotation


@njit(cache=True)
def loop_closing_state(
    pose: FloatArray,
    twist: FloatArray,
    accel: FloatArray,
    base_joints: FloatArray,
    frames: FloatArray,
    platform_joints: FloatArray,
    leg_q: IntArray,
    leg_v: IntArray,
    platform_q: IntArray,
    platform_v: IntArray,
    nq: int,
    nv: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    r"""The tree state that closes every loop (Eqs. 4, 5, 14 and the universal-joint angles
    of :mod:`stewart_apc.model.leg_frames` with their first and second derivatives).

    Each leg's velocity and acceleration of :math:`B_i` give :math:`\dot l = s \cdot v_B`,
    :math:`\dot s = (v_B - \dot l s) / l`, :math:`\ddot l = s \cdot a_B + l |\dot s|^2`,
    :math:`\ddot s = (a_B - \ddot l s - 2 \dot l \dot s) / l`. With
    ``u = U^T s = (sin t2, -sin t1 cos t2, cos t1 cos t2)`` (``U`` the leg's ``frames``),
    ``t1 = atan2(-u_1, u_2)`` and ``t2 = atan2(u_0, cos t2)``, ``cos t2 = |(u_1, u_2)|``;
    their rates follow from ``U^T s'`` and ``U^T s''``. The free-flyer takes the pose, the
    local twist ``(R^T v, R^T omega)`` and its derivative ``(R^T a - omega_l x v_l,
    R^T alpha)``.

    ``leg_q``/``leg_v`` (n, 3) and ``platform_q`` (7,)/``platform_v`` (6,) place the leg
    joints ``(u1, u2, actuator)`` and the free-flyer in ``q`` (N, nq) and ``v``, ``a``
    (N, nv). Also returns ``R`` (N, 3, 3) and ``rows`` (N, n, 3, 6): row ``j`` of leg ``i``
    maps the platform twist to the rate of joint ``j``, the actuator rows being those of
    the leg Jacobian (Eq. 5). Leg rates and accelerations are those of
    :func:`stewart_apc.model.kinematics.leg_motion`, the reference, per leg and sample.
    """
    N, n = pose.shape[0], base_joints.shape[0]
    q = np.zeros((N, nq))
    v = np.zeros((N, nv))
    a = np.zeros((N, nv))
    R = np.empty((N, 3, 3))
    rows = np.empty((N, n, 3, 6))
    Rb = np.empty(3)
    w_Rb = np.empty(3)
    vB = np.empty(3)
    aB = np.empty(3)
    sd = np.empty(3)
    sdd = np.empty(3)
    work = np.empty(3)
    u = np.empty((3, 3))  # rows U^T s, U^T s', U^T s''
    local = np.empty((4, 3))  # R^T (v, omega, a, alpha)
    for k in range(N):
        Rk = R[k]
        rotation(pose[k, 3], pose[k, 4], pose[k, 5], Rk)
        omega, alpha = twist[k, 3:], accel[k, 3:]
        for i in range(n):
            s = rows[k, i, 2, :3]  # the actuator's row of G is s_i
            rotate(Rk, platform_joints[i], Rb)
            l = leg_unit(pose[k], Rb, base_joints[i], s)  # Eq. 4
            # v_B = v + omega x R b, a_B = a + alpha x R b + omega x (omega x R b)
            cross(omega, Rb, w_Rb)
            cross(alpha, Rb, aB)
            cross(omega, w_Rb, work)
            for j in range(3):
                vB[j] = twist[k, j] + w_Rb[j]
                aB[j] += accel[k, j] + work[j]
            ld = dot(s, vB)  # Eq. 5
            for j in range(3):
                sd[j] = (vB[j] - ld * s[j]) / l
            ldd = dot(s, aB) + l * dot(sd, sd)  # Eq. 14
            for j in range(3):
                sdd[j] = (aB[j] - ldd * s[j] - 2.0 * ld * sd[j]) / l

            U = frames[i]
            for j in range(3):
                u[0, j] = dot(U[:, j], s)
                u[1, j] = dot(U[:, j], sd)
                u[2, j] = dot(U[:, j], sdd)
            # (u_2 - i u_1) = cos t2 e^{i t1}: t1 is its argument, its rates Im(z'/z) and
            # Im(z''/z - (z'/z)^2)
            c2_sq = u[0, 1] ** 2 + u[0, 2] ** 2
            c2 = math.sqrt(c2_sq)
            t1d = (u[0, 1] * u[1, 2] - u[0, 2] * u[1, 1]) / c2_sq
            t1d_re = (u[0, 1] * u[1, 1] + u[0, 2] * u[1, 2]) / c2_sq
            t1dd = (u[0, 1] * u[2, 2] - u[0, 2] * u[2, 1]) / c2_sq - 2.0 * t1d_re * t1d
            # sin t2 = u_0 differentiated twice
            t2d = u[1, 0] / c2
            t2dd = (u[2, 0] + u[0, 0] * t2d * t2d) / c2
            q[k, leg_q[i, 0]] = math.atan2(-u[0, 1], u[0, 2])
            q[k, leg_q[i, 1]] = math.atan2(u[0, 0], c2)
            q[k, leg_q[i, 2]] = l
            u1, u2, actuator = leg_v[i, 0], leg_v[i, 1], leg_v[i, 2]
            v[k, u1], v[k, u2], v[k, actuator] = t1d, t2d, ld
            a[k, u1], a[k, u2], a[k, actuator] = t1dd, t2dd, ldd

            # rows of G: d(t1, t2)/ds = ((u_1 z_U - u_2 y_U) / cos^2 t2, x_U / cos t2), their
            # parts normal to s over l (the first already is normal); angular halves R b x
            for j in range(3):
                rows[k, i, 0, j] = (u[0, 1] * U[j, 2] - u[0, 2] * U[j, 1]) / (c2_sq * l)
                rows[k, i, 1, j] = (U[j, 0] - u[0, 0] * s[j]) / (c2 * l)
            for r in range(3):
                cross(Rb, rows[k, i, r, :3], rows[k, i, r, 3:])

        for j in range(3):
            q[k, platform_q[j]] = pose[k, j]
        quaternion(pose[k, 3], pose[k, 4], pose[k, 5], q[k], platform_q[3:])
        for j in range(3):
            local[0, j] = dot(Rk[:, j], twist[k, :3])
            local[1, j] = dot(Rk[:, j], omega)
            local[2, j] = dot(Rk[:, j], accel[k, :3])
            local[3, j] = dot(Rk[:, j], alpha)
        cross(local[1], local[0], work)
        for j in range(3):
            v[k, platform_v[j]] = local[0, j]
            v[k, platform_v[3 + j]] = local[1, j]
            a[k, platform_v[j]] = local[2, j] - work[j]
            a[k, platform_v[3 + j]] = local[3, j]
    return q, v, a, R, rows
