"""Writing synthetic TUM-format RGB-D + IMU sequence folders, and reading back their
recipe (``synth.yaml``) to rebuild the scene and the analytic trajectory.

Folder layout (one per vehicle; ``two_vehicles`` writes ``vehicle1/`` and ``vehicle2/``
under the output folder):

- ``rgb/*.jpg`` (``*.png`` with ``jpeg_quality: 0``), ``rgb.txt``; ``depth/*.png``
  (16-bit, 5000 units per metre, 0 = no reading), ``depth.txt`` with stamps a few ms
  after the RGB ones, as from a Kinect;
- ``groundtruth.txt``: T_world_cam at the IMU rate (TUM format);
- ``imu.txt``: ``timestamp gx gy gz ax ay az`` (body frame, specific force with
  gravity); ``accelerometer.txt``: ``timestamp ax ay az``, the same accelerometer in
  camera axes; ``imu_bias.txt``: the true biases; ``imu.yaml``: noise model, T_cam_imu;
- ``camera.yaml`` (:meth:`PinholeCamera.to_yaml`) and ``synth.yaml`` (the recipe);
- ``kidnap.yaml`` for a preset with a blackout: the covered frames, the first frame
  after them and the poses before and after (:data:`KIDNAP_FILE`).
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path
from typing import Any, Literal, Optional

import numpy as np
import yaml
from pydantic import Field, ValidationError, model_validator

from mavcore.camera import PinholeCamera
from mavcore.config import ConfigModel, read_yaml
from mavcore.errors import DataFormatError
from mavcore.geometry import invert_pose, rotation_angle
from mavcore.io.images import write_depth_png
from mavcore.io.trajectory import write_tum_trajectory
from mavcore.paths import PACKAGE_DIR, cache_dir, project_root
from mavcore.report import progress_bar
from mavcore.synth.colour import (
    AutoExposure,
    AutoExposureModel,
    blur_samples,
    encode_rgb,
    exposure_flow,
    luma_mean,
    sensor_noise,
    shutter_image,
)
from mavcore.synth.imu import ImuModel, simulate_imu
from mavcore.synth.kinect import KinectModel, kinect_depth, register_depth
from mavcore.synth.presets import Preset, get_preset
from mavcore.synth.render import (
    blur,
    depth_or_zero,
    render_hits,
    render_rgb_motion_blur,
    to_uint8,
)
from mavcore.synth.scene import Scene
from mavcore.synth.trajectory import RigidTrajectory

# Recorded in synth.yaml; bump when the output format changes.
GENERATOR_VERSION = 2
RECIPE_FILE = "synth.yaml"
KIDNAP_FILE = "kidnap.yaml"


class CameraSpec(ConfigModel):
    """Intrinsics of the rendered camera; ``distortion`` in OpenCV's order (k1, k2, p1,
    p2[, k3]) renders the lens distortion exactly (one undistorted ray per pixel)."""

    fx: float = Field(525.0, gt=0)
    fy: float = Field(525.0, gt=0)
    cx: float = 319.5
    cy: float = 239.5
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    distortion: tuple[float, ...] = ()
    name: str = "synth"

    def camera(self) -> PinholeCamera:
        return PinholeCamera(
            self.fx,
            self.fy,
            self.cx,
            self.cy,
            self.width,
            self.height,
            distortion=self.distortion,
            name=self.name,
        )

    @classmethod
    def of(cls, camera: PinholeCamera) -> CameraSpec:
        if camera.depth_factor != 5000.0:
            raise ValueError("synthetic sequences store depth with the TUM factor 5000")
        return cls(
            fx=camera.fx,
            fy=camera.fy,
            cx=camera.cx,
            cy=camera.cy,
            width=camera.width,
            height=camera.height,
            distortion=tuple(camera.distortion),
            name=camera.name,
        )


class SynthConfig(ConfigModel):
    """The recipe of a synthetic sequence; stored as ``synth.yaml`` in its folder."""

    preset: str = Field(
        "xyz", description="trajectory preset: xyz, floor, mav, two_vehicles, handheld, kidnap"
    )
    seed: int = Field(0, ge=0, description="seed of every random draw (noise, timestamp jitter)")
    n_frames: Optional[int] = Field(  # noqa: UP007 (pydantic evaluates it on Python 3.9)
        None, gt=0, description="RGB-D frames per vehicle (None: the preset's)"
    )
    fps: float = Field(30.0, gt=0, description="RGB-D frame rate, Hz")
    camera: CameraSpec = Field(default_factory=CameraSpec)
    start_time: float = Field(1.7e9, ge=0, description="timestamp of trajectory time 0, s")
    first_frame_s: float = Field(0.1, ge=0, description="trajectory time of the first RGB frame, s")
    depth_offset_s: float = Field(
        0.008, ge=-0.015, le=0.015, description="depth stamp minus RGB stamp, s"
    )
    timestamp_jitter_s: float = Field(
        0.001, ge=0, le=0.004, description="uniform +- jitter of each stamp, s"
    )
    kinect_noise: bool = Field(True, description="apply the structured-light depth model")
    kinect: KinectModel = Field(default_factory=KinectModel)
    image_noise_levels: float = Field(
        2.0, ge=0, description="read noise std of the colour sensor, grey levels of 255"
    )
    shot_noise_levels: float = Field(
        3.0, ge=0, description="shot noise std at full white (grows as sqrt), grey levels"
    )
    optics_blur_px: float = Field(0.5, ge=0, description="Gaussian lens blur sigma, pixels")
    motion_blur_exposure_s: float = Field(
        0.016, ge=0, le=0.033, description="exposure time for motion blur, s (0 = sharp)"
    )
    motion_blur_method: Literal["flow", "render"] = Field(
        "flow",
        description="flow: each pixel averaged along its true image path over the exposure; "
        "render: the mean of motion_blur_samples renders (exact at occlusions, slow)",
    )
    motion_blur_samples: int = Field(
        5, ge=2, description="poses over the exposure (flow: at least, one per pixel of motion)"
    )
    rolling_shutter_s: float = Field(
        0.025,
        ge=0,
        le=0.033,
        description="colour readout time from the top row to the bottom one, s (0 = global "
        "shutter); the frame's stamp is the middle row's time (flow blur only)",
    )
    auto_exposure: AutoExposureModel = Field(default_factory=AutoExposureModel)
    jpeg_quality: int = Field(
        85, ge=0, le=100, description="colour files as JPEG of this quality (0 = PNG)"
    )
    imu_noise: bool = Field(True, description="add IMU white noise and bias random walk")
    imu: ImuModel = Field(default_factory=ImuModel)
    tail_s: float = Field(0.1, ge=0.05, description="ground truth / IMU beyond the last frame, s")

    @model_validator(mode="after")
    def _stamps_stay_ordered_and_covered(self) -> SynthConfig:
        if self.timestamp_jitter_s >= 0.25 / self.fps:
            raise ValueError("timestamp_jitter_s must stay below a quarter of the frame period")
        earliest = self.first_frame_s + min(self.depth_offset_s, 0.0) - self.timestamp_jitter_s
        if earliest < 0:
            raise ValueError("first_frame_s too small: frames would precede the trajectory start")
        return self

    def without_noise(self) -> SynthConfig:
        """The same recipe with every noise source off (exact data)."""
        return self.model_copy(
            update={
                "kinect_noise": False,
                "image_noise_levels": 0.0,
                "shot_noise_levels": 0.0,
                "imu_noise": False,
                "optics_blur_px": 0.0,
                "motion_blur_exposure_s": 0.0,
                "rolling_shutter_s": 0.0,
                "auto_exposure": self.auto_exposure.model_copy(update={"enabled": False}),
                "jpeg_quality": 0,
            }
        )

    def frame_count(self) -> int:
        return (
            self.n_frames if self.n_frames is not None else get_preset(self.preset).default_frames
        )

    def digest(self) -> str:
        """Hash of the recipe and of the generator's source (cache key): any change to the
        renderer, the scene or the presets renders the sequence anew."""
        h = hashlib.sha256(f"v{GENERATOR_VERSION}\n{self.to_yaml()}".encode())
        for source in sorted(Path(__file__).parent.glob("*.py")):
            h.update(source.read_bytes())
        return h.hexdigest()[:16]


def generate_sequence(
    preset: str,
    out_dir: str | Path,
    seed: int = 0,
    n_frames: int | None = None,
    kinect_noise: bool = True,
    *,
    noise: bool = True,
    camera: PinholeCamera | None = None,
    config: SynthConfig | None = None,
    progress: bool = False,
    overwrite: bool = False,
    **options: Any,
) -> Path:
    """Render a synthetic TUM-format RGB-D + IMU sequence into ``out_dir``; returns it.

    ``preset`` is one of :data:`~mavcore.synth.presets.PRESETS` (two_vehicles writes one
    folder per vehicle below ``out_dir``). ``noise=False`` turns every noise source and
    camera effect off (exact depth, sharp PNG images, exact IMU); ``kinect_noise=False``
    only the depth model. Further
    ``options`` are :class:`SynthConfig` fields (e.g. ``motion_blur_exposure_s=0.01``);
    ``config`` gives a complete recipe instead."""
    if config is None:
        fields: dict[str, Any] = {
            "preset": preset,
            "seed": seed,
            "n_frames": n_frames,
            "kinect_noise": kinect_noise,
        }
        if camera is not None:
            fields["camera"] = CameraSpec.of(camera)
        fields.update(options)
        config = SynthConfig(**fields)
        if not noise:
            config = config.without_noise()
    preset_obj = get_preset(config.preset)
    out_dir = _clear_output(Path(out_dir), RECIPE_FILE, overwrite)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = preset_obj.make_scene()
    trajectories = preset_obj.make_trajectories(config.seed)
    folders = (
        [out_dir]
        if len(trajectories) == 1
        else [out_dir / f"vehicle{i + 1}" for i in range(len(trajectories))]
    )
    n = config.frame_count()
    with progress_bar(progress) as bar:
        for vehicle, (folder, traj) in enumerate(zip(folders, trajectories)):
            task = bar.add_task(f"synth {config.preset} -> {folder.name}", total=n)
            advance = lambda task=task: bar.advance(task)  # noqa: E731
            _write_vehicle(folder, scene, traj, config, vehicle, advance, preset_obj)
    if len(folders) > 1:
        _write_recipe(
            out_dir / RECIPE_FILE, config, vehicle=None, vehicles=[f.name for f in folders]
        )
    return out_dir


TRIALS_FILE = "trials.yaml"


def generate_trials(
    out_dir: str | Path,
    config: SynthConfig,
    trials: int,
    *,
    progress: bool = False,
    overwrite: bool = False,
) -> list[Path]:
    """``trials`` sequences of one recipe with the seeds ``config.seed``, +1, ... in
    ``out_dir/trial-000``, ... (for ``kidnap``: as many relocation targets), listed in
    ``out_dir/trials.yaml``. Returns the sequence folders."""
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    out_dir = _clear_output(Path(out_dir), TRIALS_FILE, overwrite)
    folders = []
    for i in range(trials):
        trial = config.model_copy(update={"seed": config.seed + i})
        folders.append(
            generate_sequence(
                trial.preset, out_dir / f"trial-{i:03d}", config=trial, progress=progress
            )
        )
    listing = {
        "preset": config.preset,
        "trials": [{"folder": f.name, "seed": config.seed + i} for i, f in enumerate(folders)],
    }
    (out_dir / TRIALS_FILE).write_text(yaml.safe_dump(listing, sort_keys=False))
    return folders


def _clear_output(out_dir: Path, marker: str, overwrite: bool) -> Path:
    """Refuse a non-empty ``out_dir`` unless ``overwrite``, and then only delete it if
    this generator wrote it (it holds ``marker``)."""
    if out_dir.exists() and any(out_dir.iterdir()):
        if not overwrite:
            raise ValueError(
                f"{out_dir} is not empty (pass overwrite=True / --overwrite to replace it)"
            )
        if not (out_dir / marker).is_file():
            raise ValueError(f"{out_dir} is not a mavcore synth output; refusing to replace it")
        shutil.rmtree(out_dir)
    return out_dir


def frame_times(config: SynthConfig, vehicle: int) -> tuple[np.ndarray, np.ndarray]:
    """Trajectory times (s from trajectory start) of the RGB and depth frames."""
    n = config.frame_count()
    rng = np.random.default_rng([config.seed, vehicle, 1_000_003])
    delays = get_preset(config.preset).vehicle_start_s
    start = config.first_frame_s + (delays[vehicle] if vehicle < len(delays) else 0.0)
    nominal = start + np.arange(n) / config.fps
    jitter = config.timestamp_jitter_s
    t_rgb = nominal + rng.uniform(-jitter, jitter, n)
    t_depth = nominal + config.depth_offset_s + rng.uniform(-jitter, jitter, n)
    return t_rgb, t_depth


def _write_vehicle(
    folder: Path,
    scene: Scene,
    traj: RigidTrajectory,
    config: SynthConfig,
    vehicle: int,
    advance,
    preset: Preset,
) -> None:
    camera = config.camera.camera()
    (folder / "rgb").mkdir(parents=True, exist_ok=True)
    (folder / "depth").mkdir(parents=True, exist_ok=True)
    t_rgb, t_depth = frame_times(config, vehicle)
    t0 = config.start_time
    rgb_lines, depth_lines = [], []
    exposure = AutoExposure(config.auto_exposure, config.fps)
    # One factory calibration per sensor: the registration's small misalignment is fixed
    # over the sequence, as on a real Kinect.
    calib_rng = np.random.default_rng([config.seed, vehicle, 3_000_017])
    T_rgb_ir_calibrated = config.kinect.calibrated_T_rgb_ir(calib_rng)
    covered = _blackout_test(preset)
    for k, (tr, td) in enumerate(zip(t_rgb, t_depth)):
        rng = np.random.default_rng([config.seed, vehicle, k])
        radiance = (
            np.zeros((camera.height, camera.width, 3), np.float32)
            if covered(tr)
            else _radiance(scene, camera, traj, tr, config)
        )
        metered = luma_mean(radiance)
        gain = exposure.gain(metered)
        rgb = sensor_noise(radiance, gain, config.image_noise_levels, config.shot_noise_levels, rng)
        if not (covered(tr) and config.auto_exposure.hold_during_blackout):
            exposure.update(metered)
        # Depth is cast at its own timestamp, so RGB-depth association matters as on a Kinect.
        if covered(td):  # the IR camera is covered too
            depth = np.zeros((camera.height, camera.width), np.float32)
        else:
            depth = _depth(
                scene, camera, traj.camera_poses([td])[0], config, rng, T_rgb_ir_calibrated
            )
        stamp_rgb, stamp_depth = f"{t0 + tr:.6f}", f"{t0 + td:.6f}"
        data, ext = encode_rgb(to_uint8(rgb), config.jpeg_quality)
        (folder / "rgb" / f"{stamp_rgb}{ext}").write_bytes(data)
        write_depth_png(folder / "depth" / f"{stamp_depth}.png", depth, camera.depth_factor)
        rgb_lines.append(f"{stamp_rgb} rgb/{stamp_rgb}{ext}")
        depth_lines.append(f"{stamp_depth} depth/{stamp_depth}.png")
        advance()
    if preset.blackout_s is not None:
        _write_kidnap(folder / KIDNAP_FILE, config, preset, traj, t_rgb, t_depth)
    source = f"(mavcore synth, preset {config.preset}, vehicle {vehicle + 1}, seed {config.seed})"
    for name, title, lines in (
        ("rgb.txt", "color images", rgb_lines),
        ("depth.txt", "depth maps", depth_lines),
    ):
        body = "".join(line + "\n" for line in lines)
        (folder / name).write_text(f"# {title} {source}\n# timestamp filename\n{body}")

    # Ground truth and IMU on one clock at the IMU rate, covering every frame.
    t_end = max(t_rgb[-1], t_depth[-1]) + config.tail_s
    t_imu = np.arange(int(np.floor(t_end * config.imu.rate_hz)) + 1) / config.imu.rate_hz
    gt = traj.camera_trajectory(t_imu)
    gt.timestamps = gt.timestamps + t0
    write_tum_trajectory(
        folder / "groundtruth.txt",
        gt,
        header="ground truth T_world_cam\ntimestamp tx ty tz qx qy qz qw",
    )
    rng_imu = np.random.default_rng([config.seed, vehicle, 2_000_003]) if config.imu_noise else None
    imu = simulate_imu(traj, t_imu, config.imu, rng_imu)
    stamps = t_imu + t0
    _write_rows(
        folder / "imu.txt",
        "timestamp gx gy gz ax ay az (body frame; rad/s, m/s^2)",
        stamps,
        imu.gyro,
        imu.acc,
    )
    T_cam_imu = invert_pose(traj.T_body_cam)
    acc_cam = imu.acc @ T_cam_imu[:3, :3].T
    _write_rows(
        folder / "accelerometer.txt",
        "accelerometer data (camera axes, m/s^2)\ntimestamp ax ay az",
        stamps,
        acc_cam,
    )
    _write_rows(
        folder / "imu_bias.txt",
        "true IMU biases: timestamp bgx bgy bgz bax bay baz",
        stamps,
        imu.gyro_bias,
        imu.acc_bias,
    )
    imu_yaml = {
        "rate_hz": config.imu.rate_hz,
        "noise": config.imu_noise,
        "gyroscope_noise_density": config.imu.gyroscope_noise_density,
        "gyroscope_random_walk": config.imu.gyroscope_random_walk,
        "accelerometer_noise_density": config.imu.accelerometer_noise_density,
        "accelerometer_random_walk": config.imu.accelerometer_random_walk,
        "gravity": config.imu.gravity,
        "T_cam_imu": T_cam_imu.tolist(),
        "T_imu_cam": np.asarray(traj.T_body_cam).tolist(),
    }
    (folder / "imu.yaml").write_text(yaml.safe_dump(imu_yaml, sort_keys=False))
    camera.to_yaml(folder / "camera.yaml")
    _write_recipe(folder / RECIPE_FILE, config, vehicle=vehicle)


def _blackout_test(preset: Preset):
    """Whether the lens is covered at a trajectory time (the preset's blackout)."""
    if preset.blackout_s is None:
        return lambda t: False
    start, end = preset.blackout_s
    return lambda t: start <= t <= end


def _radiance(
    scene: Scene, camera: PinholeCamera, traj: RigidTrajectory, t: float, config: SynthConfig
) -> np.ndarray:
    """Float RGB reaching the sensor over the exposure centred on ``t`` (motion blur),
    through the lens (optics blur); before gain and noise."""
    T_mid = traj.camera_poses([t])[0]
    exposure = config.motion_blur_exposure_s
    if exposure > 0 and config.motion_blur_method == "render":
        sub = np.linspace(t - exposure / 2, t + exposure / 2, config.motion_blur_samples)
        rgb = render_rgb_motion_blur(scene, camera, traj.camera_poses(sub))
    else:
        rgb, hits = render_hits(scene, camera, T_mid)
        half_span = 0.5 * (exposure + config.rolling_shutter_s)
        if half_span > 0:
            poses = traj.camera_poses([t - half_span, t + half_span])
            first, last = exposure_flow(hits.depth, camera, T_mid, poses)
            path_px = float(np.linalg.norm(last - first, axis=-1).max())
            n = blur_samples(path_px * exposure / (2 * half_span), config.motion_blur_samples)
            rgb = shutter_image(rgb, first, last, exposure, config.rolling_shutter_s, n)
    return blur(rgb, config.optics_blur_px)


def _depth(
    scene: Scene,
    camera: PinholeCamera,
    T_world_cam: np.ndarray,
    config: SynthConfig,
    rng: np.random.Generator,
    T_rgb_ir_calibrated: np.ndarray,
) -> np.ndarray:
    """The depth frame registered to the colour camera at ``T_world_cam``: exact, or the
    Kinect's (seen from its IR camera, then registered as OpenNI does)."""
    model = config.kinect
    if not config.kinect_noise:
        return depth_or_zero(scene.raycast(camera, T_world_cam).depth)
    if not model.register_to_rgb:
        hits = scene.raycast(camera, T_world_cam)
        return kinect_depth(
            depth_or_zero(hits.depth),
            hits.cos_incidence,
            model,
            rng,
            camera.fx,
            **scene.material_maps(hits.surface),
        )
    ir_camera = model.ir_camera(camera)
    hits = scene.raycast(ir_camera, T_world_cam @ model.T_rgb_ir())
    depth_ir = kinect_depth(
        depth_or_zero(hits.depth),
        hits.cos_incidence,
        model,
        rng,
        ir_camera.fx,
        **scene.material_maps(hits.surface),
    )
    return register_depth(depth_ir, ir_camera, camera, T_rgb_ir_calibrated)


def _write_kidnap(
    path: Path,
    config: SynthConfig,
    preset: Preset,
    traj: RigidTrajectory,
    t_rgb: np.ndarray,
    t_depth: np.ndarray,
) -> None:
    """The blackout's frames (indices into rgb.txt / depth.txt, which pair one to one),
    the first frame after it and the poses around it, for a recovery scenario."""
    if preset.blackout_s is None:
        raise ValueError(f"preset {preset.name} has no blackout")
    start, end = preset.blackout_s
    dark = ((t_rgb >= start) & (t_rgb <= end)) | ((t_depth >= start) & (t_depth <= end))
    if not dark.any() or int(np.flatnonzero(dark)[-1]) + 1 >= len(t_rgb):
        raise ValueError(
            f"{preset.name}: {len(t_rgb)} frames do not reach past the blackout "
            f"({start}-{end} s of trajectory time); render more frames"
        )
    covered = np.flatnonzero(dark)
    before, after = int(covered[0]) - 1, int(covered[-1]) + 1
    poses = traj.camera_poses(t_rgb)
    T_before, T_after = poses[before], poses[after]
    # The frame of the mapping phase whose view the relocated camera revisits: nearest in
    # position, with 10 cm counted like 10 degrees of turn.
    dist = np.linalg.norm(poses[: before + 1, :3, 3] - T_after[:3, 3], axis=1)
    turn = np.array([rotation_angle(T[:3, :3].T @ T_after[:3, :3]) for T in poses[: before + 1]])
    reference = int(np.argmin(dist + np.rad2deg(turn) * 0.01))
    data = {
        "preset": preset.name,
        "seed": config.seed,
        "blackout_s": [float(start), float(end)],
        "blackout_frames": [int(covered[0]), int(covered[-1])],
        "last_frame_before": before,
        "first_frame_after": after,
        "first_timestamp_after": round(float(config.start_time + t_rgb[after]), 6),
        "reference_frame": reference,
        "moved_m": round(float(np.linalg.norm(T_after[:3, 3] - T_before[:3, 3])), 4),
        "turned_deg": round(
            float(np.rad2deg(rotation_angle(T_before[:3, :3].T @ T_after[:3, :3]))), 3
        ),
        "reference_offset_m": round(float(dist[reference]), 4),
        "reference_offset_deg": round(float(np.rad2deg(turn[reference])), 3),
        "T_world_cam_before": np.round(T_before, 9).tolist(),
        "T_world_cam_after": np.round(T_after, 9).tolist(),
    }
    header = (
        "# Kidnap: frames blackout_frames[0]..[1] (indices into rgb.txt / depth.txt) are\n"
        "# black with no depth (lens covered); the camera reappears at first_frame_after,\n"
        "# T_world_cam_after, a view of the mapped part (closest: reference_frame).\n"
    )
    path.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))


def read_kidnap(seq_dir: str | Path) -> dict[str, Any]:
    """The blackout record (``kidnap.yaml``) of a generated kidnap sequence."""
    path = Path(seq_dir) / KIDNAP_FILE
    if not path.is_file():
        raise DataFormatError(path, "not a kidnap sequence (no kidnap.yaml)")
    data = read_yaml(path, "kidnap record")
    required = ("blackout_frames", "first_frame_after", "T_world_cam_after")
    if not isinstance(data, dict) or any(key not in data for key in required):
        raise DataFormatError(path, f"a kidnap record needs {', '.join(required)}")
    return data


def _write_rows(path: Path, header: str, stamps: np.ndarray, *columns: np.ndarray) -> None:
    table = np.column_stack([stamps, *columns])
    fmt = ["%.6f"] + ["%.9f"] * (table.shape[1] - 1)
    np.savetxt(path, table, fmt=fmt, header=header, comments="# ")


def _write_recipe(
    path: Path, config: SynthConfig, vehicle: int | None, vehicles: list[str] | None = None
) -> None:
    data: dict[str, Any] = {"generator_version": GENERATOR_VERSION}
    if vehicle is not None:
        data["vehicle"] = vehicle
    if vehicles is not None:
        data["vehicles"] = vehicles
    data["recipe"] = config.model_dump(mode="json")
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def read_recipe_file(path: str | Path) -> tuple[SynthConfig, int | None]:
    """A recipe from a YAML file: a generated folder's ``synth.yaml`` (``recipe:`` plus
    the vehicle index) or a bare :class:`SynthConfig` mapping such as
    ``data/default_sequence.yaml``. Returns the recipe and the vehicle index (None for a
    bare recipe or the parent folder of a multi-vehicle sequence)."""
    path = Path(path)
    data = read_yaml(path, "synth recipe")
    if not isinstance(data, dict):
        raise DataFormatError(path, "a synth recipe must be a YAML mapping")
    mapping = data["recipe"] if "recipe" in data else data
    if not isinstance(mapping, dict):
        raise DataFormatError(path, "expected 'recipe:' to be a mapping")
    try:
        config = SynthConfig.model_validate(mapping)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise DataFormatError(path, f"invalid recipe: {where}: {err['msg']}") from None
    vehicle = data.get("vehicle") if "recipe" in data else None
    return config, None if vehicle is None else int(vehicle)


def read_recipe(seq_dir: str | Path) -> tuple[SynthConfig, int | None]:
    """The recipe of a generated sequence folder and its vehicle index (None for the
    parent folder of a multi-vehicle preset)."""
    path = Path(seq_dir) / RECIPE_FILE
    if not path.is_file():
        raise DataFormatError(path, "not a mavcore synth sequence (no synth.yaml)")
    return read_recipe_file(path)


def vehicle_folders(seq_dir: str | Path) -> list[Path]:
    """The sequence folders of a generated output: itself, or its ``vehicle*`` folders."""
    seq_dir = Path(seq_dir)
    _, vehicle = read_recipe(seq_dir)
    if vehicle is not None:
        return [seq_dir]
    data = read_yaml(seq_dir / RECIPE_FILE, "synth recipe")
    if not isinstance(data, dict):
        raise DataFormatError(seq_dir / RECIPE_FILE, "synth recipe must be a YAML mapping")
    return [seq_dir / name for name in data.get("vehicles", [])]


def load_scene(seq_dir: str | Path) -> Scene:
    """Rebuild the :class:`Scene` a generated sequence was rendered from."""
    config, _ = read_recipe(seq_dir)
    return get_preset(config.preset).make_scene()


def load_trajectory(seq_dir: str | Path) -> RigidTrajectory:
    """The analytic trajectory (trajectory clock: timestamps minus ``start_time``) of a
    generated single-vehicle sequence folder."""
    config, vehicle = read_recipe(seq_dir)
    if vehicle is None:
        raise DataFormatError(
            Path(seq_dir) / RECIPE_FILE, "multi-vehicle folder: open one of its vehicle folders"
        )
    return get_preset(config.preset).make_trajectories(config.seed)[vehicle]


def default_recipe_path() -> Path:
    """``data/default_sequence.yaml``: the source checkout's, else the copy installed in
    the package (``mavcore/data``) by ``pip install``."""
    root = project_root()
    candidates = [] if root is None else [root / "data" / "default_sequence.yaml"]
    candidates.append(PACKAGE_DIR / "data" / "default_sequence.yaml")
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        "default sequence recipe not found (looked in "
        + ", ".join(str(c) for c in candidates)
        + "); reinstall mavcore"
    )


def default_sequence(progress: bool = True, recipe: str | Path | None = None) -> Path:
    """The embedded default sequence: rendered once from ``data/default_sequence.yaml``
    into :func:`mavcore.paths.cache_dir` (keyed by the recipe's hash) and reused."""
    config, _ = read_recipe_file(recipe if recipe is not None else default_recipe_path())
    return cached_sequence(config, progress)


def cached_sequence(config: SynthConfig, progress: bool = True) -> Path:
    """The sequence of ``config``, rendered once into :func:`mavcore.paths.cache_dir`
    (keyed by the recipe's hash, so a changed preset or generator renders anew) and
    reused."""
    target = cache_dir() / "synth" / f"{config.preset}-{config.digest()}"
    if (target / RECIPE_FILE).is_file():
        return target
    # Render under a private name and rename at the end: a concurrent or interrupted run
    # never leaves a half-written folder where a complete one is expected.
    partial = target.with_name(f"{target.name}.partial-{os.getpid()}")
    if partial.exists():  # left by an interrupted run of a process with our pid
        shutil.rmtree(partial)
    generate_sequence(config.preset, partial, config=config, progress=progress)
    try:
        partial.rename(target)
    except OSError:
        if not (target / RECIPE_FILE).is_file():
            raise
        shutil.rmtree(partial)
    return target
