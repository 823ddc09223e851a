"""Map merging (issue 12 part 4): two maps built apart become one when keyframes of one
relocalize in the other. The C++ core (cpp/slam/merge.h) finds the verified overlap,
estimates one SE(3) (metric maps) or Sim(3) alignment, fuses duplicate points and runs
one bundle adjustment over the seam.

>>> from mavcore.slam.merge import merge_maps
>>> report = merge_maps("a.mavmap", "b.mavmap", "merged.mavmap")   # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mavcore.slam.merge_options import MergeConfig, MergeReport, NoOverlapError
from mavcore.slam.system import Slam, SlamEstimate


def merge_maps(
    a_path: str | Path,
    b_path: str | Path,
    out_path: str | Path,
    config: MergeConfig | None = None,
    estimate_scale: bool | None = None,
) -> MergeReport:
    """Merge map file ``b_path`` into ``a_path`` (the reference frame) and save the result
    to ``out_path`` (see :meth:`Slam.merge <mavcore.slam.system.Slam.merge>`). Bad files raise
    :class:`~mavcore.errors.DataFormatError` naming the file; maps without a verified
    overlap raise :class:`NoOverlapError` naming both."""
    a_path, b_path = Path(a_path), Path(b_path)
    a = Slam.load(a_path)
    b = Slam.load(b_path)
    try:
        report = a.merge(b, config, estimate_scale)
    except NoOverlapError as exc:
        raise NoOverlapError(f"{a_path} and {b_path}: {exc}") from None
    a.save(out_path)
    return report


def apply_transform(T_a_b: NDArray[np.float64], T_b_cam: NDArray[np.float64]) -> NDArray:
    """A camera pose of map B in map A's frame (``T_a_b`` SE(3) or Sim(3): the rotation
    block carries the scale, which moves the camera centre but not its orientation)."""
    scale = float(np.cbrt(np.linalg.det(T_a_b[:3, :3])))
    T = np.eye(4)
    T[:3, :3] = (T_a_b[:3, :3] / scale) @ T_b_cam[:3, :3]
    T[:3, 3] = T_a_b[:3, :3] @ T_b_cam[:3, 3] + T_a_b[:3, 3]
    return T


@dataclass
class SubMapEvent:
    """What happened to a vehicle's sub-map, at the vehicle's frame ``frame``:
    ``started``, ``merged`` (with the merge ``report``) or ``dropped`` (no verified
    overlap when the vehicle relocalized: the sub-map is discarded, never merged on a
    guess; ``detail`` says why)."""

    frame: int
    kind: str
    detail: str = ""
    report: MergeReport | None = None


class SubMapVehicle:
    """A vehicle of a shared map that maps on its own until it relocalizes (automatic
    merging, issue 12 part 4: "two trackers that started apart").

    Every frame is first tracked by tracker ``tracker`` of the shared map ``main``
    (while the vehicle is not registered, that is a relocalization attempt). After
    ``start_after`` frames without a pose the vehicle starts a sub-map of its own
    (:class:`Slam` of its camera) and tracks each frame there too. When a frame
    relocalizes in the shared map, the sub-map is merged into it (:meth:`Slam.merge`)
    and the vehicle's sub-map poses of the frames before are moved into the shared
    frame (``estimates``). The sub-map's keyframes may all lie just outside the shared
    map then, so the sub-map keeps tracking and the merge is retried every
    ``retry_every`` frames, ``max_merge_attempts`` times in all, before the sub-map is
    dropped (never merged on a guess). Runs in the caller's thread: a merge delays its
    frame (about 0.3 s of CPU for two 200-keyframe maps, ``benchmarks/bench_merge.cc``).
    """

    def __init__(
        self,
        main: Slam,
        tracker: int,
        camera: Any,
        config: Any = None,
        start_after: int = 5,
        merge_config: MergeConfig | None = None,
        retry_every: int = 10,
        max_merge_attempts: int = 5,
    ):
        self.main = main
        self.tracker = tracker
        self.camera = camera
        self.config = config or main.config
        self.start_after = start_after
        self.merge_config = merge_config
        self.retry_every = retry_every
        self.max_merge_attempts = max_merge_attempts
        self.submap: Slam | None = None
        self.registered = False
        self.events: list[SubMapEvent] = []
        self.estimates: list[SlamEstimate] = []  # in the shared map's frame
        self._unregistered = 0
        self._attempts = 0
        self._since_attempt = 0
        self._sub_estimates: dict[int, SlamEstimate] = {}  # frame -> estimate in the sub-map

    def track(self, image: NDArray, depth: NDArray | None, t: float) -> SlamEstimate:
        """Track one frame; the estimate is in the shared map's frame (``lost`` while
        the vehicle is known only to its sub-map; those frames get their poses when
        the sub-map is merged)."""
        frame = len(self.estimates)
        est = self.main.track(image, depth, t, self.tracker)
        self.estimates.append(est)
        if not self.registered and est.ok:
            self.registered = True
        if not self.registered:
            self._unregistered += 1
            if self.submap is None and self._unregistered >= self.start_after:
                self.submap = Slam(self.camera, self.config)
                self.events.append(SubMapEvent(frame, "started"))
        if self.submap is not None:
            self._sub_estimates[frame] = self.submap.track(image, depth, t)
            if self.registered:
                self._since_attempt += 1
                if self._attempts == 0 or self._since_attempt >= self.retry_every:
                    self._try_merge(frame)
        return est

    def _try_merge(self, frame: int) -> None:
        assert self.submap is not None
        self._attempts += 1
        self._since_attempt = 0
        try:
            report = self.main.merge(self.submap, self.merge_config)
        except NoOverlapError as exc:
            if self._attempts >= self.max_merge_attempts:
                self.events.append(SubMapEvent(frame, "dropped", str(exc)))
                self.submap = None
                self._sub_estimates = {}
            return
        self.events.append(SubMapEvent(frame, "merged", report=report))
        # The frames without a pose in the shared map get their sub-map poses, with
        # their world-frame covariances (translation, rotation), moved into it.
        scale = report.scale
        R = report.T_a_b[:3, :3] / scale
        J = np.zeros((6, 6))
        J[:3, :3], J[3:, 3:] = scale * R, R
        for k, sub in self._sub_estimates.items():
            if sub.ok and not self.estimates[k].ok:
                self.estimates[k] = dataclasses.replace(
                    sub,
                    T_world_cam=apply_transform(report.T_a_b, sub.T_world_cam),
                    covariance=J @ sub.covariance @ J.T,
                    # The sub-map's keyframes have new ids in the shared map.
                    reference_keyframe=-1,
                    T_keyframe_cam=None,
                )
        self.submap = None
        self._sub_estimates = {}


__all__ = [
    "MergeConfig",
    "MergeReport",
    "NoOverlapError",
    "SubMapEvent",
    "SubMapVehicle",
    "apply_transform",
    "merge_maps",
]
