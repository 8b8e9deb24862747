"""The platform as MJCF: the same tree as :mod:`stewart_apc.urdf`, closed by ``connect``
equalities.

MJCF closes loops natively, so the file is written in the assembled (home) pose: every body
sits where it is at home, each hinge and slide reads zero there, and a ``connect`` between
the piston tip and the platform joint is satisfied as written. Everything hangs under one
root body, ``base``, fixed to the world; the platform body carries a free joint. Joint names
match the URDF's; coordinates differ only by the home offset: the slide ``leg{k}_actuator``
reads ``l_k - l_k(home)`` and the free joint the pose relative to home.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from stewart_apc.description import Platform
from stewart_apc.kinematics import leg_geometry
from stewart_apc.leg_frames import universal_joint_frames
from stewart_apc.pose import rotation_matrix
from stewart_apc.urdf import (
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


def write_mjcf(platform: Platform) -> str:
    """The MJCF text of ``platform`` in its home pose (deterministic)."""
    home = leg_geometry(platform, platform.home)
    frames = universal_joint_frames(home.units[0])
    R_home = rotation_matrix(platform.home[3:])
    base_radius, platform_radius = disc_radii(platform)
    out = [
        f'<mujoco model="{platform.name}">',
        '  <compiler angle="radian" inertiafromgeom="false"/>',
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


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray, indent: int) -> str:
    I = np.asarray(inertia, dtype=float)
    return (
        " " * indent + f'<inertial pos="{_vec(com)}" mass="{_num(mass)}" fullinertia="'
        f'{_vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>'
    )


def _quat(R: np.ndarray) -> np.ndarray:
    """``(w, x, y, z)`` (MJCF's order) of a rotation matrix."""
    q = pin.Quaternion(np.asarray(R, dtype=float)).coeffs()  # x, y, z, w
    return np.array([q[3], q[0], q[1], q[2]])
