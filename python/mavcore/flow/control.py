"""Flow-based navigation control (thesis 2.2): dynamic region of interest (2.16), left and
right distances and the lateral error (2.17) fed to the PD (2.23), cruise control
(2.18)-(2.19) and motion direction correction (2.20)-(2.21).

Frame: a gravity-levelled navigation frame with the world axes of (1.1), z down
(``e3`` is the gravity direction), so a feature is on the *left* of the motion direction
``v_hat`` when ``(v_hat x f) . e3 < 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field
from scipy import signal

from mavcore.config import ConfigModel

FloatArray = NDArray[np.float64]
E3 = np.array([0.0, 0.0, 1.0])


class NavigationConfig(ConfigModel):
    """Controller parameters; defaults are the thesis values of 2.3 where it gives them."""

    theta_max_deg: float = Field(30.0, description="theta_M, largest RoI offset (2.16)")
    roi_extent_deg: float = Field(80.0, description="angular extent of each lateral RoI")
    roi_elevation_deg: float = Field(
        30.0, description="RoI half extent in elevation at zero offset"
    )
    v_cruise: float = Field(2.44, gt=0, description="v_c, cruise speed in free space (m/s)")
    v_min_ratio: float = Field(0.25, gt=0, lt=1, description="v_m = ratio * v_c")
    d_lateral_safety: float = Field(1.0, gt=0, description="d_ls of (2.17) (m)")
    d_safety: float = Field(1.0, gt=0, description="d_s of (2.19) (m)")
    gamma_v: float = Field(0.25, gt=0, lt=1, description="gamma_v, braking rate in (2.19)")
    gamma_l: float = Field(
        0.25, gt=0, le=1, description="gamma_l, rate of the direction correction"
    )
    f_propulsive: float = Field(1.0, gt=0, description="f_p of (2.18) (N); not given in the thesis")
    f_brake: float = Field(1.6, ge=0, description="F_s of (2.19) (N); not given in the thesis")
    f_max: float = Field(2.5, gt=0, description="saturation of each commanded force (N)")
    pd_num: tuple[float, float] = Field((0.8, 0.008), description="C(s) numerator (2.23)")
    pd_den: tuple[float, float] = Field((0.001, 1.0), description="C(s) denominator (2.23)")
    spatial_window: int = Field(
        2, ge=0, description="neighbours averaged around the minimum distance"
    )
    advanced_features: int = Field(5, ge=1, description="most advanced features averaged in (2.20)")
    max_direction_correction_deg: float = Field(
        45.0, gt=0, description="bound of the planned direction offset"
    )
    distance_quantile: Optional[float] = Field(
        None,
        gt=0,
        lt=1,
        description="use this quantile of each side's distances instead of the minimum "
        "(robust to a few wrong depths from real feature tracks); None: thesis minimum",
    )
    distance_lowpass: float = Field(
        1.0, gt=0, le=1, description="weight of the new distance (1 = no LP filter)"
    )
    side_hold_s: float = Field(
        1.0,
        ge=0,
        description="keep a side's last distance this long when its RoI holds no depth "
        "(0: the side reads as free at once)",
    )
    carry_saturated_impulse: bool = Field(
        True,
        description="deliver the part of the PD force cut by f_max in the next periods, so "
        "the lateral momentum change of the linear design (2.23) is kept",
    )
    direction_correction: bool = True
    mass: float = Field(
        0.5, gt=0, description="vehicle mass (kg), scales the direction-alignment force"
    )

    @property
    def v_min(self) -> float:
        return self.v_min_ratio * self.v_cruise


def roi_offset(speed: float, theta_max: float, v_min: float, v_max: float) -> float:
    """(2.16): RoI offset angle toward the motion direction (same unit as theta_max)."""
    if speed <= v_min:
        return 0.0
    return theta_max * (1.0 - np.exp(-4.0 * (speed - v_min) / (v_max - v_min)))


def horizontal_unit(v: ArrayLike) -> FloatArray:
    """Unit vector of the horizontal part of v (zero vector when v is vertical or zero)."""
    h = np.asarray(v, dtype=float).reshape(3).copy()
    h[2] = 0.0
    n = np.linalg.norm(h)
    return h / n if n > 0 else np.zeros(3)


def select_roi(
    points: ArrayLike,
    v_hat: ArrayLike,
    theta_of_deg: float,
    extent_deg: float = 80.0,
    elevation_deg: float = 30.0,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Left and right masks of the dynamic RoI (2.16), Fig 2.6.

    Each region spans ``extent_deg`` of azimuth, centred on the side direction (90 deg
    from ``v_hat``) rotated forward by ``theta_of``: azimuth in
    ``[90 - theta_of - extent/2, 90 - theta_of + extent/2]``, so the cone straight ahead,
    where the flow vanishes, is left out. The elevation half extent shrinks
    symmetrically with the offset (``elevation * (1 - theta_of / 90)``).
    """
    f = np.atleast_2d(np.asarray(points, dtype=float))
    vh = horizontal_unit(v_hat)
    if not np.any(vh):
        raise ValueError("the RoI needs a horizontal motion direction")
    fh = f.copy()
    fh[:, 2] = 0.0
    along = fh @ vh
    side = np.cross(vh, fh) @ E3  # < 0 on the left
    azimuth = np.degrees(np.arctan2(np.abs(side), along))
    elevation = np.degrees(np.arctan2(-f[:, 2], np.linalg.norm(fh, axis=1)))
    centre = 90.0 - theta_of_deg
    in_az = np.abs(azimuth - centre) <= extent_deg / 2
    in_el = np.abs(elevation) <= elevation_deg * (1.0 - theta_of_deg / 90.0)
    valid = np.all(np.isfinite(f), axis=1)
    base = in_az & in_el & valid
    return base & (side < 0), base & (side > 0)


def axis_distances(points: ArrayLike, v_hat: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Distance along the motion direction ``s = f . v_hat`` and from the forward axis
    ``d = |s v_hat - f|`` of each feature (2.2.2)."""
    f = np.atleast_2d(np.asarray(points, dtype=float))
    u = np.asarray(v_hat, dtype=float).reshape(3)
    u = u / np.linalg.norm(u)
    s = f @ u
    return s, np.linalg.norm(np.outer(s, u) - f, axis=1)


def min_mean_distance(s: ArrayLike, d: ArrayLike, window: int = 2) -> float:
    """Minimum of the distance vector sorted by ``s``, averaged with its ``window``
    neighbours on each side (the local spatial mean of 2.2.2). ``inf`` without features."""
    s = np.asarray(s, dtype=float)
    d = np.asarray(d, dtype=float)
    if len(d) == 0:
        return float("inf")
    ds = d[np.argsort(s)]
    i = int(np.argmin(ds))
    return float(np.mean(ds[max(0, i - window) : i + window + 1]))


def lateral_error(d_left: float, d_right: float, d_ls: float) -> float:
    """(2.17): positive when the vehicle should move left."""
    if d_left + d_right < 2.0 * d_ls:
        return (d_left - d_right) / d_ls
    if d_left >= d_ls and d_right < d_ls:
        return 1.0 - d_right / d_ls
    if d_left < d_ls and d_right >= d_ls:
        return d_left / d_ls - 1.0
    return 0.0


def cruise_force(speed: float, d: float, cfg: NavigationConfig) -> float:
    """(2.18)-(2.19): virtual force along the motion direction (N).

    As printed, the propulsive term ``f_p (1 - exp(-4 |v| / v_c))`` grows with speed and
    has no equilibrium at ``v_c``. mavcore reads it as ``f_p (1 - exp(-4 (v_c - |v|) /
    v_c))``: it pushes with almost ``f_p`` from rest, vanishes at ``v_c`` and brakes
    above it, so the speed settles at ``v_c`` in free space. The braking term (2.19) is
    used as printed; it acts only when ``|v| > v_m`` and ``d < d_s`` and balances the
    propulsive term at a speed between ``v_m`` and ``v_c`` that falls as ``d`` shrinks.
    The sum is saturated at ``+-f_max``.
    """
    v_c, v_m = cfg.v_cruise, cfg.v_min
    f = cfg.f_propulsive * (1.0 - np.exp(-4.0 * (v_c - speed) / v_c))
    if speed > v_m and d < cfg.d_safety:
        f -= (
            cfg.f_brake
            * (1.0 - np.exp(-4.0 * (cfg.d_safety - d) / (cfg.gamma_v * cfg.d_safety)))
            * (1.0 - np.exp(-4.0 * (speed - v_m) / (v_c - v_m)))
        )
    return float(np.clip(f, -cfg.f_max, cfg.f_max))


def direction_correction(
    points_left: ArrayLike, points_right: ArrayLike, v: ArrayLike, n_advanced: int = 5
) -> float:
    """(2.20)-(2.21): signed angle (rad, positive = turn right, i.e. about +z down) from
    the velocity to the free-space direction ``p_f``.

    ``p_f`` is the midpoint of the mean of the ``n_advanced`` most advanced features
    (largest ``s``) of each side. The thesis prints ``(f_r - f_l) / 2``, a vector across
    the corridor; the midpoint ``(f_r + f_l) / 2`` is the one that points to free space.
    (2.21) gives the unsigned angle; the sign comes from ``(v x p_f) . e3``. Zero when a
    side has no features, or when ``p_f`` is not ahead of the vehicle (at the end of the
    walls the most advanced features lie behind it and would ask for a U-turn).
    """
    L = np.atleast_2d(np.asarray(points_left, dtype=float)).reshape(-1, 3)
    R = np.atleast_2d(np.asarray(points_right, dtype=float)).reshape(-1, 3)
    vh = horizontal_unit(v)
    if len(L) == 0 or len(R) == 0 or not np.any(vh):
        return 0.0

    def most_advanced(P: FloatArray) -> FloatArray:
        order = np.argsort(P @ vh)[::-1][:n_advanced]
        return P[order].mean(axis=0)

    p_f = 0.5 * (most_advanced(R) + most_advanced(L))  # (2.20), midpoint reading
    p_f[2] = 0.0
    norm = np.linalg.norm(p_f)
    if norm == 0 or p_f @ vh <= 0:
        return 0.0
    cos = np.clip(p_f @ vh / norm, -1.0, 1.0)
    angle = float(np.arccos(cos))  # (2.21)
    return angle if np.cross(vh, p_f) @ E3 >= 0 else -angle


class DiscreteFilter:
    """A SISO transfer function discretized with scipy (backward differences by default:
    the pole of C(s) at 1/0.001 s is far above the control rate, and backward differences
    keep it stable and non-oscillating, unlike Tustin)."""

    def __init__(self, num: ArrayLike, den: ArrayLike, dt: float, method: str = "backward_diff"):
        b, a, _ = signal.cont2discrete(
            (np.asarray(num, float), np.asarray(den, float)), dt, method=method
        )
        self.b = np.atleast_1d(np.squeeze(b))
        self.a = np.atleast_1d(np.squeeze(a))
        self.b = self.b / self.a[0]
        self.a = self.a / self.a[0]
        self._zi = np.zeros(max(len(self.a), len(self.b)) - 1)

    def reset(self) -> None:
        self._zi[:] = 0.0

    def __call__(self, x: float) -> float:
        y, self._zi = signal.lfilter(self.b, self.a, [x], zi=self._zi)
        return float(y[0])


@dataclass
class ControlOutput:
    """One controller update: horizontal force command (N, navigation frame) and the
    quantities behind it."""

    force: FloatArray
    e_lateral: float
    d_left: float
    d_right: float
    theta_of_deg: float
    f_cruise: float
    f_lateral: float
    delta_psi: float
    psi_planned: float
    n_left: int
    n_right: int


@dataclass
class NavigationController:
    """Reactive controller fed with depth maps (points in the navigation frame, relative to
    the vehicle) and the estimated velocity; call :meth:`update` at the image rate ``dt``."""

    config: NavigationConfig
    dt: float
    psi_mission: float = 0.0
    psi_planned: float = 0.0
    _pd: DiscreteFilter = field(init=False)
    _d_filt: list = field(init=False)
    _blind_s: list = field(init=False)
    _f_lat_pending: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        self.psi_planned = self.psi_mission
        self._pd = DiscreteFilter(self.config.pd_num, self.config.pd_den, self.dt)
        self._d_filt = [None, None]
        self._blind_s = [0.0, 0.0]

    def _lowpass(self, i: int, value: float) -> float:
        a = self.config.distance_lowpass
        prev = self._d_filt[i]
        # A side whose RoI holds no depth this period keeps its last distance for
        # side_hold_s: walls do not vanish between two images, and letting d jump to inf
        # switches (2.17) to another branch whose step the derivative action of (2.23)
        # turns into a kick toward the wall just lost from view.
        if not np.isfinite(value) and prev is not None and np.isfinite(prev):
            self._blind_s[i] += self.dt
            if self._blind_s[i] <= self.config.side_hold_s + 1e-9:
                return prev
        elif np.isfinite(value):
            self._blind_s[i] = 0.0
        if prev is None or not np.isfinite(prev) or not np.isfinite(value) or a >= 1.0:
            self._d_filt[i] = value
        else:
            self._d_filt[i] = a * value + (1 - a) * prev
        return self._d_filt[i]

    def _side_distance(self, s: FloatArray, d: FloatArray) -> float:
        q = self.config.distance_quantile
        finite = np.isfinite(d)
        if q is None or not finite.any():
            return min_mean_distance(s[finite], d[finite], self.config.spatial_window)
        return float(np.quantile(d[finite], q))

    def update(self, points: ArrayLike, velocity: ArrayLike) -> ControlOutput:
        cfg = self.config
        v = np.asarray(velocity, dtype=float).reshape(3)
        speed = float(np.linalg.norm(v[:2]))
        planned = np.array([np.cos(self.psi_planned), np.sin(self.psi_planned), 0.0])
        # Below a crawl the measured direction is noise: use the planned one.
        v_hat = horizontal_unit(v) if speed > 0.1 * cfg.v_min else planned
        theta_of = roi_offset(speed, cfg.theta_max_deg, cfg.v_min, cfg.v_cruise)
        P = np.atleast_2d(np.asarray(points, dtype=float)).reshape(-1, 3)
        left, right = select_roi(P, v_hat, theta_of, cfg.roi_extent_deg, cfg.roi_elevation_deg)
        sL, dL = axis_distances(P[left], v_hat) if left.any() else (np.zeros(0), np.zeros(0))
        sR, dR = axis_distances(P[right], v_hat) if right.any() else (np.zeros(0), np.zeros(0))
        d_left = self._lowpass(0, self._side_distance(sL, dL))
        d_right = self._lowpass(1, self._side_distance(sR, dR))
        e = lateral_error(d_left, d_right, cfg.d_lateral_safety)  # (2.17)
        # (2.23) is a lead network, K_d = 0.8 N s per unit error with its zero at 0.01 rad/s:
        # on the double integrator of the lateral axis it sets m v_lat ~ -K_d e, so the
        # centring comes from the integral of the derivative action. Cutting the force at
        # f_max would lose that momentum for good (K_p alone needs ~100 s), so the cut part
        # is delivered in the next periods instead (impulse-preserving saturation).
        f_raw = self._pd(e) + (self._f_lat_pending if cfg.carry_saturated_impulse else 0.0)
        f_lat = float(np.clip(f_raw, -cfg.f_max, cfg.f_max))
        self._f_lat_pending = f_raw - f_lat
        f_cru = cruise_force(speed, min(d_left, d_right), cfg)  # (2.18)-(2.19)
        dpsi = 0.0
        if cfg.direction_correction:
            dpsi = direction_correction(P[left], P[right], v_hat, cfg.advanced_features)
            heading_v = float(np.arctan2(v_hat[1], v_hat[0]))
            target = heading_v + dpsi
            step = np.angle(np.exp(1j * (target - self.psi_planned)))
            self.psi_planned += cfg.gamma_l * float(step)
            # Stay within a bound of the direction the mission planned.
            lim = np.radians(cfg.max_direction_correction_deg)
            offset = np.angle(np.exp(1j * (self.psi_planned - self.psi_mission)))
            self.psi_planned = self.psi_mission + float(np.clip(offset, -lim, lim))
        planned = np.array([np.cos(self.psi_planned), np.sin(self.psi_planned), 0.0])
        left_normal = np.cross(planned, E3)  # 90 deg to the left of the planned direction
        force = f_cru * planned + f_lat * left_normal
        if cfg.direction_correction:
            # Turn the velocity onto the corrected direction: the cruise force alone only
            # sets the speed, so the velocity across the planned direction is removed at
            # the rate gamma_l per image period.
            f_align = -cfg.mass * cfg.gamma_l / self.dt * float(v @ left_normal)
            force = force + float(np.clip(f_align, -cfg.f_max, cfg.f_max)) * left_normal
        return ControlOutput(
            force,
            e,
            d_left,
            d_right,
            theta_of,
            f_cru,
            f_lat,
            dpsi,
            self.psi_planned,
            int(left.sum()),
            int(right.sum()),
        )
