"""The platform as a Pinocchio multibody: the tree, its loop closures and a tree state that
satisfies them.

:func:`load_multibody` reads any URDF. Loop closures are the ``<loop_closure>`` elements of
the convention in :mod:`stewart_apc.model.urdf` (a URDF without them is an ordinary open-chain
model). Joint ids and ``idx_qs``/``idx_vs`` are looked up by name, since the parser orders
joints its own way. When the URDF also holds a ``<stewart_apc>`` description and the leg
chains of :mod:`stewart_apc.model.urdf`, :func:`tree_state` maps a platform state to the full
tree configuration, velocity and acceleration.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from stewart_apc.arrays import FloatArray, IntArray
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import as_batch, as_batch_of
from stewart_apc.model.loop_closure_kernel import loop_closing_state
from stewart_apc.model.platform_files import embedded_platform, parse_urdf_text
from stewart_apc.model.urdf import PLATFORM_JOINT, leg_names


@dataclass(frozen=True)
class LoopClosure:
    """A spherical joint: the point ``placement1`` on ``joint1`` coincides with the point
    ``placement2`` on ``joint2`` (placements in the joints' frames)."""

    name: str
    joint1: int
    placement1: pin.SE3
    joint2: int
    placement2: pin.SE3


@dataclass(frozen=True)
class LegChains:
    """Where the Stewart tree keeps its coordinates, and the leg geometry read from the model.

    ``platform_q`` (7,) and ``platform_v`` (6,) index the free-flyer; ``leg_q``/``leg_v``
    (n, 3) the joints ``(u1, u2, actuator)`` of each leg. ``base_joints`` ``A_k`` (n, 3),
    ``frames`` ``U_k`` (n, 3, 3), ``platform_joints`` ``b_k`` (n, 3).
    """

    platform_joint: int
    platform_q: IntArray
    platform_v: IntArray
    leg_q: IntArray
    leg_v: IntArray
    base_joints: FloatArray
    frames: FloatArray
    platform_joints: FloatArray


@dataclass(frozen=True)
class Multibody:
    """A Pinocchio model with its loop closures; ``legs`` and ``platform`` are set for a
    Stewart tree that embeds its description."""

    model: pin.Model
    closures: tuple[LoopClosure, ...]
    legs: LegChains | None
    platform: Platform | None

    def constraint_models(self) -> pin.StdVec_RigidConstraintModel:
        """Fresh legacy ``CONTACT_3D`` models (what ``constraintDynamics`` takes), no
        Baumgarte correction."""
        out = pin.StdVec_RigidConstraintModel()
        for c in self.closures:
            cm = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D,
                self.model,
                c.joint1,
                c.placement1,
                c.joint2,
                c.placement2,
                pin.ReferenceFrame.LOCAL,
            )
            cm.name = c.name
            out.append(cm)
        return out

    def point_anchors(self) -> list[pin.PointAnchorConstraintModel]:
        """The closures as the newer point-anchor constraint models."""
        return [
            pin.PointAnchorConstraintModel(
                self.model, c.joint1, c.placement1, c.joint2, c.placement2
            )
            for c in self.closures
        ]

    def forward_model(self, stand_in_mass: float = 1e-6) -> pin.Model:
        """A copy whose massless bodies carry a tiny mass and inertia, so the mass matrix of
        the forward algorithms stays invertible."""
        model = pin.Model(self.model)
        for j in range(1, model.njoints):
            if model.inertias[j].mass == 0.0:
                model.inertias[j] = pin.Inertia(
                    stand_in_mass, np.zeros(3), stand_in_mass * 1e-4 * np.eye(3)
                )
        return model


@dataclass(frozen=True)
class ChainState:
    """A batch of tree states and what the projection onto the platform needs.

    ``q`` (N, nq), ``v`` (N, nv), ``a`` (N, nv) in Pinocchio's conventions; ``R`` (N, 3, 3)
    the platform orientation; ``rows`` (N, n, 3, 6): row ``j`` of leg ``k`` maps the platform
    twist ``(v, omega)`` in O to the rate of joint ``j`` (u1, u2, actuator), so the actuator
    rows form the leg Jacobian of Eq. 5.
    """

    q: FloatArray
    v: FloatArray
    a: FloatArray
    R: FloatArray
    rows: FloatArray


def load_multibody(source: str | Path) -> Multibody:
    """A URDF file path, or URDF text, as a :class:`Multibody`."""
    text, where = _urdf_text(source)
    root = parse_urdf_text(text, where)
    try:
        model = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise InputError("urdf", where, f"Pinocchio cannot build a model: {exc}") from None
    closures = tuple(_closure(model, el, where) for el in root.iter("loop_closure"))
    platform = embedded_platform(root, where)
    legs = _leg_chains(model, closures, where)
    if platform is not None and legs is not None:
        _check_geometry(platform, legs, where)
    return Multibody(model=model, closures=closures, legs=legs, platform=platform)


def tree_state(
    multibody: Multibody, pose: FloatArray, twist: FloatArray, accel: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(q, v, a)`` of the tree, each ``(N, nq | nv)``, that close every loop for platform
    poses, twists and accelerations ``(N, 6)`` or ``(6,)`` (of point o, in O)."""
    s = chain_state(multibody, pose, twist, accel)
    return s.q, s.v, s.a


def chain_state(
    multibody: Multibody,
    pose: FloatArray,
    twist: FloatArray | None = None,
    accel: FloatArray | None = None,
) -> ChainState:
    """The loop-closing tree state (Eqs. 4, 5, 14 and the universal-joint angles of
    :mod:`stewart_apc.model.leg_frames` with their first and second derivatives), computed by
    :func:`stewart_apc.model.loop_closure_kernel.loop_closing_state`.

    With ``u = U_k^T s_k = (sin t2, -sin t1 cos t2, cos t1 cos t2)``:
    ``t2 = asin u_0``, ``t1 = atan2(-u_1, u_2)``, differentiated through
    ``s' = (v_B - l' s) / l`` and ``s'' = (a_B - l'' s - 2 l' s') / l``. The free-flyer takes
    the local twist ``(R^T v, R^T omega)`` and its derivative
    ``(R^T a - omega_l x v_l, R^T alpha)``.
    """
    legs = multibody.legs
    if legs is None:
        raise InputError("multibody", multibody.model.name, "is not a Stewart tree with legs")
    pose = as_batch(pose, 6, "pose")
    n = len(pose)
    q, v, a, R, rows = loop_closing_state(
        pose,
        as_batch_of(twist, n, 6, "twist"),
        as_batch_of(accel, n, 6, "acceleration"),
        legs.base_joints,
        legs.frames,
        legs.platform_joints,
        legs.leg_q,
        legs.leg_v,
        legs.platform_q,
        legs.platform_v,
        multibody.model.nq,
        multibody.model.nv,
    )
    return ChainState(q=q, v=v, a=a, R=R, rows=rows)


def _urdf_text(source: str | Path) -> tuple[str, str]:
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source, "<urdf text>"
    path = Path(source)
    if not path.is_file():
        raise InputError("urdf", str(path), "no such file")
    return path.read_text(), str(path)


def _closure(model: pin.Model, el: ET.Element, where: str) -> LoopClosure:
    name = el.get("name", "")
    ends = []
    for side in ("1", "2"):
        link = el.get(f"link{side}")
        field = f"loop_closure[{name}].link{side}"
        if link is None or not model.existBodyName(link):
            raise InputError(field, link, f"no such link in {where}")
        try:
            point = np.array([float(x) for x in el.get(f"point{side}", "0 0 0").split()])
        except ValueError:
            point = np.zeros(0)
        if point.shape != (3,):
            raise InputError(
                f"loop_closure[{name}].point{side}", el.get(f"point{side}"), "expected 'x y z'"
            )
        frame = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
        ends.append((frame.parentJoint, frame.placement * pin.SE3(np.eye(3), point)))
    kind = el.get("type", "spherical")
    if kind != "spherical":
        raise InputError(f"loop_closure[{name}].type", kind, "only 'spherical' is supported")
    return LoopClosure(name, ends[0][0], ends[0][1], ends[1][0], ends[1][1])


def _leg_chains(
    model: pin.Model, closures: tuple[LoopClosure, ...], where: str
) -> LegChains | None:
    """The Stewart layout of :mod:`stewart_apc.model.urdf`, or None for any other tree."""
    if not model.existJointName(PLATFORM_JOINT) or not closures:
        return None
    names = leg_names(len(closures))
    if [c.name for c in closures] != names:
        return None
    platform = model.getJointId(PLATFORM_JOINT)
    kinds = ("JointModelRX", "JointModelRY", "JointModelPZ")
    chains: list[list[int]] = []
    for name, c in zip(names, closures, strict=True):
        chain = [f"{name}_u1", f"{name}_u2", f"{name}_actuator"]
        for joint, kind in zip(chain, kinds, strict=True):
            if not model.existJointName(joint):
                raise InputError("urdf", where, f"leg {name} has no joint {joint}")
            if model.joints[model.getJointId(joint)].shortname() != kind:
                raise InputError(
                    f"joint {joint}",
                    model.joints[model.getJointId(joint)].shortname(),
                    f"expected {kind} in {where}",
                )
        jid = [model.getJointId(j) for j in chain]
        parents = [model.parents[j] for j in jid]
        placements = [model.jointPlacements[j] for j in jid[1:]]
        if (
            parents != [0, jid[0], jid[1]]
            or any(not p.isIdentity(1e-12) for p in placements)
            or c.joint1 != jid[2]
            or not c.placement1.isIdentity(1e-12)
            or c.joint2 != platform
        ):
            raise InputError(
                f"leg {name}",
                where,
                "does not follow the leg chain convention (base -> u1 -> "
                "u2 -> actuator, anchor at the piston origin and on the platform)",
            )
        chains.append(jid)
    ids = np.array(chains, dtype=np.intp)
    U = np.array([model.jointPlacements[int(j)].rotation for j in ids[:, 0]])
    b = np.array([c.placement2.translation for c in closures])
    platform_q = np.arange(7) + model.idx_qs[platform]
    platform_v = np.arange(6) + model.idx_vs[platform]
    leg_q = np.array([[model.idx_qs[int(j)] for j in row] for row in ids])
    leg_v = np.array([[model.idx_vs[int(j)] for j in row] for row in ids])
    return LegChains(
        platform_joint=platform,
        platform_q=platform_q,
        platform_v=platform_v,
        leg_q=leg_q,
        leg_v=leg_v,
        base_joints=np.array([model.jointPlacements[int(j)].translation for j in ids[:, 0]]),
        frames=U,
        platform_joints=b,
    )


def _check_geometry(platform: Platform, legs: LegChains, where: str) -> None:
    for field, embedded, model in (
        ("base joints", platform.all_base_joints, legs.base_joints),
        ("platform joints", platform.all_platform_joints, legs.platform_joints),
    ):
        if embedded.shape != model.shape or not np.allclose(embedded, model, atol=1e-9):
            raise InputError(
                f"urdf {field}", where, "the tree disagrees with its <stewart_apc> description"
            )
