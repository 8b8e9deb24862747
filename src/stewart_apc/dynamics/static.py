r"""The quasi-static model of Eq. 15: gravity and the external wrench, no motion terms.

Gravity of the platform, of each cylinder (mass :math:`m_l` a fixed distance :math:`d` from
:math:`A_i`) and of each piston is kept; velocities and accelerations are ignored. A leg at
rest in the universal/spherical chain hands the platform the part of its weight its moment
balance about :math:`A_i` requires (Eq. 2 with :math:`\omega_i = \alpha_i = 0`), the piston
included, whose centre of gravity is :math:`c_p` back from :math:`B_i`:

.. math:: P_{n,i} = \frac{d\, m_l + (l_i - c_p) m_{pst}}{l_i} \left(g - (g \cdot s_i) s_i\right),

and the piston's weight along the axis adds :math:`-m_{pst}\, g \cdot s_i` to the actuator
force (Eq. 13 with :math:`\ddot l_i = 0`). This is exact statics of the multibody; the
paper's Eq. 2 leaves the piston's transverse weight out, so :class:`PaperModel` at rest
differs from it by that term.
"""

from __future__ import annotations

import numpy as np

from stewart_apc.affine import AffineForces, affine_from_platform_wrench
from stewart_apc.description import Platform
from stewart_apc.kinematics import as_batch_of, leg_geometry, wrench_at_origin
from stewart_apc.pose import cross


class StaticModel:
    """Eq. 15: ``f = a(x, w_e) + B(x) f_r`` with gravity, no dynamics."""

    name = "static"
    summary = "Eq. 15 quasi-static closed form: gravity of platform, legs and pistons"

    def __init__(self, platform: Platform):
        self.platform = platform
        legs = platform.leg_inertias()
        self._piston_mass = np.array([leg.piston_mass for leg in legs])
        # First moment of the leg's mass about A_i is m_l d + m_pst (l - c_p).
        self._moment_const = np.array(
            [
                leg.cylinder_com * leg.cylinder_mass - leg.piston_com * leg.piston_mass
                for leg in legs
            ]
        )
        self._platform_moment = platform.platform_mass * platform.platform_com

    def affine(
        self,
        pose: np.ndarray,
        twist: np.ndarray | None = None,
        accel: np.ndarray | None = None,
        wrench: np.ndarray | None = None,
    ) -> AffineForces:
        """Leg forces of legs 1-6 as ``a + B f_r`` at poses ``(N, 6)``; twist and
        acceleration are accepted for a uniform interface and ignored (quasi-static)."""
        p = self.platform
        geo = leg_geometry(p, pose)
        n = len(geo.lengths)
        w_e = np.zeros((n, 6)) if wrench is None else as_batch_of(wrench, n, 6, "wrench")
        g = p.gravity
        J = geo.jacobian
        g_axial = geo.units @ g
        carried = self._moment_const / geo.lengths + self._piston_mass
        # Leg k hands the platform P_n,k = c_k (g - (g . s_k) s_k) at B_k. Summed with the
        # platform's own weight, that is the weight m + sum c_k hung at R (m c + sum c_k b_k)
        # less c_k (g . s_k) along row k of J: three small products instead of a cross
        # product and a sum over the legs.
        weight = p.platform_mass + carried.sum(axis=1)
        arm = geo.R @ (self._platform_moment + carried @ p.all_platform_joints)[..., None]
        W = (
            ((carried * g_axial)[:, None] @ J)[:, 0]
            - np.concatenate([weight[:, None] * g, cross(arm[..., 0], g)], axis=-1)
            - wrench_at_origin(geo, p.interaction_point, w_e)
        )
        return affine_from_platform_wrench(J, W, -self._piston_mass * g_axial)
