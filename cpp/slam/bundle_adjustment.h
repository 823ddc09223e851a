// Keyframe bundle adjustment with Ceres (thesis 3.1.1: "batch optimization of map
// points and keyframe poses"): reprojection errors with a Huber loss, poses on the
// quaternion manifold, optional depth residuals (rgbd mode). Ceres stays out of
// this header: only bundle_adjustment.cc and ba_residual.h include it.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <vector>

#include "slam/geometry.h"

namespace mavcore::slam {

struct BaCamera {
  Pose T_world_cam = Pose::Identity();
  Intrinsics K;
  bool fixed = false;
};

struct BaPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  bool fixed = false;
};

struct BaObservation {
  int camera = -1;  // key into BaProblem::cameras
  int point = -1;   // key into BaProblem::points
  Eigen::Vector2d uv;
  double sigma = 1.0;  // pixels
  double depth = 0.0;  // measured z (m), used when depth_sigma > 0
  double depth_sigma = 0.0;
};

struct BaProblem {
  std::map<int, BaCamera> cameras;
  std::map<int, BaPoint> points;
  std::vector<BaObservation> observations;
};

struct BaOptions {
  int max_iterations = 10;
  double huber_sigmas = 2.0;  // Huber threshold in units of each residual's sigma
  bool use_depth = false;
  // Asked after each iteration from min_iterations on (iteration 0 = the start):
  // true ends the solve there, keeping the estimate so far (each accepted step
  // lowered the cost). The mapper
  // uses it to yield to a waiting keyframe (PTAM's rule).
  std::function<bool()> should_stop;
  int min_iterations = 0;
  // Test hook: sleep this long after each iteration (emulates a loaded machine).
  double iteration_delay_ms = 0.0;
  // Called after each iteration before should_stop (test hook: StepGate).
  std::function<void()> on_iteration;
};

struct BaSummary {
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int iterations = 0;
  bool usable = false;
  bool stopped_early = false;  // by BaOptions::should_stop
  // Observations whose normalized reprojection error exceeds 3 Huber thresholds
  // after the solve (candidates for culling).
  std::vector<char> outlier;
};

// Solves in place: cameras and points not marked fixed are refined.
BaSummary SolveBundleAdjustment(BaProblem* problem, const BaOptions& options);

}  // namespace mavcore::slam
