"""The platform as MJCF: the same tree as :mod:`stewart_apc.model.urdf`, closed by ``connect``
equalities, in a form that both MuJoCo and Pinocchio's MJCF parser load.

MJCF closes loops natively, so the file is written in the assembled (home) pose: every body
sits where it is at home, each hinge and slide reads zero there, and a ``connect`` between
the piston tip and the platform joint is satisfied as written. Joint names match the
URDF's; coordinates differ only by the home offset: the slide ``leg{k}_actuator`` reads
``l_k - l_k(home)`` and the free joint the pose of o in O.

Where the two readers pull apart, and how the file satisfies both:

- Pinocchio (4.1) reads only the first body under ``worldbody``, and MuJoCo (3.3 and later)
  takes a free joint only on a child of the world: everything hangs under one root body,
  ``base``, and ``fusestatic`` has MuJoCo fuse the jointless ``base`` into the world, which
  puts the platform's free joint on the top level. Pinocchio ignores ``fusestatic``.
- MuJoCo refuses a zero inertia written as ``fullinertia`` (it checks its eigenvalues), not
  one written as ``diaginertia``: diagonal tensors are written that way, for both readers.
- MuJoCo refuses a moving body without mass, and the universal joint's cross is massless.
  Each cross holds a ballast body of :data:`BALLAST` kg and kg·m² (isotropic) at its origin,
  the joint centre ``A_k``, inside a ``<frame>``, which Pinocchio skips. Its centre of mass
  never moves and it only turns about ``leg{k}_u1``, so in MuJoCo it acts exactly as an
  armature of :data:`BALLAST` on that joint and nothing else; Pinocchio reads the URDF's
  massless cross. (Merging the cross into the cylinder, two hinges on one body, would be
  exact in MuJoCo too, but Pinocchio reads such a body as one composite joint
  ``Composite_leg{k}_u1``, no longer the URDF's tree.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from stewart_apc.arrays import FloatArray
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.model.leg_frames import universal_joint_frames
from stewart_apc.model.pose import rotation_matrix
from stewart_apc.model.urdf import (
    COLOURS,
    CYLINDER_RADIUS,
    DISC_THICKNESS,
    PISTON_RADIUS,
    PLATFORM_JOINT,
    _num,
    _vec,
    disc_radii,
    leg_body_lengths,
    leg_names,
)

BALLAST = 1e-14
"""Mass (kg) and principal moments (kg·m²) of each cross's ballast: ten times the smallest that
MuJoCo accepts (``mjMINVAL`` = 1e-15), small enough that its armature leaves the leg forces
unchanged to rounding."""


def write_mjcf(platform: Platform) -> str:
    """The MJCF text of ``platform`` in its home pose (deterministic)."""
    home = leg_geometry(platform, platform.home)
    frames = universal_joint_frames(home.units[0])
    R_home = rotation_matrix(platform.home[3:])
    base_radius, platform_radius = disc_radii(platform)
    out = [
        f'<mujoco model="{platform.name}">',
        '  <compiler angle="radian" inertiafromgeom="false" fusestatic="true"/>',
        f'  <option gravity="{_vec(platform.gravity)}"/>',
        "  <asset>",
        *(f'    <material name="{n}" rgba="{rgba}"/>' for n, rgba in COLOURS.items()),
        "  </asset>",
        "  <worldbody>",
        '    <body name="base" pos="0 0 0">',
        _inertial(0.0, np.zeros(3), np.zeros((3, 3)), 6),
        f'      <geom type="cylinder" size="{_num(base_radius)} '
        f'{_num(DISC_THICKNESS / 2)}" pos="0 0 {_num(-DISC_THICKNESS / 2)}" material="base" '
        'contype="0" conaffinity="0"/>',
        f'      <body name="platform" pos="{_vec(platform.home[:3])}" '
        f'quat="{_vec(_quat(R_home))}">',
        f'        <freejoint name="{PLATFORM_JOINT}"/>',
        _inertial(platform.platform_mass, platform.platform_com, platform.platform_inertia, 8),
        f'        <geom type="cylinder" size="{_num(platform_radius)}'
        f' {_num(DISC_THICKNESS / 2)}" pos="0 0 {_num(-DISC_THICKNESS / 2)}" '
        'material="platform" contype="0" conaffinity="0"/>',
        "      </body>",
    ]
    strokes = platform.strokes()
    equalities = []
    for k, (name, leg) in enumerate(
        zip(leg_names(len(frames)), platform.leg_inertias(), strict=True)
    ):
        lo, hi = strokes[k]
        length = home.lengths[0, k]
        body, rod = leg_body_lengths(lo, hi)
        material = "redundant" if k >= 6 else "cylinder"
        out += [
            f'      <body name="{name}_cross" pos="{_vec(platform.all_base_joints[k])}" '
            f'quat="{_vec(_quat(frames[k]))}">',
            f'        <joint name="{name}_u1" type="hinge" axis="1 0 0"/>',
            _inertial(0.0, np.zeros(3), np.zeros((3, 3)), 8),
            "        <frame>",
            f'          <body name="{name}_ballast">',
            _inertial(BALLAST, np.zeros(3), BALLAST * np.eye(3), 12),
            "          </body>",
            "        </frame>",
            f'        <body name="{name}_cylinder">',
            f'          <joint name="{name}_u2" type="hinge" axis="0 1 0"/>',
            _inertial(
                leg.cylinder_mass,
                np.array([0, 0, leg.cylinder_com]),
                np.diag(leg.cylinder_inertia),
                10,
            ),
            f'          <geom type="cylinder" size="{_num(CYLINDER_RADIUS)} {_num(body / 2)}" '
            f'pos="0 0 {_num(body / 2)}" material="{material}" contype="0" conaffinity="0"/>',
            f'          <body name="{name}_piston" pos="0 0 {_num(length)}">',
            f'            <joint name="{name}_actuator" type="slide" axis="0 0 1" '
            f'range="{_num(lo - length)} {_num(hi - length)}"/>',
            _inertial(
                leg.piston_mass, np.array([0, 0, -leg.piston_com]), np.diag(leg.piston_inertia), 12
            ),
            f'            <geom type="cylinder" size="{_num(PISTON_RADIUS)} {_num(rod / 2)}" '
            f'pos="0 0 {_num(-rod / 2)}" material="piston" contype="0" conaffinity="0"/>',
            "          </body>",
            "        </body>",
            "      </body>",
        ]
        equalities.append(
            f'    <connect name="{name}" body1="{name}_piston" body2="platform" anchor="0 0 0"/>'
        )
    out += [
        "    </body>",
        "  </worldbody>",
        "  <equality>",
        *equalities,
        "  </equality>",
        "</mujoco>",
        "",
    ]
    return "\n".join(out)


def _inertial(mass: float, com: FloatArray, inertia: FloatArray, indent: int) -> str:
    I = np.asarray(inertia, dtype=float)
    if np.array_equal(I, np.diag(np.diag(I))):
        tensor = f'diaginertia="{_vec(np.diag(I))}"'
    else:
        tensor = f'fullinertia="{_vec(I[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])}"'
    return " " * indent + f'<inertial pos="{_vec(com)}" mass="{_num(mass)}" {tensor}/>'


def _quat(R: FloatArray) -> FloatArray:
    """``(w, x, y, z)`` (MJCF's order) of a rotation matrix."""
    q = pin.Quaternion(np.asarray(R, dtype=float)).coeffs()  # x, y, z, w
    return np.array([q[3], q[0], q[1], q[2]])
