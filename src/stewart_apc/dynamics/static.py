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

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics.affine import AffineForces
from stewart_apc.dynamics.static_kernel import static_affine
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import as_batch, as_batch_of


class StaticModel:
    """Eq. 15: ``f = a(x, w_e) + B(x) f_r`` with gravity, no dynamics."""

    name = "static"
    summary = "Eq. 15 quasi-static closed form: gravity of platform, legs and pistons"

    def __init__(self, platform: Platform):
        self.platform = platform
        legs = platform.leg_inertias()
        self._piston_mass = np.array([leg.piston_mass for leg in legs], dtype=float)
        # First moment of the leg's mass about A_i is m_l d + m_pst (l - c_p).
        self._moment_const = np.array(
            [
                leg.cylinder_com * leg.cylinder_mass - leg.piston_com * leg.piston_mass
                for leg in legs
            ],
            dtype=float,
        )
        # float arrays once, so that the kernel is compiled for one set of types
        self._base_joints = np.ascontiguousarray(platform.all_base_joints, dtype=float)
        self._platform_joints = np.ascontiguousarray(platform.all_platform_joints, dtype=float)
        self._platform_mass = float(platform.platform_mass)
        self._platform_moment = np.asarray(
            platform.platform_mass * platform.platform_com, dtype=float
        )
        self._gravity = np.asarray(platform.gravity, dtype=float)
        self._interaction_point = np.asarray(platform.interaction_point, dtype=float)

    def affine(
        self,
        pose: FloatArray,
        twist: FloatArray | None = None,
        accel: FloatArray | None = None,
        wrench: FloatArray | None = None,
    ) -> AffineForces:
        """Leg forces of legs 1-6 as ``a + B f_r`` at poses ``(N, 6)``; twist and
        acceleration are accepted for a uniform interface and ignored (quasi-static)."""
        pose = as_batch(pose, 6, "pose")
        n = len(pose)
        w_e = as_batch_of(wrench, n, 6, "wrench")
        a, B = static_affine(
            pose,
            w_e,
            self._base_joints,
            self._platform_joints,
            self._moment_const,
            self._piston_mass,
            self._platform_mass,
            self._platform_moment,
            self._gravity,
            self._interaction_point,
        )
        return AffineForces(a=a, B=B)
