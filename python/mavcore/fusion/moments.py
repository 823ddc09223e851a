"""Exact moments of the gravity-compensated IMU acceleration under noisy Euler angles.

The world-frame acceleration is rebuilt from the body-frame accelerometer and the
measured attitude, (4.3): ``a~ = R(phi~) (a_I + w_a) - g``. With every Euler angle
perturbed by independent Gaussian noise (4.2) the error ``w = a~ - a`` is neither
zero-mean nor Gaussian; its first two moments are exact in closed form because

- ``R = Rz(yaw) Ry(pitch) Rx(roll)`` is a product of independent random factors, so
  ``E{R~} = E{Rz} E{Ry} E{Rx}`` and ``E{R~ M R~^T}`` nests the same way;
- for one axis ``E{cos(x + w)} = e^{-s^2/2} cos x``, ``E{sin(x + w)} = e^{-s^2/2} sin x``,
  ``E{cos^2} = 1/2 + 1/2 cos(2x) e^{-2 s^2}``, ``E{sin^2} = 1/2 - 1/2 cos(2x) e^{-2 s^2}``,
  ``E{sin cos} = 1/2 sin(2x) e^{-2 s^2}`` (the identities behind Lemmas A.2.1-A.2.2).

Note on the thesis: Lemma A.2.2 prints ``E{a~^2 sin^2(phi~)} = sigma_a^2 (1/2 - 1/2
cos 2phi) e^{-2 sigma^2}``; the correct value is ``E{a~^2} (1/2 - 1/2 cos(2phi)
e^{-2 sigma^2})`` with ``E{a~^2} = a^2 + sigma_a^2`` (the exponential multiplies only the
cosine, and the second moment of the acceleration is not its variance). Lemma A.2.1
likewise prints ``sigma_a`` where ``sigma_phi`` belongs. The functions below implement
the corrected identities and are checked against Monte-Carlo in the tests.

Everything is vectorized over leading axes: angles ``(..., 3)`` as (roll, pitch, yaw),
accelerations ``(..., 3)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mavcore.geometry import Z_UP

FloatArray = NDArray[np.float64]

GRAVITY = -Z_UP.gravity
"""Gravity vector g = (0, 0, 9.81) of (4.3) (the sign of the thesis), world z up, m/s^2."""

_AXES = (0, 1, 2)  # roll about x, pitch about y, yaw about z


def expected_cos(angle: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """E{cos(angle + w)}, w ~ N(0, sigma^2)."""
    return np.cos(angle) * np.exp(-0.5 * np.square(sigma))


def expected_sin(angle: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """E{sin(angle + w)}, w ~ N(0, sigma^2) (Lemma A.2.1, corrected)."""
    return np.sin(angle) * np.exp(-0.5 * np.square(sigma))


def expected_cos2(angle: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """E{cos^2(angle + w)}."""
    return 0.5 + 0.5 * np.cos(2.0 * np.asarray(angle)) * np.exp(-2.0 * np.square(sigma))


def expected_sin2(angle: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """E{sin^2(angle + w)} (Lemma A.2.2, corrected)."""
    return 0.5 - 0.5 * np.cos(2.0 * np.asarray(angle)) * np.exp(-2.0 * np.square(sigma))


def expected_sincos(angle: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """E{sin(angle + w) cos(angle + w)}."""
    return 0.5 * np.sin(2.0 * np.asarray(angle)) * np.exp(-2.0 * np.square(sigma))


def _axis_parts(axis: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """R(x) = P + cos(x) Q + sin(x) K for a rotation by x about a coordinate axis."""
    n = np.zeros(3)
    n[axis] = 1.0
    P = np.outer(n, n)
    K = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    return P, np.eye(3) - P, K


_PARTS = [_axis_parts(a) for a in _AXES]


def rotation_zyx(euler: ArrayLike) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for angles (..., 3) = (roll, pitch, yaw): (4.1).

    The noise-free case of :func:`expected_rotation`; agrees with
    ``mavcore.geometry.euler_zyx_to_rotation`` (tested) and is vectorized. The matrix
    printed in 4.1 is this one with the letters phi and psi swapped (its phi turns about z);
    the angles here follow the text's names (phi = roll about x, sigma_phi on roll), which
    decides where the scenarios' attitudes and noise stds go."""
    return expected_rotation(euler, 0.0)


def expected_rotation(euler: ArrayLike, sigma_euler: ArrayLike) -> FloatArray:
    """E{R(euler + w)} with independent Gaussian angle noise of std ``sigma_euler`` (3,)."""
    e = np.asarray(euler, dtype=float)
    sig = np.broadcast_to(np.asarray(sigma_euler, dtype=float), e.shape)
    out = np.broadcast_to(np.eye(3), e.shape[:-1] + (3, 3))
    for axis in _AXES:
        P, Q, K = _PARTS[axis]
        c = expected_cos(e[..., axis], sig[..., axis])[..., None, None]
        s = expected_sin(e[..., axis], sig[..., axis])[..., None, None]
        out = (P + c * Q + s * K) @ out
    return out


def _expected_sandwich(
    S: FloatArray, angle: FloatArray, sigma: FloatArray, axis: int
) -> FloatArray:
    """E{R(x + w) S R(x + w)^T} for a rotation about one coordinate axis, exactly."""
    P, Q, K = _PARTS[axis]
    x = angle[..., None, None]
    sg = sigma[..., None, None]
    c, s = expected_cos(x, sg), expected_sin(x, sg)
    cc, ss, sc = expected_cos2(x, sg), expected_sin2(x, sg), expected_sincos(x, sg)
    PS, QS, KS = P @ S, Q @ S, K @ S
    PSQ, PSK = PS @ Q.T, PS @ K.T
    QSK = QS @ K.T
    return (
        PS @ P.T
        + c * (PSQ + np.swapaxes(PSQ, -1, -2))
        + s * (PSK + np.swapaxes(PSK, -1, -2))
        + cc * (QS @ Q.T)
        + ss * (KS @ K.T)
        + sc * (QSK + np.swapaxes(QSK, -1, -2))
    )


def expected_rotation_sandwich(
    euler: ArrayLike, sigma_euler: ArrayLike, M: ArrayLike
) -> FloatArray:
    """E{R~ M R~^T} for R~ = R(euler + w), M (..., 3, 3) independent of the angle noise."""
    e = np.asarray(euler, dtype=float)
    sig = np.broadcast_to(np.asarray(sigma_euler, dtype=float), e.shape)
    S = np.asarray(M, dtype=float)
    for axis in _AXES:  # innermost factor (roll) first: Rz (Ry (Rx M Rx^T) Ry^T) Rz^T
        S = _expected_sandwich(S, e[..., axis], sig[..., axis], axis)
    return S


@dataclass
class AccelerationErrorMoments:
    """Mean (..., 3) and covariance (..., 3, 3) of the world-acceleration error of (4.3)."""

    mean: FloatArray
    cov: FloatArray

    @property
    def var(self) -> FloatArray:
        """Per-axis variances sigma_a_x^2, sigma_a_y^2, sigma_a_z^2 of (4.23)."""
        return np.diagonal(self.cov, axis1=-2, axis2=-1)


def acceleration_error_moments(
    acc_body: ArrayLike, euler: ArrayLike, sigma_acc: ArrayLike, sigma_euler: ArrayLike
) -> AccelerationErrorMoments:
    """Moments of ``w = R(euler + w_e)(acc_body + w_a) - R(euler) acc_body`` (4.3).

    ``acc_body`` (..., 3): specific force in the body frame; ``euler`` (..., 3): attitude
    (roll, pitch, yaw); ``sigma_acc`` (3,): accelerometer noise std per body axis;
    ``sigma_euler`` (3,): attitude noise std (4.2). Gravity cancels in the error.
    """
    a = np.asarray(acc_body, dtype=float)
    e = np.asarray(euler, dtype=float)
    sig_a = np.broadcast_to(np.asarray(sigma_acc, dtype=float), a.shape)
    ER = expected_rotation(e, sigma_euler)
    R = rotation_zyx(e)
    mean_rot = np.einsum("...ij,...j->...i", ER, a)
    mean = mean_rot - np.einsum("...ij,...j->...i", R, a)
    # E{u u^T} of the measured specific force u = a + w_a
    M = a[..., :, None] * a[..., None, :] + np.eye(3) * np.square(sig_a)[..., None, :]
    second = expected_rotation_sandwich(e, sigma_euler, M)
    cov = second - mean_rot[..., :, None] * mean_rot[..., None, :]
    return AccelerationErrorMoments(mean=mean, cov=cov)


def world_acceleration(acc_body: ArrayLike, euler: ArrayLike) -> FloatArray:
    """Gravity-compensated world acceleration R(euler) acc_body - g of (4.3)."""
    return (
        np.einsum("...ij,...j->...i", rotation_zyx(euler), np.asarray(acc_body, dtype=float))
        - GRAVITY
    )


def specific_force(acc_world: ArrayLike, euler: ArrayLike) -> FloatArray:
    """Body-frame accelerometer reading R(euler)^T (a + g) that produces ``acc_world``."""
    R = rotation_zyx(euler)
    return np.einsum("...ji,...j->...i", R, np.asarray(acc_world, dtype=float) + GRAVITY)
