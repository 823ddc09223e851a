"""Rigid-body helpers shared by every capability.

Conventions (used everywhere in mavcore):
- A pose ``T_a_b`` is a 4x4 homogeneous matrix mapping coordinates in frame b to
  frame a: ``p_a = T_a_b @ p_b``. ``T_world_cam`` is the camera pose in the world.
- Quaternions are ``(qx, qy, qz, qw)`` as in the TUM format, unit norm, qw >= 0
  not enforced.
- Camera frame: x right, y down, z forward (optical axis), as OpenCV.
- World frames: the registry below (:data:`WORLD_FRAMES`) names every world mavcore
  works in, with its vertical; gravity is :data:`GRAVITY_M_S2` everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


def scipy_rotation() -> type[Rotation]:
    """scipy's Rotation, imported on first use: scipy.spatial takes seconds to import
    (sparse matrices, kd-tree, qhull) and many commands never rotate (``mavcore serve``,
    ``--help``), so a restarted map server is up sooner."""
    from scipy.spatial.transform import Rotation

    return Rotation


#: Magnitude of gravity (m/s^2): the 9.81 of the thesis' gravity vector g = (0, 0, 9.81).
GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class WorldFrame:
    """A world frame of mavcore: its name, where it is used, and its vertical."""

    name: str
    up: tuple[float, float, float]  # unit vector against gravity, in this frame
    description: str

    @property
    def up_vector(self) -> FloatArray:
        return np.array(self.up, dtype=float)

    @property
    def gravity(self) -> FloatArray:
        """The gravity acceleration vector in this frame (m/s^2, pointing down)."""
        return -GRAVITY_M_S2 * self.up_vector


#: z up: mavcore.synth scenes, TUM and EuRoC (Vicon) ground truth, the fusion
#: scenario of thesis 4 and the planar servo world (x forward, z up, y out of the plane).
Z_UP = WorldFrame("z_up", (0.0, 0.0, 1.0), "synth, TUM/EuRoC ground truth, fusion, servo")
#: North-east-down: the corridor world of (1.1) (x along the corridor, y right, z down).
NED = WorldFrame("ned", (0.0, 0.0, -1.0), "flow corridor of thesis 2.3, (1.1)")
#: The SLAM's world is its first camera (x right, y down, z forward), taken as level.
FIRST_CAMERA = WorldFrame("first_camera", (0.0, -1.0, 0.0), "SLAM world: its first camera")
WORLD_FRAMES: dict[str, WorldFrame] = {f.name: f for f in (Z_UP, NED, FIRST_CAMERA)}

#: T_zup_ned: NED coordinates into the z-up world, a half turn about x.
T_ZUP_NED = np.diag([1.0, -1.0, -1.0, 1.0])


def make_pose(R: ArrayLike, t: ArrayLike) -> FloatArray:
    """4x4 pose from a 3x3 rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


def invert_pose(T: ArrayLike) -> FloatArray:
    """Inverse of a rigid 4x4 pose (or an (N, 4, 4) stack) without a general inverse."""
    T = np.asarray(T, dtype=float)
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def quat_to_rotation(q_xyzw: ArrayLike) -> FloatArray:
    """Rotation matrix (or stack) from quaternion(s) (qx, qy, qz, qw)."""
    return scipy_rotation().from_quat(np.asarray(q_xyzw, dtype=float)).as_matrix()


def rotation_to_quat(R: ArrayLike) -> FloatArray:
    """Quaternion(s) (qx, qy, qz, qw) of rotation matrix (or stack) R."""
    return scipy_rotation().from_matrix(np.asarray(R, dtype=float)).as_quat()


def pose_from_tum(row: ArrayLike) -> FloatArray:
    """Pose from (tx, ty, tz, qx, qy, qz, qw)."""
    row = np.asarray(row, dtype=float)
    return make_pose(quat_to_rotation(row[3:7]), row[:3])


def pose_to_tum(T: ArrayLike) -> FloatArray:
    """(tx, ty, tz, qx, qy, qz, qw) of a 4x4 pose."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[:3, 3], rotation_to_quat(T[:3, :3])])


def skew(v: ArrayLike) -> FloatArray:
    """Cross-product matrix [v]x, so that skew(a) @ b == cross(a, b)."""
    x, y, z = np.asarray(v, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def euler_zyx_to_rotation(roll: float, pitch: float, yaw: float) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll): the standard yaw-pitch-roll matrix (thesis 4.1)."""
    return scipy_rotation().from_euler("ZYX", [yaw, pitch, roll]).as_matrix()


def rotation_to_euler_zyx(R: ArrayLike) -> FloatArray:
    """(roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    yaw, pitch, roll = scipy_rotation().from_matrix(np.asarray(R, dtype=float)).as_euler("ZYX")
    return np.array([roll, pitch, yaw])


def rotation_angle(R: ArrayLike) -> float:
    """Angle (rad) of a rotation matrix, robust near 0 and pi."""
    return float(scipy_rotation().from_matrix(np.asarray(R, dtype=float)).magnitude())
