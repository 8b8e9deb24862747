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
- ``wrench/{force,moment}/{shaft,head}`` at the interaction point; ``readout``.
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

from stewart_apc.arrays import BoolArray, FloatArray
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.model.multibody import Multibody, load_multibody, tree_state
from stewart_apc.model.urdf import write_urdf
from stewart_apc.viewer.arrows import arrow_matrices, arrow_meshes, hex_colour
from stewart_apc.viewer.camera import camera_commands
from stewart_apc.viewer.frames import PlatformFrames
from stewart_apc.viewer.readout import text_sprite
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
READOUT_HEIGHT = 0.06  # m per text line
CAMERA_DIRECTION = np.array([0.85, -0.45, 0.4])  # from the target, per metre of scene size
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
    low, high = _bounds(view, placements)
    commands: list[Command] = [
        SetProperty("top_color", BACKGROUND[0], Path(("Background",))),
        SetProperty("bottom_color", BACKGROUND[1], Path(("Background",))),
        *_objects(view),
        *_readout(view, frames, sign, title, _readout_anchor(low, high)),
        *camera_commands(ROOT, *_camera(low, high)),
    ]
    visibility = _visibility(view, zones)
    commands += [SetTransform(M[0], path) for path, M in placements.items()]
    commands += [SetProperty("visible", bool(v[0]), path) for path, v in visibility.items()]
    if len(frames) > 1:
        commands.append(SetAnimation(_animation(frames, placements, visibility), play=True))
    return Scene(tuple(commands))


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


def _readout(
    view: ViewModel, frames: PlatformFrames, sign: float, title: str, anchor: FloatArray
) -> list[Command]:
    limits = view.platform.limits
    f = frames.leg_forces
    scale = _scale(np.abs(np.concatenate([f, frames.preload], axis=1)))
    per_tenth = 0.1 / scale if scale > 0 else 0.0
    preload = frames.preload
    if len(frames) == 1:
        preload_line = "preload " + ", ".join(f"{p:.0f}" for p in preload[0]) + " N"
    else:
        preload_line = f"preload {preload.min():.0f} .. {preload.max():.0f} N"
    lines = [
        title or view.platform.name,
        preload_line,
        f"legs 1-6: {np.abs(f).min():.0f} .. {np.abs(f).max():.0f} N "
        f"{'compression' if sign > 0 else 'tension'}",
        f"green: safe, {limits.threshold + limits.margin:.0f} .. "
        f"{limits.max_force - limits.margin:.0f} N",
        f"amber: within {limits.margin:.0f} N, red: outside",
        f"arrows: 0.1 m = {per_tenth:.0f} N",
    ]
    sprite, (width, height) = text_sprite(lines)
    h = READOUT_HEIGHT * len(lines)
    M = np.diag([h * width / height, h, 1.0, 1.0])
    M[:3, 3] = anchor
    path = ROOT.append("readout")
    return [SetObject(sprite, path=path), SetTransform(M, path)]


def _half_extent(geometry: mg.Geometry) -> FloatArray:
    """Half the sides of the box about a meshcat primitive, in its own frame (a cylinder
    along y)."""
    if isinstance(geometry, mg.Box):
        lengths: FloatArray = np.asarray(geometry.lengths, dtype=float)
        return 0.5 * lengths
    if isinstance(geometry, mg.Cylinder):
        radius = max(geometry.radiusTop, geometry.radiusBottom)
        return np.array([radius, 0.5 * geometry.height, radius])
    if isinstance(geometry, mg.Sphere):
        return np.full(3, float(geometry.radius))
    raise TypeError(f"no extent for a {type(geometry).__name__}")


def _bounds(view: ViewModel, placements: dict[Path, FloatArray]) -> tuple[FloatArray, FloatArray]:
    """Lowest and highest corner of the box about everything the scene draws, over all its
    frames: the bodies, the mounts and the force arrows."""
    shapes = {ROOT.append(f"bodies/{v.name}"): v.geometry for v in view.visuals}
    arrow_parts = {part: mesh.geometry for part, mesh in arrow_meshes((0.0, 0.0, 0.0)).items()}
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    corners = []
    for path, M in placements.items():
        shape = shapes.get(path) or arrow_parts[path.entries[-1]]
        local = signs * _half_extent(shape)
        corners.append(np.einsum("nij,cj->nci", M[:, :3, :3], local) + M[:, None, :3, 3])
    points = np.concatenate(corners, axis=1).reshape(-1, 3)
    return points.min(axis=0), points.max(axis=0)


def _size(low: FloatArray, high: FloatArray) -> float:
    """The longest side of the box about the scene."""
    return float(np.max(high - low))


def _camera(low: FloatArray, high: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Target and eye: the box about the scene seen from the front right, above."""
    target = 0.5 * (low + high)
    return target, target + _size(low, high) * CAMERA_DIRECTION


def _readout_anchor(low: FloatArray, high: FloatArray) -> FloatArray:
    """Upper left of the view: up and to the left of the camera's line of sight."""
    left = np.cross([0.0, 0.0, 1.0], -CAMERA_DIRECTION)
    centre = 0.5 * (low + high)
    above = np.array([centre[0], centre[1], low[2] + 0.9 * (high[2] - low[2])])
    return np.asarray(above + 0.55 * _size(low, high) * left / np.linalg.norm(left), dtype=float)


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
