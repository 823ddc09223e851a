// Pinhole intrinsics per pyramid level and small SE(3) helpers for the SLAM core.
//
// Poses follow mavcore's convention: T_a_b maps b-coordinates to a-coordinates.
// Images reaching the core are undistorted (the Python layer rectifies them), so
// the pinhole model (1.2) is exact here.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace mavcore::slam {

using Pose = Eigen::Isometry3d;

struct Intrinsics {
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  int width = 640;
  int height = 480;

  // (1.2) pinhole projection of a camera-frame point with z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
  // Inverse of (1.2): the camera-frame point at depth z (along the optical axis).
  Eigen::Vector3d Backproject(const Eigen::Vector2d& uv, double z) const {
    return {(uv.x() - cx) / fx * z, (uv.y() - cy) / fy * z, z};
  }
  // The same camera on pyramid level k (each level halves the image, pixel-centre
  // convention u_k = (u_0 + 0.5) / 2^k - 0.5, matching features::DetectCorners).
  Intrinsics AtLevel(int level) const {
    const double s = 1.0 / static_cast<double>(1 << level);
    return {fx * s,
            fy * s,
            (cx + 0.5) * s - 0.5,
            (cy + 0.5) * s - 0.5,
            (width + (1 << level) - 1) >> level,
            (height + (1 << level) - 1) >> level};
  }
  bool InImage(const Eigen::Vector2d& uv, double border) const {
    return uv.x() >= border && uv.y() >= border && uv.x() < width - 1 - border &&
           uv.y() < height - 1 - border;
  }
};

inline Eigen::Vector2d LevelToZero(const Eigen::Vector2d& uv, int level) {
  const double s = static_cast<double>(1 << level);
  return (uv.array() + 0.5) * s - 0.5;
}
inline Eigen::Vector2d ZeroToLevel(const Eigen::Vector2d& uv, int level) {
  const double s = 1.0 / static_cast<double>(1 << level);
  return (uv.array() + 0.5) * s - 0.5;
}

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Exponential map of se(3) with the tangent ordered (translation, rotation):
// used as the left increment T <- Exp(xi) T of the pose optimizer.
inline Pose ExpSE3(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d omega = xi.tail<3>();
  const double theta = omega.norm();
  Eigen::Matrix3d R, V;
  const Eigen::Matrix3d W = Skew(omega);
  if (theta < 1e-8) {
    R = Eigen::Matrix3d::Identity() + W;
    V = Eigen::Matrix3d::Identity() + 0.5 * W;
  } else {
    R = Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
    const double a = (1.0 - std::cos(theta)) / (theta * theta);
    const double b = (theta - std::sin(theta)) / (theta * theta * theta);
    V = Eigen::Matrix3d::Identity() + a * W + b * W * W;
  }
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = V * rho;
  return T;
}

// Logarithm of SE(3), same tangent order as ExpSE3.
inline Eigen::Matrix<double, 6, 1> LogSE3(const Pose& T) {
  const Eigen::AngleAxisd aa(T.linear());
  const double theta = aa.angle();
  const Eigen::Vector3d omega = aa.axis() * theta;
  const Eigen::Matrix3d W = Skew(omega);
  Eigen::Matrix3d V_inv = Eigen::Matrix3d::Identity() - 0.5 * W;
  if (theta > 1e-8) {
    const double half = 0.5 * theta;
    const double c = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
    V_inv += c * W * W;
  }
  Eigen::Matrix<double, 6, 1> xi;
  xi << V_inv * T.translation(), omega;
  return xi;
}

// Re-orthonormalize a rotation that accumulated round-off.
inline void Normalize(Pose& T) {
  T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
}

}  // namespace mavcore::slam
