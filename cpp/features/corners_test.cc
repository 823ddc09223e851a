#include "features/corners.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <stdexcept>

namespace mavcore::features {
namespace {

// Bright squares of side `square`/2 on a dark background, one per grid cell of
// side `square`, starting at the cell origin: every square corner is a corner of
// the segment test (an X-junction of a checkerboard is not: its circle alternates).
cv::Mat SquareGrid(int rows, int cols, int square) {
  cv::Mat image(rows, cols, CV_8UC1, cv::Scalar(30));
  for (int r = 0; r + square / 2 <= rows; r += square) {
    for (int c = 0; c + square / 2 <= cols; c += square) {
      cv::rectangle(image, cv::Rect(c, r, square / 2, square / 2), cv::Scalar(220),
                    cv::FILLED);
    }
  }
  // A little optics blur: on a perfectly sharp corner neighbouring pixels tie in
  // score and non-maximum suppression removes them all, which no camera shows.
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  return image;
}

// Distance of x to the nearest square edge line (multiples of square/2).
float EdgeDistance(float x, int square) {
  const float half = square / 2.0f;
  const float edge = x + 0.5f;  // edges lie between pixels
  return std::abs(edge - half * std::round(edge / half));
}

TEST(BuildPyramid, HalvesEachLevel) {
  cv::Mat image(480, 640, CV_8UC1, cv::Scalar(0));
  auto pyramid = BuildPyramid(image, 4);
  ASSERT_EQ(pyramid.size(), 4u);
  EXPECT_EQ(pyramid[0].data, image.data);  // level 0 is not copied
  EXPECT_EQ(pyramid[3].cols, 80);
  EXPECT_EQ(pyramid[3].rows, 60);
}

TEST(DetectCorners, FindsSquareCorners) {
  cv::Mat image = SquareGrid(480, 640, 40);
  for (CornerDetector detector : {CornerDetector::kFast, CornerDetector::kAgast}) {
    CornerOptions options;
    options.detector = detector;
    options.num_levels = 1;
    options.max_per_cell = 0;
    auto corners = DetectCorners(image, options);
    ASSERT_FALSE(corners.empty());
    // Every detection lies within 2 px of a grid crossing.
    for (const Corner& c : corners) {
      EXPECT_LE(EdgeDistance(c.x, 40), 2.0f);
      EXPECT_LE(EdgeDistance(c.y, 40), 2.0f);
      EXPECT_EQ(c.level, 0);
    }
  }
}

TEST(DetectCorners, BucketingCapsCornersPerCell) {
  cv::Mat image = SquareGrid(480, 640, 12);  // several corners per 32 px cell
  CornerOptions options;
  options.num_levels = 1;
  options.max_per_cell = 3;
  auto corners = DetectCorners(image, options);
  std::map<std::pair<int, int>, int> per_cell;
  for (const Corner& c : corners) {
    per_cell[{static_cast<int>(c.x) / 32, static_cast<int>(c.y) / 32}]++;
  }
  for (const auto& [cell, count] : per_cell) EXPECT_LE(count, 3);
  EXPECT_GT(per_cell.size(), 200u);  // spread over the image
}

TEST(DetectCorners, CoarseLevelsMapToLevelZero) {
  cv::Mat image = SquareGrid(480, 640, 64);
  CornerOptions options;
  options.num_levels = 3;
  options.max_per_cell = 0;
  auto corners = DetectCorners(image, options);
  bool saw_level2 = false;
  for (const Corner& c : corners) {
    if (c.level != 2) continue;
    saw_level2 = true;
    EXPECT_LE(EdgeDistance(c.x, 64), 6.0f);  // 1.5 px at level 2
    EXPECT_LE(EdgeDistance(c.y, 64), 6.0f);
  }
  EXPECT_TRUE(saw_level2);
}

TEST(DetectCorners, RejectsBadInput) {
  CornerOptions options;
  EXPECT_THROW(DetectCorners(cv::Mat(), options), std::invalid_argument);
  EXPECT_THROW(DetectCorners(cv::Mat(10, 10, CV_32FC1), options), std::invalid_argument);
  options.threshold = 0;
  EXPECT_THROW(DetectCorners(cv::Mat(100, 100, CV_8UC1), options), std::invalid_argument);
}

}  // namespace
}  // namespace mavcore::features
