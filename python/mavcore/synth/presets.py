"""The synthetic lab scene and the trajectory presets.

The room (6 x 5 x 3 m, origin at the floor centre, z up) has photo-textured walls,
floor and ceiling, posters, rugs, a desk with objects, boxes and a pillar, so that every
view holds texture and depth structure. Presets are modelled on TUM RGB-D sequences and
on the flights of thesis 3.4 (downward-looking sensor, 2.5 x 2 m area, altitude
0.5 -> 2.5 m, speed <= 0.6 m/s):

- ``xyz``: hand-held, facing the desk, small back-and-forth translations along x, then
  y, then z.
- ``floor``: hand-held, looking down, sweeping over the textured floor.
- ``mav``: quadrotor with a downward sensor: rests at 0.5 m, takes off, flies loops
  while climbing to 2.5 m.
- ``two_vehicles``: two quadrotors flying different loops over the same floor (thesis
  Table 3.3, cooperative mapping); one sequence folder per vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mavcore.geometry import make_pose
from mavcore.synth.scene import Box, Cylinder, Scene, TexturedPlane
from mavcore.synth.trajectory import Const, MinJerkStep, RigidTrajectory, Signal, Sine

ROOM_HALF_X, ROOM_HALF_Y, ROOM_HEIGHT = 3.0, 2.5, 3.0

# Camera mounts on the body (x forward, y left, z up). Columns: camera x (right),
# y (down), z (optical axis) in body coordinates.
_FORWARD = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_DOWNWARD = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# Hand-held Kinect: IMU 2.5 cm beside the RGB camera. Quadrotor: sensor under the hull.
T_BODY_CAM_HANDHELD = make_pose(_FORWARD, [0.0, 0.025, 0.0])
T_BODY_CAM_HANDHELD_DOWN = make_pose(_DOWNWARD, [0.0, 0.025, 0.0])
T_BODY_CAM_MAV = make_pose(_DOWNWARD, [0.04, 0.0, -0.03])


def _wall(center, x_axis, size, texture, tile):
    # Photo rows run downward on vertical surfaces so the pictures stand upright.
    return TexturedPlane(center, x_axis, (0.0, 0.0, -1.0), size, texture, tile)


def _poster(center, x_axis, size, texture):
    return TexturedPlane(center, x_axis, (0.0, 0.0, -1.0), size, texture, None)


def _rug(center, size, texture, angle=0.0):
    c, s = np.cos(angle), np.sin(angle)
    return TexturedPlane(center, (c, s, 0.0), (-s, c, 0.0), size, texture, None)


def lab_scene() -> Scene:
    """The textured lab room shared by all presets."""
    hx, hy, hz = ROOM_HALF_X, ROOM_HALF_Y, ROOM_HEIGHT
    eps = 0.002  # posters and rugs float 2 mm in front of their wall / floor
    prims = [
        TexturedPlane(
            (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (2 * hx, 2 * hy), "gravel", 0.9
        ),
        TexturedPlane(
            (0.0, 0.0, hz), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (2 * hx, 2 * hy), "page", 1.4
        ),
        _wall((hx, 0.0, hz / 2), (0.0, 1.0, 0.0), (2 * hy, hz), "brick", 1.1),
        _wall((-hx, 0.0, hz / 2), (0.0, -1.0, 0.0), (2 * hy, hz), "brick", 1.3),
        _wall((0.0, hy, hz / 2), (-1.0, 0.0, 0.0), (2 * hx, hz), "camera", 1.5),
        _wall((0.0, -hy, hz / 2), (1.0, 0.0, 0.0), (2 * hx, hz), "moon", 1.2),
        # Posters.
        _poster((hx - eps, -1.3, 1.6), (0.0, 1.0, 0.0), (0.9, 0.9), "astronaut"),
        _poster((hx - eps, 0.0, 1.75), (0.0, 1.0, 0.0), (1.2, 0.8), "rocket"),
        _poster((hx - eps, 1.3, 1.5), (0.0, 1.0, 0.0), (0.9, 0.6), "chelsea"),
        _poster((-hx + eps, 0.8, 1.6), (0.0, -1.0, 0.0), (1.0, 0.87), "hubble_deep_field"),
        _poster((-hx + eps, -0.9, 1.4), (0.0, -1.0, 0.0), (1.2, 0.8), "coffee"),
        _poster((0.5, hy - eps, 1.5), (-1.0, 0.0, 0.0), (1.0, 1.0), "immunohistochemistry"),
        _poster((-0.7, -hy + eps, 1.5), (1.0, 0.0, 0.0), (1.0, 1.0), "retina"),
        # Rugs under the flight area.
        _rug((-0.5, -0.3, eps), (1.2, 1.2), "astronaut", 0.2),
        _rug((0.8, -0.6, eps), (1.0, 0.67), "rocket", -0.3),
        _rug((0.3, 0.9, eps), (1.1, 0.73), "coffee", 0.5),
        _rug((-1.4, 0.9, eps), (0.9, 0.6), "chelsea", -0.1),
        _rug((1.6, 0.8, eps), (0.8, 0.8), "retina", 0.0),
        # Desk against the +x wall with things on it.
        Box((2.4, 0.0, 0.375), (0.8, 1.6, 0.75), 0.0, "immunohistochemistry", 0.6),
        _rug((2.4, 0.0, 0.75 + eps), (1.1, 0.7), "coffee", np.pi / 2),
        Box((2.3, -0.5, 0.85), (0.25, 0.35, 0.2), 0.2, "camera", 0.3),
        Box((2.45, 0.45, 0.80), (0.3, 0.22, 0.1), -0.3, "text", 0.25),
        Box((2.7, 0.0, 1.0), (0.05, 0.6, 0.4), 0.0, "hubble_deep_field", 0.6),
        Cylinder((2.15, 0.15, 0.75), 0.05, 0.14, "rocket", 0.3),
        # Floor clutter around the flight area.
        Box((-2.1, 1.6, 0.3), (0.8, 0.6, 0.6), 0.4, "brick", 0.5),
        Box((1.8, -1.7, 0.25), (0.6, 0.5, 0.5), -0.2, "coins", 0.4),
        # Low objects under the flight area give the downward views depth structure.
        Box((0.9, 0.45, 0.1), (0.4, 0.3, 0.2), 0.6, "grass", 0.4),
        Box((-0.7, 0.55, 0.125), (0.35, 0.35, 0.25), 0.3, "brick", 0.4),
        Box((0.2, -0.1, 0.06), (0.5, 0.3, 0.12), -0.4, "coins", 0.3),
        Cylinder((-0.9, -0.7, 0.0), 0.12, 0.3, "camera", 0.3),
        Cylinder((-2.0, -1.5, 0.0), 0.3, 1.5, "rocket", 0.8),
        Cylinder((-0.3, 1.7, 0.0), 0.15, 0.8, "coins", 0.4),
    ]
    return Scene(prims, name="lab")


def _ramp(t0: float, t1: float) -> MinJerkStep:
    return MinJerkStep(0.0, 1.0, t0, t1)


def _axis_window(center: float, period: float) -> Signal:
    """Smooth periodic bump (raised cosine cubed) peaking at ``center`` every ``period``."""
    raised = 0.5 + Sine(0.5, 1.0 / period, np.pi / 2 - 2 * np.pi * center / period)
    return raised * raised * raised


def _xyz() -> list[RigidTrajectory]:
    # As TUM fr1/xyz: the camera moves back and forth along one axis after the other
    # (x, then y, then z, every 9 s), 10 cm at 0.33 Hz, while looking at the desk.
    env = _ramp(0.0, 2.0)
    period = 9.0
    return [
        RigidTrajectory(
            x=0.6 + env * Sine(0.10, 0.33) * _axis_window(1.5, period),
            y=Const(0.0) + env * Sine(0.10, 0.33) * _axis_window(4.5, period),
            z=1.3 + env * Sine(0.10, 0.33) * _axis_window(7.5, period),
            roll=env * Sine(np.deg2rad(2.0), 0.23),
            pitch=np.deg2rad(14.0) + env * Sine(np.deg2rad(3.0), 0.17),
            yaw=env * Sine(np.deg2rad(4.0), 0.09, 0.3),
            T_body_cam=T_BODY_CAM_HANDHELD,
            duration=20.0,
        )
    ]


def _floor() -> list[RigidTrajectory]:
    env = _ramp(0.0, 4.0)
    return [
        RigidTrajectory(
            x=Const(0.0) + env * Sine(1.0, 0.05),
            y=Const(0.0) + env * Sine(0.3, 0.13),
            z=1.1 + env * Sine(0.08, 0.21),
            roll=env * Sine(np.deg2rad(5.0), 0.17),
            pitch=env * Sine(np.deg2rad(5.0), 0.11, 1.0),
            yaw=env * Sine(0.4, 0.07),
            T_body_cam=T_BODY_CAM_HANDHELD_DOWN,
            duration=20.0,
        )
    ]


def _loop(
    cx, cy, rx, ry, period, z, env, yaw, phase=0.0, wobble_phase=0.0, duration=30.0
) -> RigidTrajectory:
    """An elliptic loop that starts at rest at its lowest-y point, with a tilt wobble."""
    f = 1.0 / period
    return RigidTrajectory(
        x=cx + env * Sine(rx, f, phase),
        y=(cy - ry) + env * (ry + Sine(-ry, f, phase + np.pi / 2)),
        z=z,
        roll=env * Sine(np.deg2rad(4.0), 0.31, wobble_phase),
        pitch=env * Sine(np.deg2rad(4.0), 0.23, wobble_phase + 1.0),
        yaw=yaw,
        T_body_cam=T_BODY_CAM_MAV,
        duration=duration,
    )


def _mav() -> list[RigidTrajectory]:
    # Rest at the landing altitude (sensor 0.52 m above the floor) for 1 s, then take off:
    # loops in a 2 x 1.6 m area while the altitude climbs to 2.5 m (thesis 3.4).
    return [
        _loop(
            0.0,
            0.0,
            1.0,
            0.8,
            13.0,
            z=MinJerkStep(0.55, 2.5, 1.0, 25.0),
            env=_ramp(1.0, 7.0),
            yaw=_ramp(1.0, 7.0) * Sine(0.5, 0.03),
        )
    ]


def _two_vehicles() -> list[RigidTrajectory]:
    return [
        _loop(
            -0.9,
            0.0,
            0.7,
            0.6,
            12.0,
            z=MinJerkStep(1.0, 1.8, 1.0, 12.0),
            env=_ramp(1.0, 7.0),
            yaw=_ramp(1.0, 7.0) * Sine(0.4, 0.05),
        ),
        _loop(
            0.9,
            0.0,
            0.7,
            0.7,
            14.0,
            z=MinJerkStep(1.4, 2.0, 2.0, 15.0),
            env=_ramp(1.0, 7.0),
            yaw=Const(np.pi / 2) + _ramp(1.0, 7.0) * Sine(0.3, 0.04),
            phase=np.pi,
            wobble_phase=2.0,
        ),
    ]


@dataclass(frozen=True)
class Preset:
    """A named scene + one trajectory per vehicle, with its nominal frame count."""

    name: str
    description: str
    default_frames: int
    make_scene: Callable[[], Scene]
    make_trajectories: Callable[[], list[RigidTrajectory]]

    @property
    def vehicle_count(self) -> int:
        return len(self.make_trajectories())


PRESETS: dict[str, Preset] = {
    "xyz": Preset(
        "xyz", "hand-held, facing the desk, slow translations along x, y, z", 600, lab_scene, _xyz
    ),
    "floor": Preset(
        "floor", "hand-held, looking down, sweeping over the textured floor", 600, lab_scene, _floor
    ),
    "mav": Preset(
        "mav",
        "quadrotor, downward sensor: take-off, loops, climb 0.5 -> 2.5 m",
        900,
        lab_scene,
        _mav,
    ),
    "two_vehicles": Preset(
        "two_vehicles",
        "two quadrotors flying different loops over the same floor",
        600,
        lab_scene,
        _two_vehicles,
    ),
}


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (see :data:`PRESETS`)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown synth preset {name!r}; choose one of {', '.join(PRESETS)}"
        ) from None
