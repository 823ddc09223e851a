#include "slam/pose_optimizer.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace mavcore::slam {

namespace {

constexpr double kTukeyC = 4.685;

double TukeyWeight(double r, double c) {
  if (r >= c) return 0.0;
  const double a = 1.0 - (r / c) * (r / c);
  return a * a;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

Eigen::Matrix<double, 6, 6> Adjoint(const Pose& T) {
  // Ad_T for tangent order (translation, rotation).
  Eigen::Matrix<double, 6, 6> ad = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Matrix3d R = T.linear();
  ad.topLeftCorner<3, 3>() = R;
  ad.topRightCorner<3, 3>() = Skew(T.translation()) * R;
  ad.bottomRightCorner<3, 3>() = R;
  return ad;
}

}  // namespace

bool ReprojectionJacobian(const Intrinsics& K, const Pose& T_cam_world, const PoseMeasurement& m,
                          Eigen::Vector2d* residual, Eigen::Matrix<double, 2, 6>* jacobian) {
  const Eigen::Vector3d p = T_cam_world * m.point_world;
  if (p.z() <= 1e-6) return false;
  const double iz = 1.0 / p.z();
  *residual = K.Project(p) - m.uv;
  if (jacobian != nullptr) {
    // (1.2) differentiated: d(u, v)/d(p_cam), times d(p_cam)/d(xi) = [I, -[p]x].
    Eigen::Matrix<double, 2, 3> dproj;
    dproj << K.fx * iz, 0.0, -K.fx * p.x() * iz * iz, 0.0, K.fy * iz, -K.fy * p.y() * iz * iz;
    jacobian->leftCols<3>() = dproj;
    jacobian->rightCols<3>() = -dproj * Skew(p);
  }
  return true;
}

PoseEstimate OptimizePose(const Intrinsics& K, const std::vector<PoseMeasurement>& measurements,
                          const Pose& T_cam_world, int iterations) {
  PoseEstimate est;
  est.T_cam_world = T_cam_world;
  const size_t n = measurements.size();
  est.inlier.assign(n, 0);
  if (n < 3) return est;

  std::vector<double> errors(n);
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (int it = 0; it < std::max(iterations, 1); ++it) {
    // Normalized errors at the current pose, for the robust scale.
    for (size_t i = 0; i < n; ++i) {
      Eigen::Vector2d r;
      errors[i] = ReprojectionJacobian(K, est.T_cam_world, measurements[i], &r, nullptr)
                      ? r.norm() / measurements[i].sigma
                      : 1e9;
    }
    // Robust sigma from the median (1.4826 MAD for a Gaussian), never below the
    // nominal measurement noise so that a converged pose keeps all inliers.
    const double scale = std::max(1.0, 1.4826 * Median(errors));  // in units of sigma
    const double c = kTukeyC * scale;

    H.setZero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    int used = 0;
    for (size_t i = 0; i < n; ++i) {
      const PoseMeasurement& m = measurements[i];
      Eigen::Vector2d r;
      Eigen::Matrix<double, 2, 6> J;
      if (!ReprojectionJacobian(K, est.T_cam_world, m, &r, &J)) continue;
      const double w = TukeyWeight(r.norm() / m.sigma, c) / (m.sigma * m.sigma);
      if (w <= 0.0) continue;
      ++used;
      H.noalias() += w * J.transpose() * J;
      b.noalias() += w * J.transpose() * r;
      if (m.depth > 0.0 && m.depth_sigma > 0.0) {
        // Depth as a direct measurement of the camera-frame z (rgbd mode).
        const Eigen::Vector3d p = est.T_cam_world * m.point_world;
        const double rz = p.z() - m.depth;
        const double wz =
            TukeyWeight(std::abs(rz) / m.depth_sigma, kTukeyC) / (m.depth_sigma * m.depth_sigma);
        Eigen::Matrix<double, 1, 6> Jz;
        Jz << 0, 0, 1, p.y(), -p.x(), 0;  // third row of [I, -[p]x]
        H.noalias() += wz * Jz.transpose() * Jz;
        b.noalias() += wz * Jz.transpose() * rz;
      }
    }
    if (used < 3) return est;
    const Eigen::Matrix<double, 6, 1> xi = H.ldlt().solve(-b);
    if (!xi.allFinite()) return est;
    est.T_cam_world = ExpSE3(xi) * est.T_cam_world;
    Normalize(est.T_cam_world);
    if (xi.squaredNorm() < 1e-14) {
      est.converged = true;
      break;
    }
  }
  if (iterations > 0) est.converged = true;

  // Final inlier set and covariance at the refined pose, with the nominal scale: the
  // adaptive one follows the median error, so when most matches agree on a wrong
  // pose (a false lock, errors of several pixels) it would call them all inliers.
  const double c = kTukeyC;
  double sq = 0.0;
  H.setZero();
  for (size_t i = 0; i < n; ++i) {
    const PoseMeasurement& m = measurements[i];
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, 6> J;
    if (!ReprojectionJacobian(K, est.T_cam_world, m, &r, &J)) continue;
    if (r.norm() / m.sigma >= c) continue;
    est.inlier[i] = 1;
    ++est.num_inliers;
    sq += r.squaredNorm();
    H.noalias() += J.transpose() * J / (m.sigma * m.sigma);
    if (m.depth > 0.0 && m.depth_sigma > 0.0) {
      const Eigen::Vector3d p = est.T_cam_world * m.point_world;
      Eigen::Matrix<double, 1, 6> Jz;
      Jz << 0, 0, 1, p.y(), -p.x(), 0;
      H.noalias() += Jz.transpose() * Jz / (m.depth_sigma * m.depth_sigma);
    }
  }
  est.rms_pixels = est.num_inliers > 0 ? std::sqrt(sq / est.num_inliers) : 0.0;
  if (est.num_inliers >= 3) {
    // The increment of T_cam_world maps to T_world_cam = T_cw^-1 Exp(-xi): a right
    // increment; the adjoint of T_world_cam turns it into a world-frame left increment.
    const Eigen::Matrix<double, 6, 6> cov_cam =
        H.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
    const Eigen::Matrix<double, 6, 6> ad = Adjoint(est.T_cam_world.inverse());
    est.covariance = ad * cov_cam * ad.transpose();
  } else {
    est.converged = false;
  }
  return est;
}

}  // namespace mavcore::slam
