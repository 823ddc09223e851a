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
from typing import Any, Literal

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
    ``excitation_threshold`` what it had to exceed; ``conditioning`` (0..1) measures how
    well the velocity is determined once the depths are eliminated (0 = rank-deficient).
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


@dataclass
class LinearSystem:
    """(2.15) in block form: row ``r`` reads ``V[r] . v + c[r] d[feature[r]] = b[r]``.

    Each depth appears only in its own feature's rows, so ``A`` is block sparse; this
    form keeps it that way (dense ``A`` on request)."""

    V: FloatArray
    c: FloatArray
    feature: NDArray[np.int64]
    b: FloatArray
    n_f: int

    def dense(self) -> tuple[FloatArray, FloatArray]:
        A = np.zeros((len(self.b), 3 + self.n_f))
        A[:, :3] = self.V
        A[np.arange(len(self.b)), 3 + self.feature] = self.c
        return A, self.b.copy()

    def residual(self, x: FloatArray) -> FloatArray:
        return self.V @ x[:3] + self.c * x[3 + self.feature] - self.b

    def conditioning(self) -> float:
        """Smallest singular value of the velocity columns (scaled to unit norm) once each
        feature's depth column is projected out: 0 for a rank-deficient system, at most 1.
        Computed from the projected rows, without forming normal equations (no loss of
        precision by cancellation), in O(rows)."""
        dv = np.linalg.norm(self.V, axis=0)
        cc = np.bincount(self.feature, self.c**2, self.n_f)
        if np.any(dv == 0) or np.any(cc == 0):
            return 0.0
        Vs = self.V / dv
        k = (
            np.stack(
                [np.bincount(self.feature, self.c * Vs[:, a], self.n_f) for a in range(3)], axis=1
            )
            / cc[:, None]
        )
        M = Vs - self.c[:, None] * k[self.feature]
        return float(np.linalg.svd(M, compute_uv=False)[-1])

    def feature_residuals(self, v: FloatArray) -> FloatArray:
        """Per feature: RMS row residual for velocity ``v`` with the best depth, divided by
        that depth (an angle for the bearing formulation); inf for a non-positive depth."""
        r0 = self.b - self.V @ v
        cc = np.bincount(self.feature, self.c**2, self.n_f)
        d = np.bincount(self.feature, self.c * r0, self.n_f) / cc
        res = r0 - self.c * d[self.feature]
        rows = np.bincount(self.feature, minlength=self.n_f)
        rms = np.sqrt(np.bincount(self.feature, res**2, self.n_f) / rows)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(d > 0, rms / d, np.inf)

    def normal(self, w2: FloatArray | None = None) -> NormalEquations:
        """``A^T W A`` and ``A^T W b`` as blocks, in O(rows)."""
        w2 = np.ones(len(self.b)) if w2 is None else w2
        Vw = self.V * w2[:, None]
        Hvd = np.zeros((3, self.n_f))
        for a in range(3):
            Hvd[a] = np.bincount(self.feature, Vw[:, a] * self.c, self.n_f)
        return NormalEquations(
            Vw.T @ self.V,
            Hvd,
            np.bincount(self.feature, w2 * self.c**2, self.n_f).astype(float, copy=False),
            Vw.T @ self.b,
            np.bincount(self.feature, w2 * self.c * self.b, self.n_f).astype(float, copy=False),
        )


@dataclass
class NormalEquations:
    """Normal equations of (2.15) with a diagonal depth block (arrow structure)."""

    Hvv: FloatArray
    Hvd: FloatArray
    hdd: FloatArray
    gv: FloatArray
    gd: FloatArray

    def scaled(self, factor: float) -> NormalEquations:
        return NormalEquations(
            factor * self.Hvv,
            factor * self.Hvd,
            factor * self.hdd,
            factor * self.gv,
            factor * self.gd,
        )

    def __sub__(self, other: NormalEquations) -> NormalEquations:
        return NormalEquations(
            self.Hvv - other.Hvv,
            self.Hvd - other.Hvd,
            self.hdd - other.hdd,
            self.gv - other.gv,
            self.gd - other.gd,
        )

    def schur(self) -> FloatArray:
        """Velocity information left once the depths are eliminated (3x3)."""
        return self.Hvv - (self.Hvd / self.hdd) @ self.Hvd.T

    def solve(self) -> FloatArray:
        """Eliminate the depths in closed form, solve 3x3 for the velocity, back-substitute:
        cost linear in n_f instead of cubic."""
        v = np.linalg.solve(self.schur(), self.gv - self.Hvd @ (self.gd / self.hdd))
        return np.concatenate([v, (self.gd - self.Hvd.T @ v) / self.hdd])

    def min_schur_eig(self) -> float:
        if np.any(self.hdd <= 0):
            return -np.inf
        return float(np.linalg.eigvalsh(self.schur())[0])


def _compact_system(
    bearings_k: ArrayLike,
    bearings_s: ArrayLike,
    R_k_from_s: ArrayLike,
    a_bar: ArrayLike,
    stations: ArrayLike,
    N: int,
    T: float,
    formulation: Literal["bearing", "image_plane"] = "bearing",
) -> LinearSystem:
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
    if formulation == "image_plane":
        z = fs[..., 2]
        if np.any(z <= 1e-12):
            raise ValueError("image_plane formulation needs features in front of the camera")
        e = np.zeros((n_s, n_f, 2, 3))
        e[..., 0, 0] = 1.0
        e[..., 0, 2] = -fs[..., 0] / z
        e[..., 1, 1] = 1.0
        e[..., 1, 2] = -fs[..., 1] / z
    elif formulation == "bearing":
        e = tangent_basis(fs.reshape(-1, 3)).reshape(n_s, n_f, 2, 3)
    else:
        raise ValueError(f"formulation must be 'bearing' or 'image_plane', got {formulation!r}")
    # Rows in frame k: (R e)^T w = 0; for image_plane the x row is r_x - X r_z (2.13).
    rows_k = np.einsum("sab,sfib->sfia", R, e)  # (n_s, n_f, 2, 3)
    V = (st[:, None, None, None] * N * T * rows_k).reshape(-1, 3)
    c = np.einsum("sfic,fc->sfi", rows_k, fk).reshape(-1)
    b = (0.5 * T**2 * np.einsum("sfic,sc->sfi", rows_k, ab)).reshape(-1)
    feature = np.broadcast_to(np.arange(n_f)[None, :, None], (n_s, n_f, 2)).reshape(-1)
    return LinearSystem(V, c, feature, b, n_f)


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
    """The linear system ``A [v_k; d_k] = b`` of (2.15), dense.

    bearings_k: (n_f, 3) unit feature vectors at frame k (2.2).
    bearings_s: (n_s, n_f, 3) the same features seen at station frames ``k_s``.
    R_k_from_s: (n_s, 3, 3) ``R_{k_s}^k``. a_bar: (n_s, 3) ``a_bar_{k_s}^k`` (2.12).
    stations: (n_s,) the station numbers ``s`` (``k_s = k - s N``).

    Each feature and station gives two rows (station-major, then feature). (2.5) with
    (2.11) says that ``w = d f_k + s N T v - T^2/2 a_bar`` is parallel to
    ``R_{k_s}^k f_{k_s}``; with ``formulation="image_plane"`` the two rows are
    (2.13)-(2.14) multiplied out, ``(r_x - X r_z)^T w = 0`` and ``(r_y - Y r_z)^T w = 0``
    (X, Y the normalized image coordinates at ``k_s``, needs ``z > 0``); with
    ``"bearing"`` they use two unit vectors orthogonal to the bearing instead, which works
    for any field of view (omnidirectional cameras) and weighs every row as an angular
    error.
    """
    return _compact_system(
        bearings_k, bearings_s, R_k_from_s, a_bar, stations, N, T, formulation
    ).dense()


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
) -> NormalEquations:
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
    out = NormalEquations(
        np.zeros((3, 3)), np.zeros((3, n_f)), np.zeros(n_f), np.zeros(3), np.zeros(n_f)
    )
    for s_idx in range(n_s):
        f_in_k = bearings_s[s_idx] @ R_k_from_s[s_idx].T  # station bearings in frame k
        tangents = np.einsum("ab,fib->fia", R_k_from_s[s_idx], tangent_basis(bearings_s[s_idx]))
        # Row weights of this station (feature-major, 2 tangents each), summed per feature.
        w_rows = w2[2 * n_f * s_idx : 2 * n_f * (s_idx + 1)].reshape(n_f, 2)
        w_f = sigma**2 * w_rows.sum(axis=1)
        u_v = stations[s_idx] * N * T * f_in_k  # (n_f, 3) velocity part of u
        u_d = np.einsum("fc,fc->f", f_in_k, bearings_k)  # depth entry of u
        c = 0.5 * T**2 * (f_in_k @ a_bar[s_idx])
        g_perp = (
            tangents
            - np.einsum("fic,fc->fi", tangents, bearings_k)[..., None] * bearings_k[:, None]
        )
        perp2 = np.einsum("fic,fic->fi", g_perp, g_perp)
        out.Hvv += np.einsum("f,fa,fb->ab", w_f, u_v, u_v)
        out.Hvd += (w_f[:, None] * u_v * u_d[:, None]).T
        out.hdd += w_f * u_d**2 + sigma**2 * np.sum(w_rows * perp2, axis=1)
        out.gv += np.einsum("f,f,fa->a", w_f, c, u_v)
        out.gd += w_f * c * u_d
    return out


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

    ``method="auto"`` uses dense least squares up to 8 features and the Schur-complement
    elimination of the depths beyond (cost linear in n_f; the system is never densified).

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
    if method not in ("auto", "dense", "schur"):
        raise ValueError(f"method must be 'auto', 'dense' or 'schur', got {method!r}")
    system = _compact_system(bearings_k, bearings_s, R_k_from_s, a_bar, stations, N, T, formulation)
    nan_v = np.full(3, np.nan)
    nan_d = np.full(n_f, np.nan)
    longest = int(np.argmax(st))
    n_long = int(round(st[longest] * N))
    excitation = 0.5 * T**2 * float(np.linalg.norm(np.atleast_2d(a_bar)[longest]))
    noise = np.hypot(
        displacement_noise_std(n_long, T, sigma_acc), 0.5 * T**2 * n_long**2 * sigma_acc_bias
    )
    threshold = max(min_excitation, excitation_sigmas * float(noise))
    normal = system.normal()
    conditioning = system.conditioning()
    common: dict[str, Any] = dict(
        excitation=excitation, excitation_threshold=threshold, conditioning=conditioning
    )
    if excitation <= threshold:
        return VelocityEstimate(
            "unobservable",
            nan_v,
            nan_d,
            f"acceleration term {excitation:.3g} m <= {threshold:.3g} m: velocity constant "
            "over the window, scale unobservable",
            **common,
        )
    if conditioning < min_conditioning:
        return VelocityEstimate(
            "degenerate",
            nan_v,
            nan_d,
            f"system rank-deficient (conditioning {conditioning:.3g})",
            **common,
        )
    use_schur = method == "schur" or (method == "auto" and n_f > 8)
    x: FloatArray
    if use_schur:
        x = normal.solve()
    else:
        x = np.linalg.lstsq(*system.dense(), rcond=None)[0].astype(np.float64, copy=False)
    cov = np.full((3, 3), np.nan)
    if sigma_bearing > 0 and formulation == "bearing" and np.all(x[3:] > 0):
        # Weight each row by its first-order noise (bearing noise grows with the
        # distance, plus the accelerometer term), remove the errors-in-variables bias.
        depth_rows = x[3 + system.feature]
        sigma_r = np.repeat(
            [displacement_noise_std(int(round(s * N)), T, sigma_acc) for s in st], 2 * n_f
        )
        w2 = 1.0 / (2.0 * sigma_bearing**2 * depth_rows**2 + sigma_r**2)
        weighted = system.normal(w2)
        bias = _bias_terms(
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
        # The correction is first order: apply the largest fraction of it (1, 1/2, 1/4,
        # ...) that leaves the system well posed, i.e. removes less than half of the
        # information of any velocity direction; none at all for hopeless windows.
        floor = 0.5 * weighted.min_schur_eig()
        x = weighted.solve()
        for fraction in (1.0, 0.5, 0.25, 0.125):
            corrected = weighted - bias.scaled(fraction)
            if corrected.min_schur_eig() > floor:
                x = corrected.solve()
                break
        # The velocity block of the inverse normal matrix is the inverse Schur complement.
        cov = np.linalg.inv(weighted.schur())
    residual = float(np.sqrt(np.mean(system.residual(x) ** 2)))
    v, d = x[:3], x[3:]
    if np.any(d <= 0):
        return VelocityEstimate(
            "negative_depth",
            nan_v,
            nan_d,
            f"solution puts feature(s) {np.flatnonzero(d <= 0).tolist()[:10]} behind the camera",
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
    a_bar = np.stack([acceleration_moments(acc, R, int(s) * N) for s in stations])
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


def solve_velocity_robust(
    bearings_k: ArrayLike,
    bearings_s: ArrayLike,
    R_k_from_s: ArrayLike,
    a_bar: ArrayLike,
    stations: ArrayLike,
    N: int,
    T: float,
    *,
    rng: np.random.Generator,
    sample_size: int = 3,
    iterations: int = 40,
    inlier_angle: float = 3e-3,
    **solve_options,
) -> VelocityEstimate:
    """RANSAC around :func:`solve_velocity` for real feature tracks, where a few LK
    mismatches would otherwise dominate the closed form: minimal solves on random
    ``sample_size``-feature subsets, each feature scored by its angular residual with its
    best depth, then one solve (weighted if ``sigma_bearing`` is given) on the largest
    consensus set. The observability checks of :func:`solve_velocity` apply to every
    solve, so an unobservable window stays unobservable.
    """
    fk = np.atleast_2d(np.asarray(bearings_k, dtype=float))
    fs = np.asarray(bearings_s, dtype=float)
    n_f = len(fk)
    if n_f <= sample_size:
        return solve_velocity(fk, fs, R_k_from_s, a_bar, stations, N, T, **solve_options)
    system = _compact_system(fk, fs, R_k_from_s, a_bar, stations, N, T)
    minimal = {k: v for k, v in solve_options.items() if k != "sigma_bearing"}
    best: NDArray[np.bool_] | None = None
    first: VelocityEstimate | None = None
    for _ in range(iterations):
        pick = rng.choice(n_f, sample_size, replace=False)
        est = solve_velocity(fk[pick], fs[:, pick], R_k_from_s, a_bar, stations, N, T, **minimal)
        first = first or est
        if est.status == "unobservable":
            return est  # the acceleration test does not depend on the features
        if not est.ok:
            continue
        inliers = system.feature_residuals(est.velocity) < inlier_angle
        if best is None or inliers.sum() > best.sum():
            best = inliers
    if best is None or best.sum() < sample_size:
        assert first is not None
        return VelocityEstimate(
            "degenerate",
            np.full(3, np.nan),
            np.full(n_f, np.nan),
            f"no consensus among {n_f} features ({first.status}: {first.reason})",
            excitation=first.excitation,
            excitation_threshold=first.excitation_threshold,
        )
    return solve_velocity(fk[best], fs[:, best], R_k_from_s, a_bar, stations, N, T, **solve_options)
