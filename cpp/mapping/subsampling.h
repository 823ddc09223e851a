// Depth image -> coloured world point cloud with the multi-resolution subsampling of
// thesis 3.3.1 (3.12).
//
// The image is split into cells of D_R x D_C pixels. Each cell is sampled on a regular
// grid whose row and column steps depend on the cell's mean depth Z_C through the linear
// law (3.12), so that a 640x480 frame (about 300,000 points at full density) becomes a
// few thousand points without losing the geometry a planner needs.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace mavcore::mapping {

struct PinholeIntrinsics {
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
};

// Parameters of (3.12). The law is written as a linear interpolation between the step
// used at Z_min ("near") and the step used at Z_max ("far"):
//   Delta(Z_C) = Delta_far + (Delta_near - Delta_far) (Z_max - Z_C) / (Z_max - Z_min).
// With Delta_near = Delta_max and Delta_far = Delta_min this is (3.12) exactly as printed
// (near cells sparse). The defaults follow the Fig 3.5 caption and issue 4 instead (near
// cells dense, far cells sparse) with the Fig 3.6 values Delta_R 5..10, Delta_C 10..20.
struct SubsamplingOptions {
  int cell_rows = 40;       // D_R, pixels
  int cell_cols = 40;       // D_C, pixels
  int step_rows_near = 5;   // Delta_R at Z_C <= Z_min
  int step_rows_far = 10;   // Delta_R at Z_C >= Z_max
  int step_cols_near = 10;  // Delta_C at Z_C <= Z_min
  int step_cols_far = 20;   // Delta_C at Z_C >= Z_max
  double z_min = 0.5;       // metres: nearest range the sensor measures (Kinect-class)
  double z_max = 4.0;       // metres: farthest range the law distinguishes
};

// Options that keep every valid pixel (steps 1): the full cloud.
SubsamplingOptions FullDensityOptions();

struct SamplingSteps {
  int rows;
  int cols;
};

// (3.12) steps for a cell of mean depth z_c (clamped into [z_min, z_max]), rounded to
// the nearest integer and at least 1. Throws std::invalid_argument on bad options.
SamplingSteps StepsForDepth(const SubsamplingOptions& options, double z_c);

// Throws std::invalid_argument when the options are inconsistent.
void CheckOptions(const SubsamplingOptions& options);

// A point cloud in the world frame: xyz (3 floats a point) and, when an image was
// given, rgb (3 bytes a point, RGB order). The sensor origin is kept for ray casting.
struct ColoredCloud {
  std::vector<float> xyz;
  std::vector<uint8_t> rgb;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  size_t size() const { return xyz.size() / 3; }
};

// Samples `depth` (CV_32FC1 metres, 0 / NaN / inf = no reading) cell by cell with the
// (3.12) steps, back-projects with the pinhole model (1.2) and moves the points to the
// world frame with T_world_cam. `rgb` is empty or CV_8UC3 (RGB) of the same size,
// registered to the depth image. Cells without a valid pixel add nothing.
ColoredCloud SubsampleDepth(const cv::Mat& depth, const cv::Mat& rgb,
                            const PinholeIntrinsics& intrinsics, const Eigen::Matrix4d& T_world_cam,
                            const SubsamplingOptions& options);

}  // namespace mavcore::mapping
