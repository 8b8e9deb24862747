"""The platform as a meshcat scene: the URDF's visuals placed through the full tree
configuration, legs 1-6 coloured by the zone of their force, force arrows along every leg,
the external wrench at the interaction point and a text readout; one instant as a still
scene, several (a simulation log) as an animation.

A scene is a list of meshcat commands, built without a viewer, so it can be sent to a
server, exported, or inspected. Paths, under ``/meshcat/stewart``:

- ``bodies/<visual>`` for every URDF visual (Pinocchio's names, ``<link>_<i>``); a leg
  cylinder of legs 1-6 holds one child per :class:`Zone` (``safe``, ``danger``,
  ``outside``), of which only the current one is visible;
- ``forces/leg<k>/{shaft,head}``: the force of leg k on the platform (the preload for the
  redundant legs), from its platform joint, as long as the force times the arrow scale;
- ``wrench/{force,moment}/{shaft,head}`` at the interaction point;
- ``readout``: no object, the readout's lines as its data, which the page draws over the
  canvas (:mod:`stewart_apc.viewer.readout`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationClip, AnimationTrack
from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
from meshcat.path import Path
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from stewart_apc.arrays import BoolArray, FloatArray
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.model.multibody import Multibody, load_multibody, tree_state
from stewart_apc.model.urdf import write_urdf
from stewart_apc.viewer.arrows import arrow_matrices, arrow_meshes, hex_colour
from stewart_apc.viewer.camera import camera_commands
from stewart_apc.viewer.frames import PlatformFrames
from stewart_apc.viewer.readout import readout_commands
from stewart_apc.viewer.visuals import Visual, urdf_visuals, visual_placements
from stewart_apc.viewer.zones import ZONE_COLOURS, Zone, force_sign, leg_zones

if TYPE_CHECKING:  # the server module loads zmq and meshcat's bridge
    from stewart_apc.viewer.server import Command

ROOT = Path(("meshcat", "stewart"))
ARROW_LENGTH = 0.3  # m, of the largest force (or moment) of a scene
LEG_ARROW_RGB = (0.12, 0.12, 0.16)
PRELOAD_ARROW_RGB = (0.55, 0.20, 0.80)
FORCE_ARROW_RGB = (0.10, 0.30, 0.95)
MOMENT_ARROW_RGB = (0.00, 0.65, 0.75)
CAMERA_DIRECTION = np.array([0.85, -0.45, 0.4])  # from the target towards the eye
CAMERA_FOV_DEG = 75.0  # meshcat's default camera, vertically; the window's width at least
FRAME_FILL = 0.92  # of the half-angle's tangent the scene may take, a margin all round
CENTRING_STEPS = 5
RING_POINTS = 24
AXES_SHARE = 0.2  # of the scene's longest side: the length of the base frame's axes
BACKGROUND = ([0.97, 0.97, 0.98], [0.80, 0.82, 0.86])  # top, bottom


@dataclass(frozen=True)
class ViewModel:
    """The platform's Pinocchio tree and its visual geometry, from the generated URDF."""

    platform: Platform
    multibody: Multibody
    geometry: pin.GeometryModel
    visuals: tuple[Visual, ...]

    def leg_cylinder(self, visual: Visual) -> int | None:
        """The leg number (1-6) whose cylinder ``visual`` draws, else None."""
        for k in range(1, 7):
            if visual.link == f"leg{k}_cylinder":
                return k
        return None


@dataclass(frozen=True)
class Scene:
    """meshcat commands in the order they are to be sent."""

    commands: tuple[Command, ...]

    def paths(self) -> set[str]:
        """Every scene-tree path an object is set at."""
        return {c.path.lower() for c in self.commands if isinstance(c, SetObject)}


def view_model(platform: Platform) -> ViewModel:
    text = write_urdf(platform)
    multibody = load_multibody(text)
    geometry, visuals = urdf_visuals(multibody.model, text)
    return ViewModel(platform, multibody, geometry, tuple(visuals))


def platform_scene(view: ViewModel, frames: PlatformFrames, title: str = "") -> Scene:
    """The scene of ``frames``: still for one frame, an animation (played at the log's own
    speed) for several; ``title`` heads the readout."""
    platform = view.platform
    sign = force_sign(frames.leg_forces[0])
    zones = leg_zones(frames.leg_forces, platform.limits, sign)
    placements = _placements(view, frames)
    points = _points(view, placements)
    commands: list[Command] = [
        SetProperty("top_color", BACKGROUND[0], Path(("Background",))),
        SetProperty("bottom_color", BACKGROUND[1], Path(("Background",))),
        *_objects(view),
        *readout_commands(ROOT.append("readout"), _readout(view, frames, sign, title)),
        *camera_commands(ROOT, *_camera(points), axes_length=AXES_SHARE * _size(points)),
    ]
    visibility = _visibility(view, zones)
    commands += _first(placements, visibility)
    if len(frames) > 1:
        commands.append(SetAnimation(_animation(frames, placements, visibility), play=True))
    return Scene(tuple(commands))


def frame_commands(view: ViewModel, frames: PlatformFrames) -> list[Command]:
    """What moves a scene of ``view`` (:func:`platform_scene`) to the first of ``frames``:
    every body's and arrow's transform and each leg's zone (a live view's next frame)."""
    sign = force_sign(frames.leg_forces[0])
    zones = leg_zones(frames.leg_forces, view.platform.limits, sign)
    return _first(_placements(view, frames), _visibility(view, zones))


def _first(placements: dict[Path, FloatArray], visibility: dict[Path, BoolArray]) -> list[Command]:
    commands: list[Command] = [SetTransform(M[0], path) for path, M in placements.items()]
    commands += [SetProperty("visible", bool(v[0]), path) for path, v in visibility.items()]
    return commands


def _objects(view: ViewModel) -> list[Command]:
    commands: list[Command] = []
    for visual in view.visuals:
        path = ROOT.append(f"bodies/{visual.name}")
        if view.leg_cylinder(visual) is None:
            material = mg.MeshLambertMaterial(color=hex_colour(visual.colour))
            commands.append(SetObject(visual.geometry, material, path))
            continue
        for zone in Zone:
            material = mg.MeshLambertMaterial(color=hex_colour(ZONE_COLOURS[zone]))
            commands.append(SetObject(visual.geometry, material, path.append(zone.value)))
    n_legs = 6 + view.platform.n_redundant
    arrows = [
        (f"forces/leg{k}", LEG_ARROW_RGB if k <= 6 else PRELOAD_ARROW_RGB)
        for k in range(1, n_legs + 1)
    ]
    arrows += [("wrench/force", FORCE_ARROW_RGB), ("wrench/moment", MOMENT_ARROW_RGB)]
    for name, rgb in arrows:
        for part, mesh in arrow_meshes(rgb).items():
            commands.append(SetObject(mesh, path=ROOT.append(f"{name}/{part}")))
    return commands


def _placements(view: ViewModel, frames: PlatformFrames) -> dict[Path, FloatArray]:
    """Path -> (N, 4, 4) matrix in the base frame, for every object that moves."""
    platform = view.platform
    n = len(frames)
    zero = np.zeros((n, 6))
    q = tree_state(view.multibody, frames.pose, zero, zero)[0]
    bodies = visual_placements(view.multibody.model, view.geometry, list(view.visuals), q)
    out = {ROOT.append(f"bodies/{v.name}"): bodies[:, j] for j, v in enumerate(view.visuals)}

    legs = leg_geometry(platform, frames.pose)
    joints = frames.pose[:, None, :3] + legs.Rb
    forces = np.concatenate([frames.leg_forces, frames.preload], axis=1)
    vectors = forces[..., None] * legs.units * _scale(np.abs(forces))
    for k in range(forces.shape[1]):
        for part, M in arrow_matrices(joints[:, k], vectors[:, k]).items():
            out[ROOT.append(f"forces/leg{k + 1}/{part}")] = M

    point = frames.pose[:, :3] + legs.R @ platform.interaction_point
    for name, w in (("force", frames.wrench[:, :3]), ("moment", frames.wrench[:, 3:])):
        for part, M in arrow_matrices(point, w * _scale(np.linalg.norm(w, axis=-1))).items():
            out[ROOT.append(f"wrench/{name}/{part}")] = M
    return out


def _visibility(view: ViewModel, zones: NDArray[np.object_]) -> dict[Path, BoolArray]:
    """Zone child path -> (N,) whether it shows."""
    out: dict[Path, BoolArray] = {}
    for visual in view.visuals:
        k = view.leg_cylinder(visual)
        if k is None:
            continue
        for zone in Zone:
            out[ROOT.append(f"bodies/{visual.name}/{zone.value}")] = zones[:, k - 1] == zone
    return out


def _scale(magnitudes: FloatArray) -> float:
    """m per unit so that the largest of ``magnitudes`` is ``ARROW_LENGTH`` long."""
    largest = float(np.max(magnitudes))
    return ARROW_LENGTH / largest if largest > 0.0 else 0.0


def _readout(view: ViewModel, frames: PlatformFrames, sign: float, title: str) -> list[str]:
    limits = view.platform.limits
    f = frames.leg_forces
    scale = _scale(np.abs(np.concatenate([f, frames.preload], axis=1)))
    per_tenth = 0.1 / scale if scale > 0 else 0.0
    preload = frames.preload
    if len(frames) == 1:
        preload_line = "preload " + ", ".join(f"{p:.0f}" for p in preload[0]) + " N"
    else:
        preload_line = f"preload {preload.min():.0f} .. {preload.max():.0f} N"
    return [
        title or view.platform.name,
        preload_line,
        f"legs 1-6: {np.abs(f).min():.0f} .. {np.abs(f).max():.0f} N "
        f"{'compression' if sign > 0 else 'tension'}",
        f"green: safe, {limits.threshold + limits.margin:.0f} .. "
        f"{limits.max_force - limits.margin:.0f} N",
        f"amber: within {limits.margin:.0f} N, red: outside",
        f"arrows: 0.1 m = {per_tenth:.0f} N",
    ]


def _outline(geometry: mg.Geometry) -> FloatArray:
    """``(P, 3)``: points of a meshcat primitive, in its own frame, whose hull is the shape
    (a box's corners) or all but a sliver of it (rings of :data:`RING_POINTS` about a
    cylinder's ends, along y as three.js draws it, and about a sphere's three axes)."""
    if isinstance(geometry, mg.Box):
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        outline: FloatArray = 0.5 * signs * np.asarray(geometry.lengths, dtype=float)
        return outline
    angle = np.linspace(0.0, 2.0 * np.pi, RING_POINTS, endpoint=False)
    ring = np.stack([np.cos(angle), np.zeros_like(angle), np.sin(angle)], axis=1)
    if isinstance(geometry, mg.Cylinder):
        half = 0.5 * float(geometry.height)
        ends = [(float(geometry.radiusBottom), -half), (float(geometry.radiusTop), half)]
        outline = np.concatenate([radius * ring + [0.0, y, 0.0] for radius, y in ends])
        return outline
    if isinstance(geometry, mg.Sphere):
        rings = [ring, ring[:, [1, 0, 2]], ring[:, [0, 2, 1]]]
        sphere: FloatArray = np.concatenate(rings) * float(geometry.radius)
        return sphere
    raise TypeError(f"no outline for a {type(geometry).__name__}")


def _points(view: ViewModel, placements: dict[Path, FloatArray]) -> FloatArray:
    """``(K, 3)``: the corners of the convex hull of the outlines of everything the scene
    draws (the bodies, the mounts and the force arrows), in every frame. What is computed
    from the points, the box's size and :func:`_camera`'s fit, is a largest value of a
    linear, convex or linear-fractional function of a point, which a corner of the hull
    attains: the same camera, from the few dozen corners of a replay's half a million
    points."""
    shapes = {ROOT.append(f"bodies/{v.name}"): v.geometry for v in view.visuals}
    arrow_parts = {part: mesh.geometry for part, mesh in arrow_meshes((0.0, 0.0, 0.0)).items()}
    placed = []
    for path, M in placements.items():
        local = _outline(shapes.get(path) or arrow_parts[path.entries[-1]])
        placed.append(np.einsum("nij,cj->nci", M[:, :3, :3], local) + M[:, None, :3, 3])
    points: FloatArray = np.concatenate(placed, axis=1).reshape(-1, 3)
    corners: FloatArray = points[ConvexHull(points).vertices]
    return corners


def _size(points: FloatArray) -> float:
    """The longest side of the box about ``points``."""
    return float(np.max(points.max(axis=0) - points.min(axis=0)))


def _camera(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Target and eye: ``points`` seen along :data:`CAMERA_DIRECTION`, as close as lets
    every point show within :data:`FRAME_FILL` of the field of view, and centred in it.

    From a target, the eye's distance ``d`` solves ``|x| = t (d - z)`` for the point that
    needs the most (``x`` across the view, ``z`` towards the eye, ``t`` the tangent of the
    half-angle); the target then moves across the view towards what centres the points'
    projections seen from ``d``. The nearest points move most when it does, and they are
    the ones that bind, so a full move overshoots: half of it, a few times over, settles
    (to within a thousandth of the view after five), starting from the middle of the box
    about the points."""
    back = CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION)
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    view = np.stack([right, np.cross(right, -back)])  # across the view: right, up
    tangent = FRAME_FILL * np.tan(np.radians(CAMERA_FOV_DEG) / 2.0)

    def distance(target: FloatArray) -> float:
        offsets = points - target
        across = np.abs(offsets @ view.T).max(axis=1)
        return float(np.max(offsets @ back + across / tangent))

    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    for _ in range(CENTRING_STEPS):
        d = distance(target)
        offsets = points - target
        seen = (offsets @ view.T) / (d - offsets @ back)[:, None]
        target = target + 0.5 * d * (0.5 * (seen.max(axis=0) + seen.min(axis=0))) @ view
    return target, target + distance(target) * back


def _animation(
    frames: PlatformFrames, placements: dict[Path, FloatArray], visibility: dict[Path, BoolArray]
) -> Animation:
    fps = (len(frames) - 1) / float(frames.t[-1] - frames.t[0])
    keys = list(range(len(frames)))
    animation = Animation(default_framerate=fps)
    for path, M in placements.items():
        scale = np.linalg.norm(M[:, :3, :3], axis=1)
        quaternions = [pin.Quaternion(R).coeffs().tolist() for R in M[:, :3, :3] / scale[:, None]]
        animation.clips[path] = AnimationClip(
            tracks={
                "position": AnimationTrack("position", "vector3", keys, M[:, :3, 3].tolist()),
                "quaternion": AnimationTrack("quaternion", "quaternion", keys, quaternions),
                "scale": AnimationTrack("scale", "vector3", keys, scale.tolist()),
            },
            fps=fps,
        )
    for path, shown in visibility.items():
        animation.clips[path] = AnimationClip(
            tracks={"visible": AnimationTrack("visible", "boolean", keys, shown.tolist())},
            fps=fps,
        )
    return animation
