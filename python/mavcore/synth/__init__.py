"""Synthetic TUM-format RGB-D + IMU sequences of a photo-textured lab room.

Scenes of :class:`TexturedPlane`, :class:`Box` and :class:`Cylinder` primitives with a
:class:`Material` are ray cast exactly (:func:`render_rgbd`); analytic trajectories give
exact IMU readings; :func:`generate_sequence` writes a TUM-style folder (plus
``imu.txt``, ``camera.yaml``, ``imu.yaml`` and the recipe ``synth.yaml``) with, by
default, a Kinect v1's depth (thesis 3.2, :mod:`mavcore.synth.kinect`) and colour
camera (:mod:`mavcore.synth.colour`: motion blur, rolling shutter, auto exposure,
noise, JPEG);
``noise=False`` gives exact data.

>>> from mavcore.synth import generate_sequence, load_scene
>>> seq = generate_sequence("xyz", "out/xyz", seed=0, n_frames=60)
>>> scene = load_scene(seq)
"""

from mavcore.synth.colour import AutoExposureModel
from mavcore.synth.imu import ImuModel, ImuSamples, simulate_imu
from mavcore.synth.kinect import KinectModel, kinect_depth, register_depth
from mavcore.synth.presets import PRESETS, Preset, get_preset, lab_scene
from mavcore.synth.render import render_depth, render_rgbd
from mavcore.synth.scene import Box, Cylinder, Material, RayHits, Scene, TexturedPlane
from mavcore.synth.sequence import (
    SynthConfig,
    cached_sequence,
    default_sequence,
    generate_sequence,
    load_scene,
    load_trajectory,
    read_recipe,
)
from mavcore.synth.trajectory import Const, MinJerkStep, RigidTrajectory, Signal, Sine

__all__ = [
    "AutoExposureModel",
    "Box",
    "Const",
    "Cylinder",
    "ImuModel",
    "ImuSamples",
    "KinectModel",
    "Material",
    "MinJerkStep",
    "PRESETS",
    "Preset",
    "RayHits",
    "RigidTrajectory",
    "Scene",
    "Signal",
    "Sine",
    "SynthConfig",
    "TexturedPlane",
    "cached_sequence",
    "default_sequence",
    "generate_sequence",
    "get_preset",
    "kinect_depth",
    "lab_scene",
    "load_scene",
    "load_trajectory",
    "read_recipe",
    "register_depth",
    "render_depth",
    "render_rgbd",
    "simulate_imu",
]
