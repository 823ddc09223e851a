"""Synthetic downward camera images of the cylinder (rendered with :mod:`mavcore.synth`),
for the tracker in the loop.

The servo frame (X along the planar x, Y along the cylinder axis, Z up) is mapped onto the
synth world by a rotation that takes Y to the synth z axis, because synth cylinders stand
along it. The rendered geometry is exact either way; the servo "up" is turned towards the
horizontal part of synth's fixed light direction (0.35, 0.25, 1), so the cylinder is lit
from the camera side as it would be under a ceiling light. A textured plane lies
``background_depth`` below the cylinder axis."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mavcore.camera import PinholeCamera
from mavcore.servo.geometry import CylinderGeometry, measured_from_virtual, pitch_rotation
from mavcore.servo.simulation import Measure
from mavcore.servo.tracker import CylinderTracker, TrackerOptions

FloatArray = NDArray[np.float64]

_UP = np.array([0.35, 0.25, 0.0]) / np.hypot(0.35, 0.25)
# Columns: images of the servo X, Y, Z axes in the synth world (X = Y x Z, right-handed).
SERVO_TO_SYNTH = np.column_stack([np.cross([0.0, 0.0, 1.0], _UP), [0.0, 0.0, 1.0], _UP])


def default_camera() -> PinholeCamera:
    """320x240 undistorted camera, f = 300 px (about 56° across the cylinder)."""
    return PinholeCamera(
        fx=300.0, fy=300.0, cx=159.5, cy=119.5, width=320, height=240, name="servo_down"
    )


def camera_pose(r_rel: FloatArray, theta: float) -> FloatArray:
    """T_world_cam (synth world) of the downward camera at planar position r_rel (relative to
    the cylinder axis) and pitch θ. Camera axes: x = -body x, y = body y (the cylinder axis),
    z = -body z, with body x, z = R(θ) e_1, R(θ) e_2 in the x-z plane."""
    R2 = pitch_rotation(theta)
    bx = np.array([R2[0, 0], 0.0, R2[1, 0]])
    bz = np.array([R2[0, 1], 0.0, R2[1, 1]])
    R_servo_cam = np.column_stack([-bx, [0.0, 1.0, 0.0], -bz])
    T = np.eye(4)
    T[:3, :3] = SERVO_TO_SYNTH @ R_servo_cam
    T[:3, 3] = SERVO_TO_SYNTH @ np.array([r_rel[0], 0.0, r_rel[1]])
    return T


@dataclass
class CylinderCamera:
    """Renders what the vehicle's camera sees: a textured cylinder of radius R_t in front of a
    textured background, with Gaussian image noise (grey levels)."""

    geometry: CylinderGeometry
    camera: PinholeCamera = field(default_factory=default_camera)
    cylinder_texture: str = "page"
    background_texture: str = "hubble_deep_field"
    background_depth: float = 0.6
    length: float = 4.0
    cylinder_tile: float = 0.3
    noise_levels: float = 2.0
    seed: int = 0

    def __post_init__(self) -> None:
        from mavcore.synth import Cylinder, Scene, TexturedPlane

        h = self.length
        cyl = Cylinder(
            base=(0.0, 0.0, -h / 2),
            radius=self.geometry.radius,
            height=h,
            texture=self.cylinder_texture,
            tile=self.cylinder_tile,
        )
        ground = TexturedPlane(
            center=tuple(-self.background_depth * SERVO_TO_SYNTH[:, 2]),
            x_axis=tuple(SERVO_TO_SYNTH[:, 0]),
            y_axis=(0.0, 0.0, 1.0),
            size=(8.0, 8.0),
            texture=self.background_texture,
            tile=1.0,
        )
        self.scene = Scene([ground, cyl], name="servo_cylinder")
        self._rng = np.random.default_rng(self.seed)

    def render(self, r_rel: FloatArray, theta: float) -> NDArray[np.uint8]:
        """Grey uint8 image at planar position r_rel (relative to the cylinder) and pitch θ."""
        from mavcore.synth.render import add_image_noise, render_hits, to_uint8

        rgb, _ = render_hits(self.scene, self.camera, camera_pose(np.asarray(r_rel, float), theta))
        rgb = add_image_noise(rgb, self.noise_levels, self._rng)
        grey = to_uint8(rgb @ np.array([0.299, 0.587, 0.114], np.float32))
        return np.ascontiguousarray(grey)

    def true_edges_px(self, r_rel: FloatArray, theta: float) -> FloatArray:
        """Exact edge columns (left, right) at the principal row: Γ, then (2.54) inverted."""
        vm = measured_from_virtual(self.geometry.gamma(r_rel) / self.geometry.focal, theta)
        return self.camera.cx + self.camera.fx * np.sort(vm)


def tracker_measure(
    camera_sim: CylinderCamera,
    options: TrackerOptions | None = None,
    log: list | None = None,
    keep_every: int = 0,
) -> Measure:
    """A :data:`~mavcore.servo.simulation.Measure` that renders the frame and runs the C++
    ViSP tracker on it: returns (v_1,m, v_2,m) = (x_right, x_left) or None when lost.
    ``log`` collects (t, true edges px, tracked edges px or None, tracker seconds, image or
    None) per frame; the image is kept every ``keep_every`` frames (0: never)."""
    import time

    tracker = CylinderTracker(camera_sim.camera, options)
    count = [0]

    def measure(t: float, r_rel: FloatArray, theta: float) -> FloatArray | None:
        img = camera_sim.render(r_rel, theta)
        t0 = time.perf_counter()
        e = tracker.track(img)
        elapsed = time.perf_counter() - t0
        if log is not None:
            keep = keep_every > 0 and count[0] % keep_every == 0
            log.append(
                (
                    t,
                    camera_sim.true_edges_px(r_rel, theta),
                    e.u.copy() if e.ok else None,
                    elapsed,
                    img if keep else None,
                )
            )
        count[0] += 1
        if not e.ok:
            return None
        return np.array([e.x[1], e.x[0]])  # v_1 > v_2: the right edge is v_1

    return measure


def plot_tracked_frames(log: list, path, columns: int = 4) -> bool:
    """PNG montage of kept frames with the exact (green) and tracked (red) edges; False if
    no frame was kept."""
    from mavcore.report import pyplot

    plt = pyplot()

    frames = [entry for entry in log if entry[4] is not None]
    if not frames:
        return False
    step = max(1, len(frames) // columns)
    frames = frames[::step][:columns]
    fig, axes = plt.subplots(1, len(frames), figsize=(3.2 * len(frames), 2.8), squeeze=False)
    for ax, (t, truth, tracked, _, img) in zip(axes[0], frames):
        ax.imshow(img, cmap="gray", vmin=0, vmax=255)
        for u in truth:
            ax.axvline(u, color="lime", lw=1.0)
        if tracked is not None:
            for u in tracked:
                ax.axvline(u, color="red", lw=0.8, ls="--")
        ax.set_title(f"t = {t:.2f} s", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("rendered frames: exact edges (green) and ViSP tracker (red, dashed)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


__all__ = [
    "CylinderCamera",
    "camera_pose",
    "default_camera",
    "tracker_measure",
    "plot_tracked_frames",
    "SERVO_TO_SYNTH",
]
