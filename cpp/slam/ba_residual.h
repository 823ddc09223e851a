// The bundle-adjustment measurement of one map point in one keyframe, with analytic
// Jacobians: the pixel reprojection error (1.2) and, with depth, the camera-frame z
// error in the same residual block (u, v, z), as ORB-SLAM2 does for RGB-D. One block
// with hand-derived Jacobians instead of two automatic-differentiation blocks cuts
// the rgbd local BA from 42 to 21 ms of CPU (bench_slam, with dense Schur): the
// mapper's share of the whole process. Parameter blocks: q_cam_world (Eigen order x, y, z, w, on
// ceres::EigenQuaternionManifold), t_cam_world, p_world. Only bundle_adjustment.cc
// and its test include this header (and so Ceres).
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "slam/geometry.h"

namespace mavcore::slam {

class PointObservationCost : public ceres::CostFunction {
 public:
  // depth_sigma > 0 adds the depth residual (z - depth) / depth_sigma.
  PointObservationCost(const Eigen::Vector2d& uv, const Intrinsics& K, double sigma, double depth,
                       double depth_sigma)
      : uv_(uv),
        fx_(K.fx),
        fy_(K.fy),
        cx_(K.cx),
        cy_(K.cy),
        inv_sigma_(1.0 / sigma),
        depth_(depth),
        inv_depth_sigma_(depth_sigma > 0 ? 1.0 / depth_sigma : 0.0) {
    set_num_residuals(depth_sigma > 0 ? 3 : 2);
    mutable_parameter_block_sizes()->assign({4, 3, 3});
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> v(parameters[0]);  // quaternion vector part
    const double w = parameters[0][3];
    const Eigen::Map<const Eigen::Vector3d> t(parameters[1]);
    const Eigen::Map<const Eigen::Vector3d> p(parameters[2]);
    // R(q) p = p + 2 w (v x p) + 2 v x (v x p): Eigen's quaternion-vector product, so
    // that the Jacobian below is that of exactly what is evaluated.
    const Eigen::Vector3d vxp = v.cross(p);
    const Eigen::Vector3d pc = p + 2.0 * w * vxp + 2.0 * v.cross(vxp) + t;
    // Behind the camera the projection is meaningless: rejecting the evaluation
    // makes Ceres shrink the step instead of letting points escape behind cameras.
    if (pc.z() <= 1e-6) return false;
    const double iz = 1.0 / pc.z();
    // (1.2) pinhole projection
    residuals[0] = (fx_ * pc.x() * iz + cx_ - uv_.x()) * inv_sigma_;
    residuals[1] = (fy_ * pc.y() * iz + cy_ - uv_.y()) * inv_sigma_;
    const bool with_depth = num_residuals() == 3;
    if (with_depth) residuals[2] = (pc.z() - depth_) * inv_depth_sigma_;
    if (jacobians == nullptr) return true;

    // d residual / d p_camera
    Eigen::Matrix3d dr_dpc = Eigen::Matrix3d::Zero();
    dr_dpc.row(0) << fx_ * iz * inv_sigma_, 0.0, -fx_ * pc.x() * iz * iz * inv_sigma_;
    dr_dpc.row(1) << 0.0, fy_ * iz * inv_sigma_, -fy_ * pc.y() * iz * iz * inv_sigma_;
    dr_dpc.row(2) << 0.0, 0.0, inv_depth_sigma_;
    const int rows = num_residuals();
    if (jacobians[0] != nullptr) {
      // d(R p)/dw = 2 (v x p); d(R p)/dv = -2 w [p]x - 2 [v x p]x - 2 [v]x [p]x.
      Eigen::Matrix<double, 3, 4> dpc_dq;
      dpc_dq.leftCols<3>() = -2.0 * w * Skew(p) - 2.0 * Skew(vxp) - 2.0 * Skew(v) * Skew(p);
      dpc_dq.col(3) = 2.0 * vxp;
      Store<4>(dr_dpc * dpc_dq, rows, jacobians[0]);
    }
    if (jacobians[1] != nullptr) Store<3>(dr_dpc, rows, jacobians[1]);
    if (jacobians[2] != nullptr) {
      // d(R p)/dp = R(q), written out from the same formula (q not assumed unit).
      const Eigen::Matrix3d R =
          Eigen::Matrix3d::Identity() + 2.0 * w * Skew(v) + 2.0 * Skew(v) * Skew(v);
      Store<3>(dr_dpc * R, rows, jacobians[2]);
    }
    return true;
  }

 private:
  // The first `rows` rows of J, row-major, as Ceres expects (fixed size: no
  // allocation on this hot path).
  template <int Cols>
  static void Store(const Eigen::Matrix<double, 3, Cols>& J, int rows, double* out) {
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < Cols; ++c) out[r * Cols + c] = J(r, c);
    }
  }

  static Eigen::Matrix3d Skew(const Eigen::Vector3d& a) {
    Eigen::Matrix3d S;
    S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
    return S;
  }

  Eigen::Vector2d uv_;
  double fx_, fy_, cx_, cy_, inv_sigma_, depth_, inv_depth_sigma_;
};

}  // namespace mavcore::slam
