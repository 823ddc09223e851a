"""Camera in the loop for the corridor: the walls are photo-textured rectangles rendered
by :func:`mavcore.synth.render_rgbd`, and features come from the real Shi-Tomasi +
pyramidal LK pipeline of :mod:`mavcore.flow.optical_flow`.

Two pinhole cameras look sideways-forward (the thesis used one omnidirectional camera;
two wide pinholes cover the lateral RoI of (2.16) on both sides). The corridor frame of
:mod:`mavcore.flow.corridor` is NED-like (z down); :mod:`mavcore.synth` scenes are z up,
so poses pass through a half turn about x.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from mavcore.camera import PinholeCamera
from mavcore.flow.corridor_world import Corridor
from mavcore.flow.optical_flow import FlowConfig, detect_shi_tomasi, pixels_to_bearings, track_lk
from mavcore.geometry import T_ZUP_NED
from mavcore.synth import Scene, TexturedPlane, render_rgbd

FloatArray = NDArray[np.float64]
# Corridor (z down) to synth (z up) world.
T_SYNTH_NED = T_ZUP_NED
# Non-periodic photographs only: on brick or text LK can lock onto the wrong repeat of
# the pattern and still pass the forward-backward check.
WALL_TEXTURES = ("gravel", "grass", "moon", "coffee", "chelsea", "astronaut")


def corridor_scene(corridor: Corridor, wall_height: float = 3.0, tile: float = 1.0) -> Scene:
    """One textured rectangle per wall segment, centred on the flight altitude."""
    planes = []
    for w, wall in enumerate(corridor.walls()):
        for i in range(len(wall) - 1):
            a = np.array([wall[i, 0], -wall[i, 1]])  # synth (x, y)
            b = np.array([wall[i + 1, 0], -wall[i + 1, 1]])
            length = float(np.linalg.norm(b - a))
            ex = np.append((b - a) / length, 0.0)
            centre = np.append(0.5 * (a + b), 0.0)
            texture = WALL_TEXTURES[(2 * i + w) % len(WALL_TEXTURES)]
            planes.append(
                TexturedPlane(
                    tuple(centre), tuple(ex), (0.0, 0.0, -1.0), (length, wall_height), texture, tile
                )
            )
    # Floor and ceiling: no black background, so no spurious corners on wall edges.
    left, right = corridor.walls()
    ys = -np.concatenate([left[:, 1], right[:, 1]])
    x0, x1 = corridor.x[0] - 5.0, corridor.x[-1] + 5.0
    centre_y, span_y = 0.5 * (ys.min() + ys.max()), ys.max() - ys.min() + 2.0
    for z, texture in ((-0.5 * wall_height, "gravel"), (0.5 * wall_height, "moon")):
        planes.append(
            TexturedPlane(
                (0.5 * (x0 + x1), centre_y, z),
                (1.0, 0.0, 0.0),
                (0.0, 1.0, 0.0),
                (x1 - x0, span_y),
                texture,
                2.0 * tile,
            )
        )
    return Scene(planes, name=f"corridor-{corridor.name}")


def side_camera_rotation(yaw: float) -> FloatArray:
    """``R_body_cam`` of a camera whose optical axis is yawed by ``yaw`` (rad, + right) from
    the body x axis, image rows downward (body: x forward, y right, z down)."""
    z = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    y = np.array([0.0, 0.0, 1.0])
    return np.column_stack([np.cross(y, z), y, z])


def wide_camera(hfov_deg: float = 110.0, width: int = 640, height: int = 400) -> PinholeCamera:
    fx = 0.5 * width / np.tan(np.radians(hfov_deg) / 2)
    return PinholeCamera(
        fx, fx, (width - 1) / 2, (height - 1) / 2, width, height, name=f"wide{hfov_deg:g}"
    )


@dataclass
class _CameraState:
    camera: PinholeCamera
    R_body_cam: FloatArray
    gray: NDArray | None = None
    pts: NDArray = field(default_factory=lambda: np.zeros((0, 2), np.float32))
    ids: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))


class CameraSensor:
    """Callable sensor for :func:`mavcore.flow.corridor.run_corridor`: renders each camera,
    tracks the previous features with LK (forward-backward checked), tops them up with
    new Shi-Tomasi corners and returns ``(ids, unit vectors in the body frame)``."""

    def __init__(
        self,
        corridor: Corridor,
        rng: np.random.Generator,
        camera_yaw_deg: float = 65.0,
        camera: PinholeCamera | None = None,
        image_noise: float = 2.0,
        flow: FlowConfig | None = None,
        min_features: int = 120,
    ) -> None:
        self.scene = corridor_scene(corridor)
        cam = camera or wide_camera()
        self.cams = [
            _CameraState(cam, side_camera_rotation(np.radians(s * camera_yaw_deg))) for s in (-1, 1)
        ]
        self.rng = rng
        self.image_noise = image_noise
        self.flow = flow or FlowConfig(max_corners=250, max_level=4, win_size=21)
        self.min_features = min_features
        self._next_id = 0
        self.stats: list[dict] = []

    @staticmethod
    def _predicted_pixels(cam: _CameraState, predict: Callable) -> NDArray:
        """LK start points from the predicted body-frame directions; the last position
        where the prediction leaves the image or falls behind the camera."""
        f_prev = pixels_to_bearings(cam.camera, cam.pts) @ cam.R_body_cam.T
        f_cam = predict(cam.ids, f_prev) @ cam.R_body_cam
        guess = cam.pts.astype(float).copy()
        ok = f_cam[:, 2] > 1e-3
        uv = cam.camera.project(f_cam[ok])
        inside = (
            (uv[:, 0] >= 0)
            & (uv[:, 0] < cam.camera.width)
            & (uv[:, 1] >= 0)
            & (uv[:, 1] < cam.camera.height)
        )
        idx = np.flatnonzero(ok)[inside]
        guess[idx] = uv[inside]
        return guess

    def render(self, cam: _CameraState, p: FloatArray, R_wb: FloatArray) -> NDArray[np.uint8]:
        T_ned_cam = np.eye(4)
        T_ned_cam[:3, :3] = R_wb @ cam.R_body_cam
        T_ned_cam[:3, 3] = p
        rgb, _ = render_rgbd(self.scene, cam.camera, T_SYNTH_NED @ T_ned_cam)
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
        if self.image_noise > 0:  # Gaussian sensor noise (thesis 2.3: noise on the image)
            gray += np.asarray(self.rng.normal(0, self.image_noise, gray.shape), dtype=np.float32)
        return np.clip(np.rint(gray), 0, 255).astype(np.uint8)

    def __call__(
        self, frame: int, p: FloatArray, R_wb: FloatArray, predict: Callable | None = None
    ) -> tuple[NDArray, FloatArray]:
        all_ids, all_f = [], []
        tracked = detected = 0
        for cam in self.cams:
            gray = self.render(cam, p, R_wb)
            if cam.gray is not None and len(cam.pts):
                guess = None if predict is None else self._predicted_pixels(cam, predict)
                tr = track_lk(cam.gray, gray, cam.pts, self.flow, guess=guess)
                cam.ids = cam.ids[tr.index]
                cam.pts = tr.pts1
                tracked += len(cam.pts)
            if len(cam.pts) < self.min_features:
                mask = np.full(gray.shape, 255, np.uint8)
                for u, v in cam.pts:
                    cv2.circle(mask, (int(u), int(v)), int(self.flow.min_distance), 0, -1)
                new = detect_shi_tomasi(gray, self.flow, mask)
                cam.pts = np.vstack([cam.pts, new]).astype(np.float32)
                cam.ids = np.concatenate([cam.ids, self._next_id + np.arange(len(new))])
                self._next_id += len(new)
                detected += len(new)
            cam.gray = gray
            if len(cam.pts):
                all_ids.append(cam.ids)
                all_f.append(pixels_to_bearings(cam.camera, cam.pts) @ cam.R_body_cam.T)
        self.stats.append({"frame": frame, "tracked": tracked, "new": detected})
        if not all_ids:
            return np.zeros(0, np.int64), np.zeros((0, 3))
        ids = np.concatenate(all_ids)
        f = np.vstack(all_f)
        order = np.argsort(ids)
        return ids[order], f[order]
