"""The :class:`Slam` facade over the C++ SLAM system."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray

from mavcore import _core
from mavcore.camera import PinholeCamera
from mavcore.errors import DataFormatError
from mavcore.slam.config import SlamConfig
from mavcore.slam.depth_check import ImplausibleDepthError, SlamWarning, diagnose_depth
from mavcore.slam.merge_options import NON_METRIC_MODES, MergeConfig, MergeReport, NoOverlapError

# An exception escaped the mapper (its thread, or the caller's in synchronous mode):
# raised by the next track / wait_for_mapper / save; the system is failed for good.
MapperError = _core.MapperError

_STATES = {
    _core.TrackingState.NOT_INITIALIZED: "not_initialized",
    _core.TrackingState.INITIALIZING: "initializing",
    _core.TrackingState.OK: "ok",
    _core.TrackingState.LOST: "lost",
}


# Why a frame got no pose (SlamEstimate.reason), in the order the tracker checks.
LOST_REASONS = (
    "no_depth",  # first frame: too few corners with a valid depth to start a map
    "not_registered",  # another tracker built the map; this one has no pose yet
    "few_visible_points",  # too few map points project into the predicted view
    "no_features",  # too few corners in the frame (black, blank or blurred image)
    "few_matches",  # fewer of the searched points found in the image than min_inliers
    "not_converged",  # the robust pose refinement diverged
    "few_inliers",  # fewer inliers than tracker.min_inliers
    "low_inlier_ratio",  # inliers / matches below tracker.min_inlier_ratio
    "scale_gate",  # Algorithm 1 visual/depth scale ratio off 1: a false lock
    "recovery_check",  # leaving LOST: the stricter re-acquisition checks failed
    "motion_check",  # unreachable from the last pose with bounded accelerations
)


@dataclass
class SlamEstimate:
    """One tracked frame.

    ``T_world_cam`` is meaningful only when ``state == "ok"``; otherwise it is the
    last good pose and ``covariance`` is huge. ``covariance`` is the 6x6 world-frame
    covariance of (translation, rotation) of ``T_world_cam`` (marginal of the
    tracking problem). ``reason`` says why a frame has no pose (``"none"`` when
    tracked; see :data:`LOST_REASONS`); a pose found by the recovery after LOST says
    where it came from in ``recovered_by`` (``last_pose``, ``small_image`` or
    ``descriptors``; ``none`` otherwise) and ``recovered_keyframe``. ``scale`` is
    Algorithm 1's visual/depth distance ratio
    (1 on a metric map; 0 when not computed). A tracked pose also gives the keyframe it
    was tracked against (``reference_keyframe``) and the pose relative to it as the map
    had that keyframe then (``T_keyframe_cam``): see :meth:`SlamRun.refined_trajectory`.
    ``timings`` are per stage, in ms.
    """

    timestamp: float
    state: str
    T_world_cam: NDArray[np.float64]
    covariance: NDArray[np.float64]
    quality: float
    inliers: int
    matched: int
    searched: int
    keyframe_added: bool
    reason: str
    scale: float
    recovered_by: str = "none"
    recovered_keyframe: int = -1
    reference_keyframe: int = -1
    T_keyframe_cam: NDArray[np.float64] | None = None
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.state == "ok"

    @classmethod
    def from_core(cls, r: _core.TrackingResult) -> SlamEstimate:
        return cls(
            timestamp=r.timestamp,
            state=_STATES[r.state],
            T_world_cam=np.array(r.T_world_cam),
            covariance=np.array(r.covariance),
            quality=r.quality,
            inliers=r.inliers,
            matched=r.matched,
            searched=r.searched,
            keyframe_added=r.keyframe_added,
            reason=r.reason,
            recovered_by=r.recovered_by,
            recovered_keyframe=r.recovered_keyframe,
            scale=r.scale,
            reference_keyframe=r.reference_keyframe,
            T_keyframe_cam=np.array(r.T_keyframe_cam) if r.reference_keyframe >= 0 else None,
            timings=dict(r.timings),
        )


@dataclass(frozen=True)
class Keyframe:
    id: int
    tracker: int
    timestamp: float
    T_world_cam: NDArray[np.float64]


class Slam:
    """RGB-D keyframe SLAM (thesis 3.1-3.2): tracking in the calling thread, mapping
    and bundle adjustment in a background thread.

    >>> slam = Slam(PinholeCamera.preset("ros_default"), SlamConfig(mode="rgbd"))
    >>> est = slam.track(rgb, depth, t)        # doctest: +SKIP
    >>> est.state, est.T_world_cam             # doctest: +SKIP

    Images with lens distortion are undistorted before tracking (depth with
    nearest-neighbour sampling), so the core works with an ideal pinhole.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        config: SlamConfig | None = None,
        *,
        tracker_cameras: tuple[PinholeCamera, ...] = (),
        _system=None,
    ):
        self.camera = camera
        self.config = config or SlamConfig()
        # Per tracker: its camera and, for a distorted lens, the undistortion maps.
        self._cameras: list[PinholeCamera] = []
        self._undistort: list[tuple[Any, Any] | None] = []  # cv2 remap tables
        self._system = _system or _core.SlamSystem(_intrinsics(camera), self.config.to_core())
        for c in (camera, *tracker_cameras):
            self._add_camera(c)
        if len(self._cameras) != self._system.num_trackers:
            raise ValueError(
                f"{len(self._cameras)} cameras for {self._system.num_trackers} trackers"
            )
        self._depth_reported = False

    def _add_camera(self, camera: PinholeCamera) -> None:
        undistort = None
        if any(abs(d) > 0 for d in camera.distortion):
            dist = np.array(camera.distortion, dtype=float)
            size = (camera.width, camera.height)
            undistort = cv2.initUndistortRectifyMap(
                camera.K, dist, None, camera.K, size, cv2.CV_32FC1
            )
        self._cameras.append(camera)
        self._undistort.append(undistort)

    @property
    def cameras(self) -> list[PinholeCamera]:
        """The camera of each tracker, by tracker id."""
        return list(self._cameras)

    def track(
        self,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.float32] | None,
        t: float,
        tracker: int = 0,
    ) -> SlamEstimate:
        """Track one frame: ``rgb`` uint8 (H, W, 3) RGB or (H, W) grey; ``depth`` float32
        metres (0 = no reading) of the same size, or None (needed except in mono mode).
        ``tracker`` selects the camera (see :meth:`add_tracker`); the C++ work runs
        without the GIL, so trackers of different cameras can run in parallel threads.
        The images are of that tracker's camera."""
        if not 0 <= tracker < len(self._cameras):
            raise ValueError(f"no tracker {tracker} (the system has {len(self._cameras)})")
        camera = self._cameras[tracker]
        rgb = np.asarray(rgb)
        if rgb.dtype != np.uint8 or rgb.ndim not in (2, 3) or (rgb.ndim == 3 and rgb.shape[2] != 3):
            raise ValueError(
                f"image must be uint8 (H, W, 3) or (H, W), got {rgb.dtype} {rgb.shape}"
            )
        if rgb.shape[:2] != (camera.height, camera.width):
            raise ValueError(
                f"image is {rgb.shape[1]}x{rgb.shape[0]} but tracker {tracker}'s camera is "
                f"{camera.width}x{camera.height}"
            )
        if depth is not None:
            depth = np.asarray(depth)
            if depth.dtype != np.float32 or depth.shape != rgb.shape[:2]:
                raise ValueError(
                    f"depth must be float32 {rgb.shape[:2]}, got {depth.dtype} {depth.shape}"
                )
        undistort = self._undistort[tracker]
        if undistort is not None:
            rgb = np.asarray(cv2.remap(rgb, *undistort, cv2.INTER_LINEAR), np.uint8)
            if depth is not None:
                depth = np.asarray(cv2.remap(depth, *undistort, cv2.INTER_NEAREST), np.float32)
        est = SlamEstimate.from_core(self._system.track(rgb, depth, float(t), tracker))
        if est.state == "not_initialized" and depth is not None and not self._depth_reported:
            self._report_depth(depth)
        return est

    def _report_depth(self, depth: NDArray[np.float32]) -> None:
        """A depth frame that did not start the map: say why, once (a unit error is an
        :class:`ImplausibleDepthError`, anything else a :class:`SlamWarning`)."""
        if self.config.mode == "mono" or self._system.keyframes():
            return  # mono needs no depth; an existing map needs a pose, not depth
        self._depth_reported = True
        m = self.config.mapper
        diagnosis = diagnose_depth(depth, m.min_depth, m.max_depth)
        if diagnosis.fatal:
            raise ImplausibleDepthError(diagnosis.message)
        warnings.warn(diagnosis.message, SlamWarning, stacklevel=3)

    def add_tracker(self, camera: PinholeCamera | None = None) -> int:
        """Add a tracker (another camera or vehicle, of any image size; default: the
        primary camera) that tracks against and extends the same map (thesis 3.1.3).
        It never starts a map of its own: until it has a pose, each of its frames is
        relocalized in the shared map (small images, then descriptors + PnP), and the
        first that is found registers it (``recovered_by`` says how); frames before
        that are ``lost`` with reason ``not_registered``. A known pose can be given
        instead with :meth:`set_tracker_pose`. Returns its id."""
        camera = camera or self.camera
        tracker = self._system.add_tracker(_intrinsics(camera))
        self._add_camera(camera)
        return tracker

    def set_tracker_pose(self, tracker: int, T_world_cam: NDArray[np.float64]) -> None:
        """Register tracker ``tracker`` in the map at ``T_world_cam`` (4x4)."""
        self._system.set_tracker_pose(tracker, np.asarray(T_world_cam, dtype=float))

    def keyframes(self) -> list[Keyframe]:
        """The map's keyframes (after the mapper's latest bundle adjustment)."""
        return [
            Keyframe(k["id"], k["tracker"], k["timestamp"], np.array(k["T_world_cam"]))
            for k in self._system.keyframes()
        ]

    def points(self) -> NDArray[np.float64]:
        """(N, 3) world positions of the map points."""
        xyz, _, _ = self._system.points()
        return np.array(xyz)

    def mapper_stats(self) -> dict[str, float]:
        return dict(self._system.mapper_stats())

    def wait_for_mapper(self) -> None:
        """Block until every queued keyframe is mapped."""
        self._system.wait_for_mapper()

    def merge(
        self,
        other: Slam,
        config: MergeConfig | None = None,
        estimate_scale: bool | None = None,
    ) -> MergeReport:
        """Merge ``other``'s map into this one: this map's frame and ids are kept, the
        other is only read. ``estimate_scale``: Sim(3) instead of SE(3); None = as
        ``config`` says, and always when either map is not metric (mono,
        depth-first-frame). Returns a :class:`~mavcore.slam.merge_options.MergeReport`;
        raises :class:`~mavcore.slam.merge_options.NoOverlapError` when no verified
        overlap is found (this map is then unchanged)."""
        config = (config or MergeConfig()).model_copy()
        if estimate_scale is None:
            non_metric = (
                self.config.mode in NON_METRIC_MODES or other.config.mode in NON_METRIC_MODES
            )
            estimate_scale = config.estimate_scale or non_metric
        config.estimate_scale = estimate_scale
        try:
            report = self._system.merge_from(other._system, config.to_core())
        except RuntimeError as exc:
            if "no verified overlap" in str(exc):
                raise NoOverlapError(str(exc)) from None
            raise
        return MergeReport.from_core(report)

    def save(self, path: str | Path) -> Path:
        """Write the map, the tracker state, the camera and the configuration to one
        versioned, checksummed file (atomically: temporary file, then rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        metadata = yaml.safe_dump(
            {
                "camera": _camera_dict(self.camera),
                "tracker_cameras": [_camera_dict(c) for c in self._cameras[1:]],
                "config": self.config.model_dump(mode="json"),
            },
            sort_keys=False,
        )
        try:
            self._system.save(str(path), metadata)
        except MapperError:
            raise
        except RuntimeError as exc:
            raise DataFormatError(path, str(exc).removeprefix(f"{path}: ")) from None
        return path

    @classmethod
    def load(cls, path: str | Path) -> Slam:
        """Continue from a map file written by :meth:`save`. A missing, truncated,
        corrupt or other-version file raises :class:`DataFormatError`."""
        path = Path(path)
        try:
            meta = yaml.safe_load(_core.SlamSystem.read_metadata(str(path)))
            config = SlamConfig.model_validate(meta["config"])
            camera = _camera_of(meta["camera"])
            system = _core.SlamSystem.load(str(path), config.to_core())
            # Maps saved before the extra trackers' cameras were recorded had extra
            # trackers of the primary camera only.
            saved = meta.get("tracker_cameras", [meta["camera"]] * (system.num_trackers - 1))
            extra = tuple(_camera_of(c) for c in saved)
        except RuntimeError as exc:
            raise DataFormatError(path, str(exc).removeprefix(f"{path}: ")) from None
        except (KeyError, TypeError, yaml.YAMLError, ValueError) as exc:
            raise DataFormatError(path, f"map file metadata is invalid: {exc}") from None
        if system.num_trackers != 1 + len(extra):
            raise DataFormatError(
                path, f"{system.num_trackers} trackers but {1 + len(extra)} cameras in the metadata"
            )
        return cls(camera, config, tracker_cameras=extra, _system=system)


def _camera_dict(camera: PinholeCamera) -> dict[str, object]:
    return {
        "fx": camera.fx,
        "fy": camera.fy,
        "cx": camera.cx,
        "cy": camera.cy,
        "width": camera.width,
        "height": camera.height,
        "distortion": list(camera.distortion),
        "depth_factor": camera.depth_factor,
        "name": camera.name,
    }


def _camera_of(cam: dict) -> PinholeCamera:
    return PinholeCamera(
        cam["fx"],
        cam["fy"],
        cam["cx"],
        cam["cy"],
        cam["width"],
        cam["height"],
        tuple(cam["distortion"]),
        cam["depth_factor"],
        cam["name"],
    )


def _intrinsics(camera: PinholeCamera) -> _core.Intrinsics:
    return _core.Intrinsics(camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)
