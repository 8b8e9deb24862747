"""Mount an open-chain robot or tool (any URDF) on the platform as a rigid payload.

The payload is held in one configuration, so its links act as one rigid body fixed to the
platform: Pinocchio's composite rigid-body algorithm gives its mass, centre of mass and
inertia, the placement carries them into o, and the sum with the platform's own inertia
(``pin.Inertia`` addition, the parallel-axis theorem) becomes the new platform body every
dynamics model then carries.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from stewart_apc.arrays import FloatArray
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform
from stewart_apc.model.pose import pose_from_edge, rotation_matrix


def payload_inertia(urdf: str | Path, configuration: FloatArray | None = None) -> pin.Inertia:
    """The whole robot's spatial inertia in its root frame at ``configuration`` (its joint
    positions; default: Pinocchio's neutral configuration)."""
    path = Path(urdf)
    if not path.is_file():
        raise InputError("payload", str(urdf), "no such URDF file")
    try:
        # A free-flyer root makes the root link a body too; fixed to the universe its mass
        # would be dropped from the composite inertia.
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        raise InputError("payload", str(urdf), f"not a loadable URDF: {exc}") from None
    q = pin.neutral(model) if configuration is None else np.asarray(configuration, dtype=float)
    if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
        raise InputError(
            "configuration", np.asarray(q).tolist(), f"expected {model.nq} finite joint positions"
        )
    data = model.createData()
    pin.ccrba(model, data, q, np.zeros(model.nv))
    com = pin.centerOfMass(model, data, q)
    # ccrba's centroidal inertia is about the centre of mass with the root frame's axes.
    return pin.Inertia(data.Ig.mass, com, data.Ig.inertia)


def mount_payload(
    platform: Platform,
    urdf: str | Path,
    placement: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    configuration: FloatArray | None = None,
) -> Platform:
    """``platform`` carrying the robot of ``urdf``, whose root sits at ``placement``
    (``x, y, z`` mm and ``rx, ry, rz`` deg in o)."""
    edge = np.asarray(placement, dtype=float)
    if edge.shape != (6,) or not np.all(np.isfinite(edge)):
        raise InputError("placement", edge.tolist(), "expected x,y,z (mm), rx,ry,rz (deg)")
    pose = pose_from_edge(edge)
    mount = pin.SE3(rotation_matrix(pose[3:]), pose[:3])
    own = pin.Inertia(platform.platform_mass, platform.platform_com, platform.platform_inertia)
    total = own + mount.act(payload_inertia(urdf, configuration))
    return replace(
        platform,
        name=f"{platform.name}+{Path(urdf).stem}",
        platform_mass=float(total.mass),
        platform_com=np.array(total.lever),
        platform_inertia=np.array(total.inertia),
    )
