#include "slam/patch.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

cv::Mat Shifted(const cv::Mat& image, double dx, double dy) {
  cv::Mat out;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(image, out, M, image.size(), cv::INTER_CUBIC);
  return out;
}

TEST(SlamPatch, SubPixelRefinementRecoversAKnownShift) {
  cv::Mat tex;
  testing::MakeTexture(256, 3).convertTo(tex, CV_8UC1);
  // Camera optics blur: bilinear interpolation is then accurate to a few hundredths.
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.0);
  const Eigen::Vector2d centre(128, 128);
  const PatchTemplate t = WarpTemplate(tex, centre, Eigen::Matrix2d::Identity());
  ASSERT_TRUE(t.valid);
  const cv::Mat moved = Shifted(tex, 0.3, -0.6);
  Eigen::Vector2d uv = centre;  // start at the integer position
  ASSERT_TRUE(RefineSubPixel(t, moved, &uv, 10));
  EXPECT_NEAR(uv.x(), 128.3, 0.05);
  EXPECT_NEAR(uv.y(), 127.4, 0.05);
}

TEST(SlamPatch, ZmssdIsZeroOnTheSourceAndInvariantToBrightness) {
  cv::Mat tex;
  testing::MakeTexture(128, 4).convertTo(tex, CV_8UC1);
  const PatchTemplate t = WarpTemplate(tex, Eigen::Vector2d(60, 70), Eigen::Matrix2d::Identity());
  ASSERT_TRUE(t.valid);
  EXPECT_NEAR(Zmssd(t, tex, 60, 70), 0.f, 1e-2);
  cv::Mat brighter = tex + 5;
  EXPECT_NEAR(Zmssd(t, brighter, 60, 70), 0.f, 50.f);  // only saturation changes it
  EXPECT_GT(Zmssd(t, tex, 66, 70), 1000.f);
}

TEST(SlamPatch, DenseSearchFindsAShiftedPatchAndNothingOnAFlatImage) {
  cv::Mat tex;
  testing::MakeTexture(256, 5).convertTo(tex, CV_8UC1);
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.0);
  const PatchTemplate t = WarpTemplate(tex, Eigen::Vector2d(128, 128), Eigen::Matrix2d::Identity());
  ASSERT_TRUE(t.valid);
  const cv::Mat moved = Shifted(tex, 4.3, -2.6);
  const float no_limit = 1e12f;
  const PatchMatch m = SearchDense(t, moved, Eigen::Vector2d(128, 128), 6.0, no_limit);
  ASSERT_TRUE(m.found);
  EXPECT_NEAR(m.uv.x(), 132.3, 0.1);  // 6 refinement iterations, as in tracking
  EXPECT_NEAR(m.uv.y(), 125.4, 0.1);
  const cv::Mat black(256, 256, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(SearchDense(t, black, Eigen::Vector2d(128, 128), 6.0, no_limit).found);
}

TEST(SlamPatch, FlatPatchIsInvalid) {
  cv::Mat flat(64, 64, CV_8UC1, cv::Scalar(100));
  EXPECT_FALSE(WarpTemplate(flat, Eigen::Vector2d(32, 32), Eigen::Matrix2d::Identity()).valid);
  EXPECT_FALSE(WarpTemplate(flat, Eigen::Vector2d(1, 1), Eigen::Matrix2d::Identity()).valid);
}

}  // namespace
}  // namespace mavcore::slam
