#include "mapping/subsampling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace mavcore::mapping {
namespace {

cv::Mat Plane(int rows, int cols, float z) { return cv::Mat(rows, cols, CV_32FC1, cv::Scalar(z)); }

TEST(MappingStepsForDepth, EndsAndMiddleOfTheLaw) {
  SubsamplingOptions o;  // near 5/10, far 10/20, Z in [0.5, 4]
  EXPECT_EQ(StepsForDepth(o, 0.5).rows, 5);
  EXPECT_EQ(StepsForDepth(o, 0.5).cols, 10);
  EXPECT_EQ(StepsForDepth(o, 4.0).rows, 10);
  EXPECT_EQ(StepsForDepth(o, 4.0).cols, 20);
  // Halfway in depth is halfway in step: 7.5 -> 8 (rounded), 15.
  EXPECT_EQ(StepsForDepth(o, 2.25).rows, 8);
  EXPECT_EQ(StepsForDepth(o, 2.25).cols, 15);
  // Outside [Z_min, Z_max] the law saturates.
  EXPECT_EQ(StepsForDepth(o, 0.1).cols, 10);
  EXPECT_EQ(StepsForDepth(o, 9.0).cols, 20);
}

TEST(MappingStepsForDepth, AsPrintedNearSparse) {
  SubsamplingOptions o;
  std::swap(o.step_rows_near, o.step_rows_far);
  std::swap(o.step_cols_near, o.step_cols_far);
  // (3.12) as printed: Delta = Delta_min + (Delta_max - Delta_min)(Z_max - Z_C)/(Z_max - Z_min).
  for (double z : {0.5, 1.0, 2.0, 3.3, 4.0}) {
    const double expected = 10 + (20 - 10) * (4.0 - z) / 3.5;
    EXPECT_EQ(StepsForDepth(o, z).cols, std::lround(expected)) << z;
  }
}

TEST(MappingStepsForDepth, RejectsBadOptions) {
  SubsamplingOptions o;
  o.z_max = o.z_min;
  EXPECT_THROW(StepsForDepth(o, 1.0), std::invalid_argument);
  o = SubsamplingOptions();
  o.step_cols_far = 0;
  EXPECT_THROW(StepsForDepth(o, 1.0), std::invalid_argument);
  EXPECT_THROW(StepsForDepth(SubsamplingOptions(), std::nan("")), std::invalid_argument);
}

TEST(MappingSubsampleDepth, FullDensityBackProjectsEveryPixel) {
  const cv::Mat depth = Plane(48, 64, 2.0f);
  PinholeIntrinsics K{50.0, 50.0, 31.5, 23.5};
  SubsamplingOptions o = FullDensityOptions();
  o.cell_rows = 48;  // one cell: points come in raster order
  o.cell_cols = 64;
  const ColoredCloud cloud = SubsampleDepth(depth, cv::Mat(), K, Eigen::Matrix4d::Identity(), o);
  ASSERT_EQ(cloud.size(), 48u * 64u);
  EXPECT_TRUE(cloud.rgb.empty());
  // Pixel (r=10, c=20) is point 10*64+20: x = (20-31.5)/50*2, y = (10-23.5)/50*2.
  const float* p = &cloud.xyz[3 * (10 * 64 + 20)];
  EXPECT_FLOAT_EQ(p[0], (20 - 31.5f) / 50.0f * 2.0f);
  EXPECT_FLOAT_EQ(p[1], (10 - 23.5f) / 50.0f * 2.0f);
  EXPECT_FLOAT_EQ(p[2], 2.0f);
}

TEST(MappingSubsampleDepth, CountsFollowTheSteps) {
  SubsamplingOptions o;  // 40x40 cells
  PinholeIntrinsics K;
  // Near plane: steps 5 x 10 -> 8 x 4 samples per cell, 12 x 16 cells in 480x640.
  EXPECT_EQ(
      SubsampleDepth(Plane(480, 640, 0.5f), cv::Mat(), K, Eigen::Matrix4d::Identity(), o).size(),
      12u * 16u * 8u * 4u);
  // Far plane: steps 10 x 20 -> 4 x 2 per cell.
  EXPECT_EQ(
      SubsampleDepth(Plane(480, 640, 4.0f), cv::Mat(), K, Eigen::Matrix4d::Identity(), o).size(),
      12u * 16u * 4u * 2u);
}

TEST(MappingSubsampleDepth, SkipsInvalidPixelsAndEmptyCells) {
  cv::Mat depth = Plane(80, 80, 1.0f);
  depth(cv::Rect(0, 0, 40, 40)).setTo(0.0f);                          // an empty cell
  depth.at<float>(45, 45) = std::numeric_limits<float>::quiet_NaN();  // one bad pixel
  const ColoredCloud full = SubsampleDepth(depth, cv::Mat(), PinholeIntrinsics(),
                                           Eigen::Matrix4d::Identity(), FullDensityOptions());
  EXPECT_EQ(full.size(), 80u * 80u - 40u * 40u - 1u);
  for (float v : full.xyz) EXPECT_TRUE(std::isfinite(v));
}

TEST(MappingSubsampleDepth, ColoursAndWorldFrame) {
  const cv::Mat depth = Plane(40, 40, 1.0f);
  cv::Mat rgb(40, 40, CV_8UC3, cv::Scalar(10, 20, 30));
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  // Camera looking down the world -z axis from 3 m: x_w = x_c, y_w = -y_c, z_w = 3 - z_c.
  T.topLeftCorner<3, 3>() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T.topRightCorner<3, 1>() << 0.5, 0.0, 3.0;
  const ColoredCloud cloud =
      SubsampleDepth(depth, rgb, PinholeIntrinsics(), T, SubsamplingOptions());
  ASSERT_GT(cloud.size(), 0u);
  ASSERT_EQ(cloud.rgb.size(), cloud.xyz.size());
  EXPECT_EQ(cloud.origin, Eigen::Vector3d(0.5, 0.0, 3.0));
  for (size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_FLOAT_EQ(cloud.xyz[3 * i + 2], 2.0f);
    EXPECT_EQ(cloud.rgb[3 * i], 10);
    EXPECT_EQ(cloud.rgb[3 * i + 2], 30);
  }
}

TEST(MappingSubsampleDepth, RejectsWrongImages) {
  const cv::Mat depth16(10, 10, CV_16UC1, cv::Scalar(1000));
  EXPECT_THROW(SubsampleDepth(depth16, cv::Mat(), PinholeIntrinsics(), Eigen::Matrix4d::Identity(),
                              SubsamplingOptions()),
               std::invalid_argument);
  const cv::Mat rgb_small(5, 5, CV_8UC3);
  EXPECT_THROW(SubsampleDepth(Plane(10, 10, 1.0f), rgb_small, PinholeIntrinsics(),
                              Eigen::Matrix4d::Identity(), SubsamplingOptions()),
               std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::mapping
