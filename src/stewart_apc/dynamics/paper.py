r"""The paper's inverse dynamics, Eqs. 2-14, under its four assumptions.

(1) each cylinder's centre of gravity is fixed a distance :math:`d` from :math:`A_i`;
(2) no leg spins about its own axis (Eq. 6); (3) no friction; (4) no motor dynamics. The
piston only moves along the leg axis (Eq. 13). Euler's equation for leg i about
:math:`A_i` (Eq. 2), with :math:`I_i = R_i I_l R_i^T` (Eq. 3) and the cylinder's centre of
gravity accelerating as in Eq. 8,

.. math:: l_i s_i \times F_{B,i} = I_i \alpha_i + \omega_i \times I_i \omega_i
          - d\, s_i \times m_l (g - a_{gi}),

fixes the part of the joint force normal to the leg; the platform's Newton-Euler equations
(Eqs. 9-11) then give the legs' axial forces (Eq. 12), and Eq. 13 adds the pistons.
"""

from __future__ import annotations

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics.affine import AffineForces, affine_from_platform_wrench
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import as_batch_of, leg_geometry, leg_motion, wrench_at_origin
from stewart_apc.model.pose import cross, dot


class PaperModel:
    """Eqs. 2-14: platform, cylinder (lumped leg) and piston dynamics as the paper states."""

    name = "paper"
    summary = "Eqs. 2-14: paper's leg model (CoG fixed at mid-stroke, no leg spin)"

    def __init__(self, platform: Platform):
        self.platform = platform
        legs = platform.leg_inertias()
        self._mass = np.array([leg.cylinder_mass for leg in legs])
        self._com = np.array([leg.cylinder_com for leg in legs])
        self._inertia = np.array([leg.cylinder_inertia for leg in legs])
        self._piston_mass = np.array([leg.piston_mass for leg in legs])

    def affine(
        self,
        pose: FloatArray,
        twist: FloatArray | None = None,
        accel: FloatArray | None = None,
        wrench: FloatArray | None = None,
    ) -> AffineForces:
        """Leg forces of legs 1-6 as ``a + B f_r`` for states ``(N, 6)`` or ``(6,)`` (Eq. 12
        split as Eq. 15); a missing twist, acceleration or wrench is zero.

        :implements: Eqs. 2, 3, 9-11
        """
        p = self.platform
        geo = leg_geometry(p, pose)
        n = len(geo.lengths)
        twist = as_batch_of(twist, n, 6, "twist")
        accel = as_batch_of(accel, n, 6, "acceleration")
        w_e = as_batch_of(wrench, n, 6, "wrench")
        mot = leg_motion(geo, twist, accel)
        g = p.gravity
        s = geo.units

        # Eq. 3 with I_l = diag(t, t, a) in a frame whose z is the leg axis: only s matters.
        I_t, I_a = self._inertia[:, 0], self._inertia[:, 2]

        def inertia_times(v: FloatArray) -> FloatArray:
            along = dot(s, v)[..., None] * s
            return I_t[:, None] * (v - along) + I_a[:, None] * along

        w, al = mot.omega, mot.alpha
        a_g = mot.cog_acceleration(s, 1.0) * self._com[:, None]
        moment = (
            inertia_times(al)
            + cross(w, inertia_times(w))
            - cross(self._com[:, None] * s, self._mass[:, None] * (g - a_g))
        )
        # Normal force of the platform on leg i is (M x s)/l; the leg pushes back.
        normal = cross(s, moment) / geo.lengths[..., None]

        v_ang, a_lin, a_ang = twist[:, 3:], accel[:, :3], accel[:, 3:]
        c = geo.R @ p.platform_com
        a_c = a_lin + cross(a_ang, c) + cross(v_ang, cross(v_ang, c))
        I_p = geo.R @ p.platform_inertia @ np.swapaxes(geo.R, 1, 2)
        Iw = (I_p @ v_ang[..., None])[..., 0]
        inertial = p.platform_mass * (a_c - g)
        force = inertial - normal.sum(axis=1)
        torque = (
            (I_p @ a_ang[..., None])[..., 0]
            + cross(v_ang, Iw)
            + cross(c, inertial)
            - cross(geo.Rb, normal).sum(axis=1)
        )
        W = np.concatenate([force, torque], axis=-1) - wrench_at_origin(
            geo, p.interaction_point, w_e
        )
        piston = self._piston_mass * (mot.accelerations - s @ g)
        return affine_from_platform_wrench(geo.jacobian, W, piston)
