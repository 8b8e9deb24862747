r"""Exact closed-chain inverse dynamics of the 6+m-leg multibody, through Pinocchio.

The tree of :mod:`stewart_apc.model.urdf` (free-flyer platform, each leg a universal joint, a
cylinder, a prismatic actuator and a piston) obeys

.. math:: \tau_{\mathrm{rnea}}(q, \dot q, \ddot q) = S^T u + J_c^T \lambda + J_e^T w

with the actuator forces :math:`u` on the prismatic joints, the 3(6+m) spherical-joint
forces :math:`\lambda` and the external wrench :math:`w`. The loop-closing velocities are
:math:`\dot q = G\,(v, \omega)` (:func:`stewart_apc.model.multibody.chain_state`), and
:math:`J_c G = 0`, so projecting with :math:`G^T` removes every constraint force:

.. math:: G^T \tau_{\mathrm{rnea}} - X w = (S G)^T u = J^T u ,

with :math:`S G = J` the leg Jacobian of Eq. 5 and :math:`X w` the external wrench about o,
all in O. Splitting :math:`J^T u` over legs 1-6 and the redundant legs gives
:math:`u_{1..6} = a + B f_r` (Eq. 15's affine form, exact here: platform, cylinder and piston
inertia of every leg, Coriolis and gravity included).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from stewart_apc.arrays import FloatArray, IntArray
from stewart_apc.dynamics.affine import AffineForces
from stewart_apc.dynamics.rigid_kernel import platform_wrench, rigid_affine
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import as_batch_of
from stewart_apc.model.multibody import ChainState, Multibody, chain_state, load_multibody
from stewart_apc.model.urdf import write_urdf


class RigidModel:
    """Closed-chain inverse dynamics of the full multibody (Pinocchio's RNEA on the tree,
    loop-constraint forces projected out)."""

    name = "rigid"
    summary = "exact multibody inverse dynamics (Pinocchio): platform, cylinders and pistons"

    def __init__(self, platform: Platform):
        self.platform = platform
        self.multibody: Multibody = load_multibody(write_urdf(platform))
        model = self.multibody.model
        self._model = model
        self._data = model.createData()
        model.gravity = pin.Motion(np.asarray(platform.gravity, dtype=float), np.zeros(3))
        legs = self.multibody.legs
        if legs is None:  # write_urdf always writes the Stewart tree
            raise InputError("platform", platform.name, "its URDF has no Stewart leg chains")
        self._leg_v = legs.leg_v
        self._force_v = legs.platform_v[:3]
        self._moment_v = legs.platform_v[3:]
        self._interaction_point = np.asarray(platform.interaction_point, dtype=float)

    def affine(
        self,
        pose: FloatArray,
        twist: FloatArray | None = None,
        accel: FloatArray | None = None,
        wrench: FloatArray | None = None,
    ) -> AffineForces:
        """Leg forces of legs 1-6 as ``a + B f_r`` for states ``(N, 6)`` or ``(6,)``; a
        missing twist, acceleration or wrench is zero."""
        state = chain_state(self.multibody, pose, twist, accel)
        n = len(state.q)
        w_e = as_batch_of(wrench, n, 6, "wrench")
        model, data = self._model, self._data
        tau = np.empty_like(state.v)
        # rnea has no batched form: one call per sample is the only Python loop here
        for k in range(n):
            tau[k] = pin.rnea(model, data, state.q[k], state.v[k], state.a[k])
        a, B = rigid_affine(
            state.rows,
            state.R,
            tau,
            self._leg_v,
            self._force_v,
            self._moment_v,
            w_e,
            self._interaction_point,
        )
        return AffineForces(a=a, B=B)


def platform_force(
    state: ChainState,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
) -> FloatArray:
    """``G^T tau`` (N, 6): the tree's generalised forces ``tau`` (N, nv) as one wrench on
    the platform about o, in O. ``leg_v`` (n, 3) indexes each leg's joints, ``force_v`` and
    ``moment_v`` the free-flyer's; the free-flyer's local wrench turns into O, every leg
    joint's force reaches the platform along its row of G."""
    wrench: FloatArray = platform_wrench(state.rows, state.R, tau, leg_v, force_v, moment_v)
    return wrench
