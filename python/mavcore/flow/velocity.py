"""Closed-form absolute-scale velocity from feature bearings and IMU samples
(thesis 2.1.2, (2.5)-(2.15)), generalizing Kneip et al. 2011 to ``n_s`` visual stations
and ``n_f`` features.

Notation (thesis): frame ``k`` is the current image, station ``s`` is the image at IMU
sample ``k_s = k - s N``. IMU samples are indexed backwards from ``k``: sample ``j``
(``j = 1 .. n_s N``) is the gravity-free, bias-free acceleration ``a_{k-j}`` expressed
in its own body frame ``k-j``, and ``R_{k-j}^k`` is the orientation of frame ``k-j`` in
frame ``k``. The world acceleration is held constant over each IMU period ``T``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


def integrate_gyro(gyro: ArrayLike, T: float) -> FloatArray:
    """Orientations ``R_{k-j}^k`` (n+1, 3, 3), ``j = 0..n``, from gyro samples.

    ``gyro`` (n, 3) holds ``omega_{k-j}`` for ``j = 1..n`` (row ``j-1``, newest first),
    each in its body frame and held constant over ``[t_{k-j}, t_{k-j+1}]``, so that
    ``R_{k-j+1}^{k-j} = exp([omega_{k-j}]_x T)`` (the attitude kinematics of (1.1)).
    """
    w = np.atleast_2d(np.asarray(gyro, dtype=float))
    if w.shape[1] != 3:
        raise ValueError(f"gyro samples must be (n, 3), got {w.shape}")
    step = Rotation.from_rotvec(w * T).as_matrix()  # R_{k-j+1}^{k-j}
    out = np.empty((len(w) + 1, 3, 3))
    out[0] = np.eye(3)
    for j in range(1, len(w) + 1):
        # R_{k-j}^k = R_{k-j+1}^k (R_{k-j+1}^{k-j})^T
        out[j] = out[j - 1] @ step[j - 1].T
    return out


def acceleration_moments(acc: ArrayLike, R_k_from: ArrayLike, n: int) -> FloatArray:
    """The weighted acceleration sum ``a_bar_{k-n}^k`` of (2.12).

    ``acc`` (>= n, 3): ``a_{k-j}`` for ``j = 1..`` (row ``j-1``, newest first), body
    frame ``k-j``; ``R_k_from`` (>= n+1, 3, 3): ``R_{k-j}^k`` for ``j = 0..`` (row ``j``).
    """
    a = np.asarray(acc, dtype=float)
    R = np.asarray(R_k_from, dtype=float)
    if len(a) < n or len(R) < n + 1:
        raise ValueError(f"need {n} IMU samples and {n + 1} orientations, got {len(a)}, {len(R)}")
    j = np.arange(1, n + 1)
    weights = 2.0 * (n - j) + 1.0  # (2.12) weight of sample k-j
    a_in_k = np.einsum("jab,jb->ja", R[1 : n + 1], a[:n])
    return weights @ a_in_k


def relative_displacement(v_k: ArrayLike, a_bar: ArrayLike, n: int, T: float) -> FloatArray:
    """(2.11): displacement ``r_{k-n}^k`` of frame ``k-n`` seen from frame ``k``."""
    return -n * T * np.asarray(v_k, dtype=float) + 0.5 * T**2 * np.asarray(a_bar, dtype=float)


def displacement_noise_std(n: int, T: float, sigma_acc: float) -> float:
    """Per-axis standard deviation of the acceleration term ``T^2/2 a_bar`` of (2.11)
    for white accelerometer noise of per-sample std ``sigma_acc``."""
    j = np.arange(1, n + 1)
    return 0.5 * T**2 * sigma_acc * float(np.sqrt(np.sum((2.0 * (n - j) + 1.0) ** 2)))


def tangent_basis(bearings: ArrayLike) -> FloatArray:
    """Two unit vectors orthogonal to each unit bearing: (n, 2, 3)."""
    f = np.atleast_2d(np.asarray(bearings, dtype=float))
    f = f / np.linalg.norm(f, axis=1, keepdims=True)
    # Cross with the coordinate axis least aligned with f: never degenerate.
    axis = np.eye(3)[np.argmin(np.abs(f), axis=1)]
    u1 = np.cross(f, axis)
    u1 /= np.linalg.norm(u1, axis=1, keepdims=True)
    u2 = np.cross(f, u1)
    return np.stack([u1, u2], axis=1)


Status = Literal["ok", "unobservable", "degenerate", "negative_depth"]


@dataclass
class VelocityEstimate:
    """Result of :func:`solve_velocity`.

    ``velocity`` is ``v_k`` in the current camera frame and ``depths`` the distances
    ``d_k`` of the features at frame ``k``; both are NaN unless ``status == "ok"``.
    ``excitation`` is ``|T^2/2 a_bar|`` of the longest station (m) and
    ``excitation_threshold`` what it had to exceed; ``conditioning`` is the smallest
    over largest singular value of the column-scaled system matrix.
    """

    status: Status
    velocity: FloatArray
    depths: FloatArray
    reason: str = ""
    excitation: float = float("nan")
    excitation_threshold: float = float("nan")
    conditioning: float = float("nan")
    residual_rms: float = float("nan")
    velocity_cov: FloatArray = field(default_factory=lambda: np.full((3, 3), np.nan))

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def build_system(
    bearings_k: ArrayLike,
    bearings_s: ArrayLike,
    R_k_from_s: ArrayLike,
    a_bar: ArrayLike,
    stations: ArrayLike,
    N: int,
    T: float,
    formulation: Literal["bearing", "image_plane"] = "bearing",
) -> tuple[FloatArray, FloatArray]:
    """The linear system ``A [v_k; d_k] = b`` of (2.15).

    bearings_k: (n_f, 3) unit feature vectors at frame k (2.2).
    bearings_s: (n_s, n_f, 3) the same features seen at station frames ``k_s``.
    R_k_from_s: (n_s, 3, 3) ``R_{k_s}^k``. a_bar: (n_s, 3) ``a_bar_{k_s}^k`` (2.12).
    stations: (n_s,) the station numbers ``s`` (``k_s = k - s N``).

    Each feature and station gives two rows. (2.5) with (2.11) says that
    ``w = d f_k + s N T v - T^2/2 a_bar`` is parallel to ``R_{k_s}^k f_{k_s}``; with
    ``formulation="image_plane"`` the two rows are (2.13)-(2.14) multiplied out,
    ``(r_x - X r_z)^T w = 0`` and ``(r_y - Y r_z)^T w = 0`` (X, Y the normalized image
    coordinates at ``k_s``, needs ``z > 0``); with ``"bearing"`` they use two unit
    vectors orthogonal to the bearing instead, which works for any field of view
    (omnidirectional cameras) and weighs every row as an angular error.
    """
    fk = np.atleast_2d(np.asarray(bearings_k, dtype=float))
    fs = np.asarray(bearings_s, dtype=float)
    R = np.asarray(R_k_from_s, dtype=float)
    ab = np.atleast_2d(np.asarray(a_bar, dtype=float))
    st = np.asarray(stations, dtype=float).reshape(-1)
    n_f = len(fk)
    n_s = len(st)
    if fs.shape != (n_s, n_f, 3):
        raise ValueError(f"bearings_s must be (n_s={n_s}, n_f={n_f}, 3), got {fs.shape}")
    if R.shape != (n_s, 3, 3) or ab.shape != (n_s, 3):
        raise ValueError(f"need {n_s} rotations (3x3) and {n_s} a_bar vectors")
    if n_s < 1 or n_f < 1:
        raise ValueError("need at least one station and one feature")
    A = np.zeros((2 * n_s * n_f, 3 + n_f))
    b = np.zeros(2 * n_s * n_f)
    for s_idx in range(n_s):
        if formulation == "image_plane":
            z = fs[s_idx, :, 2]
            if np.any(z <= 1e-12):
                raise ValueError("image_plane formulation needs features in front of the camera")
            X = fs[s_idx, :, 0] / z
            Y = fs[s_idx, :, 1] / z
            e = np.zeros((n_f, 2, 3))
            e[:, 0, 0] = 1.0
            e[:, 0, 2] = -X
            e[:, 1, 1] = 1.0
            e[:, 1, 2] = -Y
        elif formulation == "bearing":
            e = tangent_basis(fs[s_idx])
        else:
            raise ValueError(f"formulation must be 'bearing' or 'image_plane', got {formulation!r}")
        # Rows in frame k: (R e)^T w = 0; for image_plane R e_x-row is r_x - X r_z.
        rows_k = np.einsum("ab,fib->fia", R[s_idx], e)  # (n_f, 2, 3)
        block = slice(2 * n_f * s_idx, 2 * n_f * (s_idx + 1))  # rows: feature-major, 2 each
        A[block, :3] = st[s_idx] * N * T * rows_k.reshape(-1, 3)
        feature = np.repeat(np.arange(n_f), 2)
        A[np.arange(block.start, block.stop), 3 + feature] = np.einsum(
            "fic,fc->fi", rows_k, fk
        ).reshape(-1)
        b[block] = 0.5 * T**2 * (rows_k.reshape(-1, 3) @ ab[s_idx])
    return A, b


def _arrow_solve(H: FloatArray, g: FloatArray) -> FloatArray:
    """Solve normal equations ``H x = g`` whose depth block is diagonal (each ``d_i``
    appears only in its own feature's rows): the depths are eliminated in closed form
    (Schur complement) and the velocity solves a 3x3 system, so the cost grows linearly
    with n_f instead of cubically."""
    Hvv, Hvd, hdd = H[:3, :3], H[:3, 3:], np.diag(H)[3:]
    gv, gd = g[:3], g[3:]
    S = Hvv - (Hvd / hdd) @ Hvd.T
    v = np.linalg.solve(S, gv - Hvd @ (gd / hdd))
    d = (gd - Hvd.T @ v) / hdd
    return np.concatenate([v, d])


def _min_schur_eig(H: FloatArray) -> float:
    """Smallest eigenvalue of the velocity block once the depths are eliminated."""
    hdd = np.diag(H)[3:]
    if np.any(hdd <= 0):
        return -np.inf
    S = H[:3, :3] - (H[:3, 3:] / hdd) @ H[:3, 3:].T
    return float(np.linalg.eigvalsh(S)[0])


def _normal_equations(
    A: FloatArray, b: FloatArray, w: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    Aw = A if w is None else A * w[:, None]
    bw = b if w is None else b * w
    return Aw.T @ Aw, Aw.T @ bw


def _bias_terms(
    bearings_k: FloatArray,
    bearings_s: FloatArray,
    R_k_from_s: FloatArray,
    a_bar: FloatArray,
    stations: FloatArray,
    N: int,
    T: float,
    w2: FloatArray,
    sigma: float,
) -> tuple[FloatArray, FloatArray]:
    """Expected contribution of the bearing noise to ``A^T W A`` and ``A^T W b``.

    Noise ``delta f`` on a station bearing tilts each of its tangent rows by ``eps f``
    with ``eps ~ N(0, sigma^2)``, i.e. adds ``eps u`` to the row, ``u = [s N T f^k,
    (f^k . f_k) e_i]``, and ``eps T^2/2 f^k . a_bar`` to b; noise on ``f_k`` adds
    ``g . delta f_k`` to the depth entry. Plain least squares with such a noisy matrix
    shrinks the solution toward zero (the errors-in-variables bias, which here makes the
    velocity and the distances systematically too small); subtracting these expectations
    from the normal equations removes the bias to first order.
    """
    n_s, n_f = bearings_s.shape[:2]
    dim = 3 + n_f
    E_AA = np.zeros((dim, dim))
    E_Ab = np.zeros(dim)
    idx = np.arange(n_f)
    for s_idx in range(n_s):
        f_in_k = bearings_s[s_idx] @ R_k_from_s[s_idx].T  # station bearings in frame k
        tangents = np.einsum("ab,fib->fia", R_k_from_s[s_idx], tangent_basis(bearings_s[s_idx]))
        # Row weights of this station (feature-major, 2 tangents each), summed per feature.
        w_rows = w2[2 * n_f * s_idx : 2 * n_f * (s_idx + 1)].reshape(n_f, 2)
        w_f = sigma**2 * w_rows.sum(axis=1)
        u_v = stations[s_idx] * N * T * f_in_k  # (n_f, 3) velocity part of u
        u_d = np.einsum("fc,fc->f", f_in_k, bearings_k)  # depth entry of u
        c = 0.5 * T**2 * (f_in_k @ a_bar[s_idx])
        E_AA[:3, :3] += np.einsum("f,fa,fb->ab", w_f, u_v, u_v)
        cross = w_f[:, None] * u_v * u_d[:, None]  # (n_f, 3)
        E_AA[:3, 3 + idx] += cross.T
        E_AA[3 + idx, :3] += cross
        g_perp = (
            tangents
            - np.einsum("fic,fc->fi", tangents, bearings_k)[..., None] * bearings_k[:, None]
        )
        perp2 = np.einsum("fic,fic->fi", g_perp, g_perp)
        E_AA[3 + idx, 3 + idx] += w_f * u_d**2 + sigma**2 * np.sum(w_rows * perp2, axis=1)
        E_Ab[:3] += np.einsum("f,f,fa->a", w_f, c, u_v)
        E_Ab[3 + idx] += w_f * c * u_d
    return E_AA, E_Ab


def solve_velocity(
    bearings_k: ArrayLike,
    bearings_s: ArrayLike,
    R_k_from_s: ArrayLike,
    a_bar: ArrayLike,
    stations: ArrayLike,
    N: int,
    T: float,
    *,
    formulation: Literal["bearing", "image_plane"] = "bearing",
    method: Literal["auto", "dense", "schur"] = "auto",
    sigma_acc: float = 0.0,
    excitation_sigmas: float = 3.0,
    min_excitation: float = 1e-6,
    min_conditioning: float = 1e-7,
    sigma_bearing: float = 0.0,
    sigma_acc_bias: float = 0.0,
) -> VelocityEstimate:
    """Solve (2.15) for the current velocity and the feature distances.

    Unobservable windows are reported, never solved: when the acceleration term of the
    longest station, ``|T^2/2 a_bar|``, does not exceed ``max(min_excitation,
    excitation_sigmas * displacement_noise_std(...))`` the velocity is constant over the
    window and its scale cannot be recovered (thesis 2.1.2, last paragraph). A
    rank-deficient system (e.g. features along the motion direction) is ``degenerate``
    and a solution with a non-positive distance is ``negative_depth``. On a real IMU the
    gravity and bias compensation leaves a constant acceleration error; its standard
    deviation ``sigma_acc_bias`` (m/s^2) adds ``T^2/2 n^2 sigma_acc_bias`` to the noise
    of the acceleration term, so that a vehicle at rest is not mistaken for an excited one.

    ``method="auto"`` uses the dense solver up to 8 features and the Schur-complement
    elimination of the depths beyond.

    With ``sigma_bearing`` (rad, bearing formulation) the rows are reweighted by their
    first-order noise (``2 sigma_bearing^2 d_i^2`` plus the accelerometer term), the
    errors-in-variables bias of least squares is removed (see :func:`_bias_terms`) and
    ``velocity_cov`` holds the first-order covariance of ``v_k`` (NaN otherwise).
    """
    st = np.asarray(stations, dtype=float).reshape(-1)
    fk = np.atleast_2d(np.asarray(bearings_k, dtype=float))
    n_f = len(fk)
    if len(st) < 2:
        raise ValueError(f"the closed form needs n_s >= 2 visual stations, got {len(st)}")
    A, b = build_system(bearings_k, bearings_s, R_k_from_s, a_bar, stations, N, T, formulation)
    nan_v = np.full(3, np.nan)
    nan_d = np.full(n_f, np.nan)
    longest = int(np.argmax(st))
    n_long = int(round(st[longest] * N))
    excitation = 0.5 * T**2 * float(np.linalg.norm(np.atleast_2d(a_bar)[longest]))
    noise = np.hypot(
        displacement_noise_std(n_long, T, sigma_acc), 0.5 * T**2 * n_long**2 * sigma_acc_bias
    )
    threshold = max(min_excitation, excitation_sigmas * float(noise))
    # Column scaling makes the singular-value test independent of units.
    scale = np.linalg.norm(A, axis=0)
    if np.any(scale == 0):
        sv_ratio = 0.0
    else:
        # Same singular values as A / scale, from the small triangular factor (fast).
        sv = np.linalg.svd(np.linalg.qr(A / scale, mode="r"), compute_uv=False)
        sv_ratio = float(sv[-1] / sv[0])
    common = dict(excitation=excitation, excitation_threshold=threshold, conditioning=sv_ratio)
    if excitation <= threshold:
        return VelocityEstimate(
            "unobservable",
            nan_v,
            nan_d,
            f"acceleration term {excitation:.3g} m <= {threshold:.3g} m: velocity constant "
            "over the window, scale unobservable",
            **common,
        )
    if sv_ratio < min_conditioning:
        return VelocityEstimate(
            "degenerate",
            nan_v,
            nan_d,
            f"system rank-deficient (singular value ratio {sv_ratio:.3g})",
            **common,
        )
    if method not in ("auto", "dense", "schur"):
        raise ValueError(f"method must be 'auto', 'dense' or 'schur', got {method!r}")
    use_schur = method == "schur" or (method == "auto" and n_f > 8)
    if use_schur:
        x = _arrow_solve(*_normal_equations(A, b))
    else:
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
    cov = np.full((3, 3), np.nan)
    if sigma_bearing > 0 and formulation == "bearing" and np.all(x[3:] > 0):
        # Weight each row by its first-order noise (bearing noise grows with the
        # distance, plus the accelerometer term), remove the errors-in-variables bias.
        n_s = len(st)
        depth_rows = np.tile(np.repeat(x[3:], 2), n_s)
        sigma_r = np.repeat(
            [displacement_noise_std(int(round(s * N)), T, sigma_acc) for s in st], 2 * n_f
        )
        w2 = 1.0 / (2.0 * sigma_bearing**2 * depth_rows**2 + sigma_r**2)
        H, g = _normal_equations(A, b, np.sqrt(w2))
        E_AA, E_Ab = _bias_terms(
            fk,
            np.asarray(bearings_s, float),
            np.asarray(R_k_from_s, float),
            np.atleast_2d(np.asarray(a_bar, float)),
            st,
            N,
            T,
            w2,
            sigma_bearing,
        )
        Hc = H - E_AA
        # The correction is first order: trust it only while it leaves the system well
        # posed (it removes less than half of any direction's information); otherwise
        # keep the weighted least-squares solution.
        if _min_schur_eig(Hc) > 0.5 * _min_schur_eig(H):
            x = _arrow_solve(Hc, g - E_Ab)
        else:
            x = _arrow_solve(H, g)
        cov = np.linalg.inv(H)[:3, :3]
    residual = float(np.sqrt(np.mean((A @ x - b) ** 2)))
    v, d = x[:3], x[3:]
    if np.any(d <= 0):
        return VelocityEstimate(
            "negative_depth",
            nan_v,
            nan_d,
            f"solution puts feature(s) {np.flatnonzero(d <= 0).tolist()} behind the camera",
            residual_rms=residual,
            **common,
        )
    return VelocityEstimate("ok", v, d, residual_rms=residual, velocity_cov=cov, **common)


@dataclass
class ImuWindowBuffer:
    """Rolling buffer of IMU samples between images, feeding :func:`solve_velocity`.

    ``push(gyro, acc)`` adds the sample taken at the start of the next IMU period;
    ``window(n)`` returns ``(R_{k-j}^k for j = 0..n, a_{k-j} for j = 1..n)``.
    """

    T: float
    capacity: int
    _gyro: list = field(default_factory=list)
    _acc: list = field(default_factory=list)

    def push(self, gyro: ArrayLike, acc: ArrayLike) -> None:
        self._gyro.append(np.asarray(gyro, dtype=float).reshape(3))
        self._acc.append(np.asarray(acc, dtype=float).reshape(3))
        if len(self._gyro) > self.capacity:
            del self._gyro[0]
            del self._acc[0]

    def __len__(self) -> int:
        return len(self._gyro)

    def window(self, n: int) -> tuple[FloatArray, FloatArray]:
        if n > len(self._gyro):
            raise ValueError(f"buffer holds {len(self._gyro)} IMU samples, {n} requested")
        gyro = np.array(self._gyro[::-1][:n])
        acc = np.array(self._acc[::-1][:n])
        return integrate_gyro(gyro, self.T), acc


def propagate_velocity(
    v_prev: ArrayLike, R_k_from: FloatArray, acc: FloatArray, n: int, T: float
) -> FloatArray:
    """(2.9) applied ``n`` times: velocity in frame k from the velocity in frame k-n.

    ``R_k_from`` (n+1, 3, 3) are ``R_{k-j}^k`` and ``acc`` (n, 3) ``a_{k-j}``; used to
    carry the last observable estimate through unobservable windows.
    """
    v = R_k_from[n] @ np.asarray(v_prev, dtype=float)
    return v + T * np.einsum("jab,jb->a", R_k_from[1 : n + 1], acc[:n])


def station_terms(
    R_k_from: ArrayLike, acc: ArrayLike, N: int, n_s: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-station inputs of :func:`solve_velocity` from one IMU window.

    ``R_k_from`` (>= n_s N + 1, 3, 3): ``R_{k-j}^k`` (e.g. from :func:`integrate_gyro`);
    ``acc`` (>= n_s N, 3): ``a_{k-j}``. Returns ``(R_{k_s}^k (n_s,3,3), a_bar (n_s,3),
    stations (n_s,))`` for ``s = 1..n_s``.
    """
    R = np.asarray(R_k_from, dtype=float)
    stations = np.arange(1, n_s + 1)
    R_s = np.stack([R[s * N] for s in stations])
    a_bar = np.stack([acceleration_moments(acc, R, s * N) for s in stations])
    return R_s, a_bar, stations.astype(float)


def tracked_station_bearings(
    frames: list[tuple[NDArray, FloatArray]], R_k_from_s: FloatArray, n_f: int | None = None
) -> tuple[FloatArray, FloatArray] | None:
    """Inputs of :func:`solve_velocity` from feature tracks.

    ``frames`` holds ``(sorted track ids, unit vectors)`` of station ``n_s``, ..., station 1
    and the current image last (oldest first). Keeps the tracks seen in every frame and,
    when ``n_f`` is given, the ``n_f`` with the largest rotation-compensated (2.3)
    parallax over the longest baseline. Returns ``(f_k (n_f, 3), f_s (n_s, n_f, 3))``, or
    None when fewer than ``n_f`` (or 1) tracks span the window.
    """
    ids_k, f_k = frames[-1]
    common = ids_k
    for ids, _ in frames[:-1]:
        common = np.intersect1d(common, ids)
    if len(common) < (n_f or 1):
        return None
    fk = f_k[np.searchsorted(ids_k, common)]
    # frames[-1 - s] is station s (k_s = k - s N)
    fs = np.stack([f[np.searchsorted(ids, common)] for ids, f in reversed(frames[:-1])])
    if n_f is not None:
        cos_parallax = np.einsum("ij,ij->i", fs[-1] @ np.asarray(R_k_from_s)[-1].T, fk)
        best = np.argsort(cos_parallax)[:n_f]  # smallest cosine = largest angle
        fk, fs = fk[best], fs[:, best]
    return fk, fs
