"""The synthetic lab scene and the trajectory presets.

The room (6 x 5 x 3 m, origin at the floor centre, z up) has photo-textured walls,
floor and ceiling, posters, rugs, a desk with objects, boxes and a pillar, so that every
view holds texture and depth structure, and the surfaces a Kinect struggles with: a
glossy black monitor and a black fabric box (no depth), a metal pillar and a laminated
rug (saturated along their normal), a dark doormat, and a weakly textured, glossy
whiteboard. Presets are modelled on TUM RGB-D and 7-Scenes sequences and on the flights
of thesis 3.4 (downward-looking sensor, 2.5 x 2 m area, altitude 0.5 -> 2.5 m, speed
<= 0.6 m/s); every one moves enough in its first 300 frames (10 s) for a keyframe SLAM
to insert ten keyframes or more (``xyz``, back and forth over the same views, nine):

- ``xyz``: hand-held, facing the desk, back-and-forth translations of +-20 cm along x,
  then y, then z, turning a little.
- ``floor``: hand-held, looking down, sweeping over the textured floor.
- ``mav``: quadrotor with a downward sensor: rests at 0.5 m, takes off, flies loops
  while climbing to 2.5 m.
- ``two_vehicles``: two quadrotors flying different loops over the same floor (thesis
  Table 3.3, cooperative mapping); one sequence folder per vehicle.
- ``handheld``: starts on the weakly textured whiteboard, then turns fast (yaw rate up
  to 60 deg/s) to the textured walls and back, with hand tremor.
- ``coop_a`` ... ``coop_d``: the four two-vehicle flights of thesis Fig 3.10 (Table 3.3):
  (a) vehicle 2 takes off 3 s after vehicle 1 from another pad, follows part of its
  path and lands elsewhere; (b) both take off from the same pad and map opposite
  halves; (c) as (b), vehicle 2 dropping 0.8 m and climbing back quickly; (d) vehicle 2
  takes off as vehicle 1 lands, from a pad inside the mapped area. The second vehicle's
  first frame is ``Preset.vehicle_start_s`` later.
- ``kidnap``: maps the desk side of the room in a sweep, then the lens is covered
  (:data:`KIDNAP_BLACKOUT_S`) while the camera is carried to a view of the mapped part
  chosen by the seed (another position and orientation), where it goes on moving.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mavcore.geometry import make_pose
from mavcore.synth.scene import MATTE, Box, Cylinder, Material, Scene, TexturedPlane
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


# Surfaces a Kinect reads badly (IR reflectances of black plastic / fabric 0.03-0.06,
# white paint 0.8; gloss lobes of a few degrees).
GLOSSY_BLACK = Material(albedo=0.6, ir_reflectance=0.04, specular=0.5, gloss_deg=12.0)
BLACK_FABRIC = Material(albedo=0.2, ir_reflectance=0.04)
DARK_MAT = Material(albedo=0.3, ir_reflectance=0.06)
METAL = Material(albedo=0.9, ir_reflectance=0.35, specular=0.6, gloss_deg=15.0)
LAMINATED = Material(ir_reflectance=0.7, specular=0.3, gloss_deg=6.0)
WHITEBOARD = Material(albedo=1.1, contrast=0.2, ir_reflectance=0.85, specular=0.3, gloss_deg=6.0)


def _wall(center, x_axis, size, texture, tile):
    # Photo rows run downward on vertical surfaces so the pictures stand upright.
    return TexturedPlane(center, x_axis, (0.0, 0.0, -1.0), size, texture, tile)


def _poster(center, x_axis, size, texture):
    return TexturedPlane(center, x_axis, (0.0, 0.0, -1.0), size, texture, None)


def _rug(center, size, texture, angle=0.0, material=MATTE):
    c, s = np.cos(angle), np.sin(angle)
    return TexturedPlane(center, (c, s, 0.0), (-s, c, 0.0), size, texture, None, material=material)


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
        # A whiteboard: weakly textured (faint marker traces: a tenth of the corners of
        # the photographs) and glossy.
        TexturedPlane(
            (1.3, -hy + eps, 1.45),
            (-1.0, 0.0, 0.0),
            (0.0, 0.0, -1.0),
            (2.0, 1.2),
            "page",
            None,
            material=WHITEBOARD,
        ),
        # Rugs under the flight area.
        _rug((-0.5, -0.3, eps), (1.2, 1.2), "astronaut", 0.2),
        _rug((0.8, -0.6, eps), (1.0, 0.67), "rocket", -0.3),
        _rug((0.3, 0.9, eps), (1.1, 0.73), "coffee", 0.5),
        _rug((-1.4, 0.9, eps), (0.9, 0.6), "chelsea", -0.1),
        _rug((1.6, 0.8, eps), (0.8, 0.8), "retina", 0.0, LAMINATED),
        _rug((0.0, -1.4, eps), (0.9, 0.6), "gravel", 0.1, DARK_MAT),
        # Desk against the +x wall with things on it.
        Box((2.4, 0.0, 0.375), (0.8, 1.6, 0.75), 0.0, "immunohistochemistry", 0.6),
        _rug((2.4, 0.0, 0.75 + eps), (1.1, 0.7), "coffee", np.pi / 2),
        Box((2.3, -0.5, 0.85), (0.25, 0.35, 0.2), 0.2, "camera", 0.3),
        Box((2.45, 0.45, 0.80), (0.3, 0.22, 0.1), -0.3, "text", 0.25),
        # A monitor at the back of the desk: glossy black.
        Box((2.7, 0.0, 1.0), (0.05, 0.6, 0.4), 0.0, "hubble_deep_field", 0.6, GLOSSY_BLACK),
        Cylinder((2.15, 0.15, 0.75), 0.05, 0.14, "rocket", 0.3),
        # Floor clutter around the flight area.
        Box((-2.1, 1.6, 0.3), (0.8, 0.6, 0.6), 0.4, "brick", 0.5, BLACK_FABRIC),
        Box((1.8, -1.7, 0.25), (0.6, 0.5, 0.5), -0.2, "coins", 0.4),
        # Low objects under the flight area give the downward views depth structure.
        Box((0.9, 0.45, 0.1), (0.4, 0.3, 0.2), 0.6, "grass", 0.4),
        Box((-0.7, 0.55, 0.125), (0.35, 0.35, 0.25), 0.3, "brick", 0.4),
        Box((0.2, -0.1, 0.06), (0.5, 0.3, 0.12), -0.4, "coins", 0.3),
        Cylinder((-0.9, -0.7, 0.0), 0.12, 0.3, "camera", 0.3),
        Cylinder((-2.0, -1.5, 0.0), 0.3, 1.5, "rocket", 0.8, METAL),
        Cylinder((-0.3, 1.7, 0.0), 0.15, 0.8, "coins", 0.4),
    ]
    return Scene(prims, name="lab")


def _ramp(t0: float, t1: float) -> MinJerkStep:
    return MinJerkStep(0.0, 1.0, t0, t1)


def _axis_window(center: float, period: float) -> Signal:
    """Smooth periodic bump (raised cosine cubed) peaking at ``center`` every ``period``."""
    raised = 0.5 + Sine(0.5, 1.0 / period, np.pi / 2 - 2 * np.pi * center / period)
    return raised * raised * raised


def _xyz(seed: int = 0) -> list[RigidTrajectory]:
    # As TUM fr1/xyz, faster: the camera moves back and forth along one axis after the
    # other (x, then y, then z, each for 3 s of a 9 s cycle), +-20 cm at 0.45 Hz, while
    # looking at the desk and turning by up to 8 degrees.
    env = _ramp(0.0, 1.0)
    period = 9.0
    return [
        RigidTrajectory(
            x=0.9 + env * Sine(0.2, 0.45) * _axis_window(2.0, period),
            y=Const(0.0) + env * Sine(0.2, 0.45) * _axis_window(5.0, period),
            z=1.3 + env * Sine(0.15, 0.45) * _axis_window(8.0, period),
            roll=env * Sine(np.deg2rad(3.0), 0.23),
            pitch=np.deg2rad(14.0) + env * Sine(np.deg2rad(5.0), 0.19),
            yaw=env * Sine(np.deg2rad(8.0), 0.13, 0.3),
            T_body_cam=T_BODY_CAM_HANDHELD,
            duration=20.0,
        )
    ]


def _floor(seed: int = 0) -> list[RigidTrajectory]:
    env = _ramp(0.0, 1.5)
    return [
        RigidTrajectory(
            x=Const(0.0) + env * Sine(1.0, 0.07),
            y=Const(0.0) + env * Sine(0.35, 0.17),
            z=1.1 + env * Sine(0.1, 0.21),
            roll=env * Sine(np.deg2rad(6.0), 0.17),
            pitch=env * Sine(np.deg2rad(6.0), 0.13, 1.0),
            yaw=env * Sine(0.5, 0.09),
            T_body_cam=T_BODY_CAM_HANDHELD_DOWN,
            duration=20.0,
        )
    ]


def _handheld(seed: int = 0) -> list[RigidTrajectory]:
    # Starts 1.25 m in front of the whiteboard (weakly textured, filling the view), then
    # swings towards the textured walls and back: yaw +-28 deg at 0.27 Hz and +-3.5 deg
    # at 0.61 Hz reach 60 deg/s together, the tremor of a hand (2-3 Hz, a few tenths of a
    # degree) on top.
    env = _ramp(0.7, 1.7)
    yaw_swing = Sine(np.deg2rad(28.0), 0.27) + Sine(np.deg2rad(3.5), 0.61, 1.0)
    return [
        RigidTrajectory(
            x=1.3 + env * Sine(0.3, 0.11),
            y=Const(-1.25) + env * Sine(0.12, 0.17, 0.5),
            z=1.45 + env * Sine(0.1, 0.23),
            roll=env * (Sine(np.deg2rad(4.0), 0.19) + Sine(np.deg2rad(0.3), 2.3)),
            pitch=env * (Sine(np.deg2rad(8.0), 0.15, 0.7) + Sine(np.deg2rad(0.4), 2.9)),
            yaw=Const(-np.pi / 2) + env * (yaw_swing + Sine(np.deg2rad(0.4), 2.1)),
            T_body_cam=T_BODY_CAM_HANDHELD,
            duration=20.0,
        )
    ]


# Kidnap: the lens is covered over this trajectory-time window (s); the camera is
# carried meanwhile from the end of its mapping sweep to a relocation target.
KIDNAP_BLACKOUT_S = (6.0, 7.0)
# The target is a pose of the sweep between these times, moved and turned a little.
_KIDNAP_REFERENCE_S = (0.8, 3.2)


def kidnap_target(seed: int) -> dict[str, float]:
    """The seed's relocation target: the sweep time whose view it revisits and its
    offsets (m, rad) from the sweep's pose then."""
    rng = np.random.default_rng([seed, 4_000_037])
    return {
        "reference_s": float(rng.uniform(*_KIDNAP_REFERENCE_S)),
        "dx": float(rng.uniform(-0.1, 0.1)),
        "dy": float(rng.uniform(-0.1, 0.1)),
        "dz": float(rng.uniform(-0.08, 0.08)),
        "droll": float(np.deg2rad(rng.uniform(-3.0, 3.0))),
        "dpitch": float(np.deg2rad(rng.uniform(-4.0, 4.0))),
        "dyaw": float(np.deg2rad(rng.uniform(-6.0, 6.0))),
        "phase": float(rng.uniform(0.0, 2.0 * np.pi)),
    }


def _kidnap(seed: int = 0) -> list[RigidTrajectory]:
    # Mapping: a sweep along the desk side of the room (y +0.8 -> -0.8 m while turning
    # from +30 to -30 deg). During the blackout a minimum-jerk carry (analytic, so the
    # IMU stays exact) blends into the relocated motion: the target pose with a small
    # hand-held motion on top.
    sweep_y = MinJerkStep(0.8, -0.8, 0.3, 5.7)
    sweep_yaw = MinJerkStep(np.deg2rad(30.0), np.deg2rad(-30.0), 0.3, 5.7)
    mapping = {
        "x": 0.8 + Sine(0.12, 0.21),
        "y": sweep_y + 0.0,
        "z": 1.35 + Sine(0.1, 0.3),
        "roll": Sine(np.deg2rad(2.0), 0.23),
        "pitch": np.deg2rad(12.0) + Sine(np.deg2rad(4.0), 0.17),
        "yaw": sweep_yaw + 0.0,
    }
    target = kidnap_target(seed)
    t_ref = np.array([target["reference_s"]])
    phase = target["phase"]
    relocated = {
        "x": float(mapping["x"](t_ref)[0]) + target["dx"] + Sine(0.05, 0.37, phase),
        "y": float(mapping["y"](t_ref)[0]) + target["dy"] + Sine(0.05, 0.29, phase + 1.0),
        "z": float(mapping["z"](t_ref)[0]) + target["dz"] + Sine(0.03, 0.41, phase + 2.0),
        "roll": float(mapping["roll"](t_ref)[0]) + target["droll"] + Sine(0.02, 0.31, phase),
        "pitch": float(mapping["pitch"](t_ref)[0])
        + target["dpitch"]
        + Sine(0.03, 0.27, phase + 0.5),
        "yaw": float(mapping["yaw"](t_ref)[0]) + target["dyaw"] + Sine(0.05, 0.23, phase + 1.5),
    }
    carry = MinJerkStep(0.0, 1.0, *KIDNAP_BLACKOUT_S)
    stay = 1.0 + (-1.0) * carry
    axes = {k: mapping[k] * stay + relocated[k] * carry for k in mapping}
    return [RigidTrajectory(**axes, T_body_cam=T_BODY_CAM_HANDHELD, duration=20.0)]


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


def _mav(seed: int = 0) -> list[RigidTrajectory]:
    # Rest at the landing altitude (sensor 0.52 m above the floor) for 0.5 s, then take
    # off: loops in a 2 x 1.6 m area while the altitude climbs to 2.5 m (thesis 3.4).
    return [
        _loop(
            0.0,
            0.0,
            1.0,
            0.8,
            13.0,
            z=MinJerkStep(0.55, 2.5, 0.5, 24.0),
            env=_ramp(0.5, 6.5),
            yaw=_ramp(0.5, 6.5) * Sine(0.6, 0.05),
        )
    ]


def _two_vehicles(seed: int = 0) -> list[RigidTrajectory]:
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


# Pad altitude of the sensor (landed) and cruise altitude of the Fig 3.10 flights.
_PAD_Z, _CRUISE_Z = 0.55, 1.2


def _leg_duration(distance: float) -> float:
    """Rest-to-rest minimum-jerk leg within thesis 3.4's limits: peak speed
    1.875 d / T <= 0.6 m/s and peak acceleration 5.77 d / T^2 <= 0.8 m/s^2."""
    return max(1.0, 3.2 * distance, 2.7 * np.sqrt(distance))


def _flight(
    pad: tuple[float, float],
    take_off_s: float,
    waypoints: Sequence[tuple[float, ...]],
    yaw: float,
    wobble: float,
) -> RigidTrajectory:
    """A waypoint flight of a quadrotor with a downward sensor: at rest on ``pad``
    (x, y at the landed altitude) until ``take_off_s``, then rest-to-rest legs to each
    waypoint ``(x, y, z)`` (or ``(x, y, z, seconds)`` for a leg of that duration,
    faster than the limits), along minimum-jerk profiles; a small tilt wobble and yaw
    sway on top (phase ``wobble``)."""
    x: Signal = Const(pad[0])
    y: Signal = Const(pad[1])
    z: Signal = Const(_PAD_Z)
    prev = np.array([pad[0], pad[1], _PAD_Z])
    t = take_off_s
    for w in waypoints:
        point = np.array(w[:3])
        duration = w[3] if len(w) > 3 else _leg_duration(float(np.linalg.norm(point - prev)))
        for axis, d in zip("xyz", point - prev):
            if abs(d) > 0:
                step = MinJerkStep(0.0, float(d), t, t + duration)
                x, y, z = (
                    (x + step, y, z)
                    if axis == "x"
                    else (x, y + step, z)
                    if axis == "y"
                    else (x, y, z + step)
                )
        prev, t = point, t + duration
    env = _ramp(take_off_s, take_off_s + 2.0)
    return RigidTrajectory(
        x=x,
        y=y,
        z=z,
        roll=env * Sine(np.deg2rad(3.0), 0.31, wobble),
        pitch=env * Sine(np.deg2rad(3.0), 0.23, wobble + 1.0),
        yaw=Const(yaw) + env * Sine(0.04, 0.2, wobble),
        T_body_cam=T_BODY_CAM_MAV,
        duration=max(20.0, t + 1.0),
    )


def _coop_vehicle1() -> RigidTrajectory:
    # Vehicle 1 of (a) and (d): take-off at 0.5 s, a loop round the centre of the area
    # (0.7 x 0.9 m), back down to 0.7 m at about 12 s.
    c = _CRUISE_Z
    loop = [(-0.4, -0.5, c), (0.3, -0.5, c), (0.3, 0.4, c), (-0.4, 0.4, c), (-0.4, 0.4, 0.7)]
    return _flight((-0.4, -0.5), 0.5, loop, 0.0, 0.0)


def _coop_a(seed: int = 0) -> list[RigidTrajectory]:
    # Vehicle 2 (first frame at 3 s) takes off from its own pad right of vehicle 1's
    # loop, joins the loop's right side and follows it, then lands elsewhere.
    c = _CRUISE_Z
    path = [(0.7, 0.0, c), (0.3, -0.2, c), (0.3, 0.4, c), (-0.2, 0.4, c), (0.7, 0.7, c)]
    return [_coop_vehicle1(), _flight((0.7, 0.0), 3.2, [*path, (0.7, 0.7, 0.7)], 0.05, 2.0)]


def _coop_opposite(drop: bool) -> list[RigidTrajectory]:
    # Both take off from the pad at (0, -0.6); vehicle 1 maps the left half, vehicle 2
    # (first frame at 2.7 s, when vehicle 1 has left the pad) the right half.
    c = _CRUISE_Z
    left = [(0.0, -0.6, c), (-0.8, -0.6, c), (-0.8, 0.5, c), (0.0, 0.5, c), (0.0, 0.5, 0.7)]
    # Thesis Fig 3.10c: vehicle 2 cruises at 1.6 m, drops 0.8 m and climbs back, 1.3 s
    # each way (the Kinect reads from 0.5 m).
    h = c + 0.4 if drop else c
    right: list[tuple[float, ...]] = [(0.0, -0.6, h), (0.8, -0.6, h)]
    if drop:
        right += [(0.8, -0.6, h - 0.8, 1.3), (0.8, -0.6, h, 1.3)]
    right += [(0.8, 0.5, h)]
    right += [(0.1, 0.5, h), (0.1, 0.5, 0.7)]
    return [_flight((0.0, -0.6), 0.5, left, 0.0, 0.0), _flight((0.0, -0.6), 3.0, right, 0.05, 2.0)]


def _coop_d(seed: int = 0) -> list[RigidTrajectory]:
    # Vehicle 2 (first frame at 10 s, vehicle 1 descending to land) takes off from a
    # pad inside vehicle 1's loop.
    c = _CRUISE_Z
    path = [(0.0, 0.0, c), (0.3, 0.4, c), (-0.3, 0.4, c), (0.8, 0.7, c), (0.8, 0.7, 0.7)]
    return [_coop_vehicle1(), _flight((0.0, 0.0), 10.2, path, 0.05, 2.0)]


@dataclass(frozen=True)
class Preset:
    """A named scene + one trajectory per vehicle (a function of the recipe's seed, which
    only ``kidnap`` uses), its nominal frame count, the motion limits it keeps (thesis
    3.4's flight limits for the quadrotors, a hand's for the hand-held presets) and the
    window, if any, in which the lens is covered."""

    name: str
    description: str
    default_frames: int
    make_scene: Callable[[], Scene]
    make_trajectories: Callable[..., list[RigidTrajectory]]
    max_speed_m_s: float = 0.6
    max_acceleration_m_s2: float = 0.8
    blackout_s: tuple[float, float] | None = None  # lens covered (trajectory time, s)
    vehicle_start_s: tuple[float, ...] = ()  # per vehicle, its first frame's delay (s)

    @property
    def vehicle_count(self) -> int:
        return len(self.make_trajectories())


# A hand carrying a Kinect: up to 1 m/s and 3 m/s^2 (the kidnap carry, under cover, more).
_HAND: dict[str, Any] = {"max_speed_m_s": 1.0, "max_acceleration_m_s2": 3.0}

PRESETS: dict[str, Preset] = {
    "xyz": Preset(
        "xyz",
        "hand-held, facing the desk, translations of +-20 cm along x, y, z",
        600,
        lab_scene,
        _xyz,
        **_HAND,
    ),
    "floor": Preset(
        "floor",
        "hand-held, looking down, sweeping over the textured floor",
        600,
        lab_scene,
        _floor,
        **_HAND,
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
    "handheld": Preset(
        "handheld",
        "hand-held, starts on a weakly textured whiteboard, fast turns (60 deg/s)",
        450,
        lab_scene,
        _handheld,
        **_HAND,
    ),
    "coop_a": Preset(
        "coop_a",
        "Fig 3.10a: vehicle 2 takes off later elsewhere, follows part of vehicle 1's path",
        420,
        lab_scene,
        _coop_a,
        vehicle_start_s=(0.0, 3.0),
    ),
    "coop_b": Preset(
        "coop_b",
        "Fig 3.10b: both take off from one pad and map opposite halves",
        420,
        lab_scene,
        lambda seed=0: _coop_opposite(drop=False),
        vehicle_start_s=(0.0, 2.7),
    ),
    "coop_c": Preset(
        "coop_c",
        "Fig 3.10c: as coop_b, vehicle 2 drops 0.8 m and climbs back quickly",
        420,
        lab_scene,
        lambda seed=0: _coop_opposite(drop=True),
        max_speed_m_s=1.2,
        max_acceleration_m_s2=2.8,
        vehicle_start_s=(0.0, 2.7),
    ),
    "coop_d": Preset(
        "coop_d",
        "Fig 3.10d: vehicle 2 takes off as vehicle 1 lands, inside the mapped area",
        420,
        lab_scene,
        _coop_d,
        vehicle_start_s=(0.0, 10.0),
    ),
    "kidnap": Preset(
        "kidnap",
        "maps the desk side, lens covered 1 s while carried elsewhere in the mapped part",
        300,
        lab_scene,
        _kidnap,
        max_speed_m_s=3.0,
        max_acceleration_m_s2=12.0,
        blackout_s=KIDNAP_BLACKOUT_S,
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
