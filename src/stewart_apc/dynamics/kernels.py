r"""Compiled kernels of the dynamics hot paths: the static model (Eq. 15), the loop-closing
tree state of the multibody and the projection of the tree's forces onto the platform.

A control tick is a batch of one, and at that size numpy costs its call overhead, not its
arithmetic; so each computation is written once, as loops over samples and legs compiled
by numba, and serves the tick and the batch alike. Callers validate their inputs first
(:func:`stewart_apc.model.kinematics.as_batch`). A kernel allocates its outputs and scratch once
per call, never per sample. The helpers are inlined into the kernels: called as separate
functions they cost the static model a third of its time per sample.

Conventions as in :mod:`stewart_apc.model.kinematics`: poses ``(x, y, z, rx, ry, rz)`` with
``R = Rz Ry Rx``, twists and accelerations of point o in O, legs 1-6 first and the ``m``
redundant legs last.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.linalg import LinAlgError

from stewart_apc.arrays import FloatArray, IntArray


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

    ``platform_moment`` being :math:`m c`. Returns ``a`` (N, 6) and ``B`` (N, 6, m).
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
        _rotation(pose[k, 3], pose[k, 4], pose[k, 5], R)
        W[:] = 0.0
        for i in range(n):
            _rotate(R, platform_joints[i], Rb)
            # row i of the leg Jacobian (Eq. 5): [s_i, R b_i x s_i]
            l = _unit(pose[k], Rb, base_joints[i], J[i, :3])
            _cross(Rb, J[i, :3], J[i, 3:])
            g_axial = _dot(gravity, J[i, :3])
            carried = moment_const[i] / l + piston_mass[i]
            for j in range(3):
                P[j] = carried * (gravity[j] - g_axial * J[i, j])
            _cross(Rb, P, arm)
            for j in range(3):
                W[j] -= P[j]
                W[3 + j] -= arm[j]
            piston[i] = -piston_mass[i] * g_axial
        # the platform's own weight, hung at R c
        _rotate(R, platform_moment, arm)
        _cross(arm, gravity, P)
        for j in range(3):
            W[j] -= platform_mass * gravity[j]
            W[3 + j] -= P[j]
        _subtract_external_wrench(R, interaction_point, wrench[k], W)
        _split(J, W, piston, A, X, a[k], B[k])
    return a, B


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
    the leg Jacobian (Eq. 5).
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
        _rotation(pose[k, 3], pose[k, 4], pose[k, 5], Rk)
        omega, alpha = twist[k, 3:], accel[k, 3:]
        for i in range(n):
            s = rows[k, i, 2, :3]  # the actuator's row of G is s_i
            _rotate(Rk, platform_joints[i], Rb)
            l = _unit(pose[k], Rb, base_joints[i], s)  # Eq. 4
            # v_B = v + omega x R b, a_B = a + alpha x R b + omega x (omega x R b)
            _cross(omega, Rb, w_Rb)
            _cross(alpha, Rb, aB)
            _cross(omega, w_Rb, work)
            for j in range(3):
                vB[j] = twist[k, j] + w_Rb[j]
                aB[j] += accel[k, j] + work[j]
            ld = _dot(s, vB)  # Eq. 5
            for j in range(3):
                sd[j] = (vB[j] - ld * s[j]) / l
            ldd = _dot(s, aB) + l * _dot(sd, sd)  # Eq. 14
            for j in range(3):
                sdd[j] = (aB[j] - ldd * s[j] - 2.0 * ld * sd[j]) / l

            U = frames[i]
            for j in range(3):
                u[0, j] = _dot(U[:, j], s)
                u[1, j] = _dot(U[:, j], sd)
                u[2, j] = _dot(U[:, j], sdd)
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
                _cross(Rb, rows[k, i, r, :3], rows[k, i, r, 3:])

        for j in range(3):
            q[k, platform_q[j]] = pose[k, j]
        _quaternion(pose[k, 3], pose[k, 4], pose[k, 5], q[k], platform_q[3:])
        for j in range(3):
            local[0, j] = _dot(Rk[:, j], twist[k, :3])
            local[1, j] = _dot(Rk[:, j], omega)
            local[2, j] = _dot(Rk[:, j], accel[k, :3])
            local[3, j] = _dot(Rk[:, j], alpha)
        _cross(local[1], local[0], work)
        for j in range(3):
            v[k, platform_v[j]] = local[0, j]
            v[k, platform_v[3 + j]] = local[1, j]
            a[k, platform_v[j]] = local[2, j] - work[j]
            a[k, platform_v[3 + j]] = local[3, j]
    return q, v, a, R, rows


@njit(cache=True)
def platform_wrench(
    rows: FloatArray,
    R: FloatArray,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
) -> FloatArray:
    """``G^T tau`` (N, 6) for the tree's generalised forces ``tau`` (N, nv): see
    :func:`_platform_wrench`."""
    W = np.empty((tau.shape[0], 6))
    for k in range(tau.shape[0]):
        _platform_wrench(rows[k], R[k], tau[k], leg_v, force_v, moment_v, W[k])
    return W


@njit(cache=True)
def rigid_affine(
    rows: FloatArray,
    R: FloatArray,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
    wrench: FloatArray,
    interaction_point: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r""":math:`G^T \tau - X w = J^T u` split into ``a`` (N, 6) and ``B`` (N, 6, m) (Eqs. 12,
    15); the tree's forces carry the pistons' weight and inertia, so no axial term is left."""
    N, n = tau.shape[0], rows.shape[1]
    a = np.empty((N, 6))
    B = np.empty((N, 6, n - 6))
    W = np.empty(6)
    no_piston = np.zeros(n)
    A = np.empty((6, 6))
    X = np.empty((6, n - 5))
    for k in range(N):
        _platform_wrench(rows[k], R[k], tau[k], leg_v, force_v, moment_v, W)
        _subtract_external_wrench(R[k], interaction_point, wrench[k], W)
        _split(rows[k, :, 2, :], W, no_piston, A, X, a[k], B[k])
    return a, B


@njit(cache=True, inline="always")
def _platform_wrench(
    rows: FloatArray,
    R: FloatArray,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
    W: FloatArray,
) -> None:
    """One sample's tree forces ``tau`` (nv,) as one wrench on the platform about o, in O:
    every leg joint's force reaches the platform along its row of G, and the free-flyer's
    local force and moment turn into O."""
    for j in range(6):
        total = 0.0
        for i in range(rows.shape[0]):
            for r in range(3):
                total += tau[leg_v[i, r]] * rows[i, r, j]
        W[j] = total
    for j in range(3):
        for c in range(3):
            W[j] += R[j, c] * tau[force_v[c]]
            W[3 + j] += R[j, c] * tau[moment_v[c]]


@njit(cache=True, inline="always")
def _split(
    J: FloatArray,
    W: FloatArray,
    piston: FloatArray,
    A: FloatArray,
    X: FloatArray,
    a: FloatArray,
    B: FloatArray,
) -> None:
    r"""Eqs. 12, 13, 15 for one sample: :math:`J^T f_s = W` with :math:`f_u = f_s + p`, so
    :math:`f_{u,1..6} = J_6^{-T} (W + J_r^T p_r) + p_6 - J_6^{-T} J_r^T f_r` into ``a`` (6,)
    and ``B`` (6, m). ``J`` (n, 6) has rows ``[s_i, R b_i x s_i]``; ``A`` (6, 6) and ``X``
    (6, 1 + m) are scratch."""
    n = J.shape[0]
    for i in range(6):
        X[i, 0] = W[i]
        for r in range(6, n):
            X[i, 0] += J[r, i] * piston[r]
            X[i, r - 5] = -J[r, i]
        for c in range(6):
            A[i, c] = J[c, i]
    _solve(A, X)
    for i in range(6):
        a[i] = X[i, 0] + piston[i]
        for r in range(n - 6):
            B[i, r] = X[i, r + 1]


@njit(cache=True, inline="always")
def _solve(A: FloatArray, X: FloatArray) -> None:
    """``X <- A^-1 X`` by Gaussian elimination with partial pivoting (what LAPACK's
    ``dgesv`` does); ``A`` is overwritten. Raises ``LinAlgError`` on an exactly singular
    ``A``, as ``np.linalg.solve`` does."""
    n, m = A.shape[0], X.shape[1]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            raise LinAlgError("Singular matrix")
        if p != c:
            for j in range(c, n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            for j in range(m):
                X[c, j], X[p, j] = X[p, j], X[c, j]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            for j in range(c + 1, n):
                A[r, j] -= f * A[c, j]
            for j in range(m):
                X[r, j] -= f * X[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(m):
            x = X[c, j]
            for r in range(c + 1, n):
                x -= A[c, r] * X[r, j]
            X[c, j] = x / A[c, c]


@njit(cache=True, inline="always")
def _subtract_external_wrench(
    R: FloatArray, point: FloatArray, wrench: FloatArray, W: FloatArray
) -> None:
    """``W -= (F, M + R r x F)``: the wrench ``(F, M)`` at ``point`` ``r`` (in o) about o."""
    r0, r1, r2 = _dot(R[0], point), _dot(R[1], point), _dot(R[2], point)
    F0, F1, F2 = wrench[0], wrench[1], wrench[2]
    W[0] -= F0
    W[1] -= F1
    W[2] -= F2
    W[3] -= wrench[3] + r1 * F2 - r2 * F1
    W[4] -= wrench[4] + r2 * F0 - r0 * F2
    W[5] -= wrench[5] + r0 * F1 - r1 * F0


@njit(cache=True, inline="always")
def _unit(pose: FloatArray, Rb: FloatArray, base_joint: FloatArray, s: FloatArray) -> float:
    """Eq. 4, ``l s = t + R b - A``, for one leg: writes ``s`` and returns ``l``."""
    for j in range(3):
        s[j] = pose[j] + Rb[j] - base_joint[j]
    l = math.sqrt(_dot(s, s))
    for j in range(3):
        s[j] /= l
    return l


@njit(cache=True, inline="always")
def _rotation(rx: float, ry: float, rz: float, R: FloatArray) -> None:
    """``R = Rz(rz) Ry(ry) Rx(rx)``."""
    cx, cy, cz = math.cos(rx), math.cos(ry), math.cos(rz)
    sx, sy, sz = math.sin(rx), math.sin(ry), math.sin(rz)
    R[0, 0], R[0, 1], R[0, 2] = cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx
    R[1, 0], R[1, 1], R[1, 2] = sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx
    R[2, 0], R[2, 1], R[2, 2] = -sy, cy * sx, cy * cx


@njit(cache=True, inline="always")
def _quaternion(rx: float, ry: float, rz: float, q: FloatArray, index: IntArray) -> None:
    """``(x, y, z, w)`` (Pinocchio's order) of ``Rz Ry Rx`` into ``q[index]``."""
    cx, cy, cz = math.cos(0.5 * rx), math.cos(0.5 * ry), math.cos(0.5 * rz)
    sx, sy, sz = math.sin(0.5 * rx), math.sin(0.5 * ry), math.sin(0.5 * rz)
    q[index[0]] = cz * cy * sx - sz * sy * cx
    q[index[1]] = cz * sy * cx + sz * cy * sx
    q[index[2]] = sz * cy * cx - cz * sy * sx
    q[index[3]] = cz * cy * cx + sz * sy * sx


@njit(cache=True, inline="always")
def _rotate(R: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """``out = R x``."""
    for j in range(3):
        out[j] = R[j, 0] * x[0] + R[j, 1] * x[1] + R[j, 2] * x[2]


@njit(cache=True, inline="always")
def _cross(x: FloatArray, y: FloatArray, out: FloatArray) -> None:
    """``out = x × y``."""
    out[0] = x[1] * y[2] - x[2] * y[1]
    out[1] = x[2] * y[0] - x[0] * y[2]
    out[2] = x[0] * y[1] - x[1] * y[0]


@njit(cache=True, inline="always")
def _dot(x: FloatArray, y: FloatArray) -> float:
    return float(x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
