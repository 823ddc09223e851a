// Robust camera pose refinement from 2D (and optionally depth) measurements of
// known 3D points: Gauss-Newton on SE(3) with Tukey's biweight (the tracker's
// "refine the pose to minimize the reprojection error", thesis 3.1.1).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "slam/geometry.h"

namespace mavcore::slam {

struct PoseMeasurement {
  Eigen::Vector3d point_world;
  Eigen::Vector2d uv;        // level-0 pixels
  double sigma = 1.0;        // pixel standard deviation (grows with the pyramid level)
  double depth = 0.0;        // measured z (m), 0 = no depth residual
  double depth_sigma = 0.0;  // its standard deviation (m)
};

struct PoseEstimate {
  Pose T_cam_world = Pose::Identity();
  // Covariance of the left increment xi of T_world_cam = Exp(xi) T_world_cam, tangent
  // order (translation, rotation), world axes: the marginal of the tracking problem.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  std::vector<char> inlier;  // per measurement
  int num_inliers = 0;
  double rms_pixels = 0.0;  // of the inliers' reprojection errors
  bool converged = false;
};

// Residual and Jacobian of one reprojection measurement with respect to the left
// increment of T_cam_world (exposed for the Jacobian test). Returns false behind the camera.
bool ReprojectionJacobian(const Intrinsics& K, const Pose& T_cam_world, const PoseMeasurement& m,
                          Eigen::Vector2d* residual, Eigen::Matrix<double, 2, 6>* jacobian);

// Refines `T_cam_world` by `iterations` robust Gauss-Newton steps. The Tukey scale
// is re-estimated each iteration from the median error, floored at the measurement
// sigma, so that inliers keep full weight once the pose has converged. The final
// inliers are the measurements within the Tukey width at the nominal sigma.
PoseEstimate OptimizePose(const Intrinsics& K, const std::vector<PoseMeasurement>& measurements,
                          const Pose& T_cam_world, int iterations);

}  // namespace mavcore::slam
