// Metric scale from depth (thesis 3.2, Algorithm 1).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "slam/geometry.h"

namespace mavcore::slam {

// (3.3): depth Z of a pixel from its disparity d against the reference plane at
// Z_f, for focal length f (px) and projector-camera baseline b (m).
double DisparityToDepth(double disparity, double reference_depth, double focal, double baseline);
// Inverse of (3.3), to synthesize disparity images in tests and tools.
double DepthToDisparity(double depth, double reference_depth, double focal, double baseline);

// (3.4) in mavcore's camera convention (x right, y down, z forward): the IR-frame
// point of pixel (x, y) with depth Z. The thesis' minus signs belong to its
// Kinect frame with x, y pointing the other way; `distortion_correction` is its
// (delta_x, delta_y).
Eigen::Vector3d DepthPixelToPoint(
    const Intrinsics& ir, double x, double y, double depth,
    const Eigen::Vector2d& distortion_correction = Eigen::Vector2d::Zero());

// (3.6): a depth image of the IR camera re-projected into the RGB camera
// (T_rgb_ir = [R | t] of the IR camera in the RGB frame), z-buffered, 0 = no reading.
cv::Mat RegisterDepth(const cv::Mat& depth_ir, const Intrinsics& ir, const Intrinsics& rgb,
                      const Pose& T_rgb_ir);

struct ScaleEstimate {
  double scale = 0.0;  // s_f: mean of the kept ratios (0 when none)
  double sigma = 0.0;  // their standard deviation
  int num_kept = 0;
  std::vector<char> kept;  // per input ratio
};

// (3.7)-(3.9) and Algorithm 1: ratios s_i = |p_i^RGB| / |p_v,i| of the visual
// points' distances to the depth points' distances, then the mean with iterative
// rejection of ratios at 2 sigma or more from it. Algorithm 1 as printed deletes
// every ratio once sigma = 0 (all equal); rejection stops there instead.
ScaleEstimate EstimateScale(const std::vector<double>& visual_distances,
                            const std::vector<double>& depth_distances);

}  // namespace mavcore::slam
