#include "slam/scale.h"

#include <gtest/gtest.h>

#include <random>

namespace mavcore::slam {
namespace {

TEST(SlamScale, DisparityDepthRoundTrip) {
  // Kinect-like: reference plane 1.5 m, f = 580 px, b = 7.5 cm.
  for (double z : {0.6, 1.0, 1.5, 3.0, 6.0}) {
    const double d = DepthToDisparity(z, 1.5, 580.0, 0.075);
    EXPECT_NEAR(DisparityToDepth(d, 1.5, 580.0, 0.075), z, 1e-12);
  }
  EXPECT_DOUBLE_EQ(DisparityToDepth(0.0, 1.5, 580.0, 0.075), 1.5);  // on the reference plane
  EXPECT_THROW(DisparityToDepth(1.0, 1.5, -1.0, 0.075), std::invalid_argument);
}

TEST(SlamScale, DepthPixelToPointIsThePinholeInverse) {
  const Intrinsics K{500, 510, 320, 240, 640, 480};
  const Eigen::Vector3d p = DepthPixelToPoint(K, 400, 100, 2.0);
  EXPECT_NEAR((K.Project(p) - Eigen::Vector2d(400, 100)).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(p.z(), 2.0);
}

TEST(SlamScale, RegisterDepthAppliesTheExtrinsics) {
  const Intrinsics K{500, 500, 31.5, 23.5, 64, 48};
  cv::Mat depth(48, 64, CV_32FC1, cv::Scalar(2.0f));
  Pose T_rgb_ir = Pose::Identity();
  T_rgb_ir.translation() = Eigen::Vector3d(0.0, 0.0, 0.5);  // IR camera 0.5 m behind along z
  const cv::Mat reg = RegisterDepth(depth, K, K, T_rgb_ir);
  EXPECT_FLOAT_EQ(reg.at<float>(24, 32), 2.5f);
}

TEST(SlamScale, Algorithm1RecoversScaleAndRejectsOutliers) {
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> visual, depth;
  const double true_scale = 0.37;
  for (int i = 0; i < 200; ++i) {
    const double d = 1.0 + 0.02 * i;
    depth.push_back(d);
    visual.push_back(true_scale * d * (1.0 + noise(rng)));
  }
  for (int i = 0; i < 20; ++i) visual[i * 10] *= 1.8;  // wrong depth readings
  const ScaleEstimate s = EstimateScale(visual, depth);
  EXPECT_NEAR(s.scale, true_scale, 0.002);
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(s.kept[i * 10]);
  // The repeated 2-sigma cut also trims the tails of the good ratios (Algorithm 1
  // as specified keeps cutting while anything lies beyond 2 sigma).
  EXPECT_GT(s.num_kept, 100);
}

TEST(SlamScale, EqualRatiosAreAllKept) {
  const ScaleEstimate s = EstimateScale({2, 4, 6}, {1, 2, 3});
  EXPECT_DOUBLE_EQ(s.scale, 2.0);
  EXPECT_EQ(s.num_kept, 3);
}

TEST(SlamScale, MissingDepthIsIgnoredAndSizesMustMatch) {
  const ScaleEstimate s = EstimateScale({2, 4, 6}, {1, 0, 3});
  EXPECT_EQ(s.num_kept, 2);
  EXPECT_FALSE(s.kept[1]);
  EXPECT_EQ(EstimateScale({}, {}).num_kept, 0);
  EXPECT_THROW(EstimateScale({1.0}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::slam
