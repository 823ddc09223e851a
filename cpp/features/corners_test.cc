#include "features/corners.h"

#include <gtest/gtest.h>

#include <map>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace mavcore::features {
namespace {

// Bright squares of side `square`/2 on a dark background, one per grid cell of
// side `square`, starting at the cell origin: every square corner is a corner of
// the segment test (an X-junction of a checkerboard is not: its circle alternates).
cv::Mat SquareGrid(int rows, int cols, int square) {
  cv::Mat image(rows, cols, CV_8UC1, cv::Scalar(30));
  for (int r = 0; r + square / 2 <= rows; r += square) {
    for (int c = 0; c + square / 2 <= cols; c += square) {
      cv::rectangle(image, cv::Rect(c, r, square / 2, square / 2), cv::Scalar(220), cv::FILLED);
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

// --- AGAST: mavcore's fast path against cv::AGAST ---------------------------

// A camera-like frame: blurred Gaussian noise (texture), filled shapes of random
// grey, then sensor noise.
cv::Mat TexturedImage(int rows, int cols, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat texture(rows, cols, CV_32FC1);
  rng.fill(texture, cv::RNG::NORMAL, 128, 50);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.5);
  cv::Mat image;
  texture.convertTo(image, CV_8UC1, 2.0, -128.0);  // stretch the blurred contrast
  for (int i = 0; i < std::max(4, rows * cols / 4000); ++i) {
    const cv::Point p(rng.uniform(0, cols), rng.uniform(0, rows));
    const cv::Scalar grey(rng.uniform(0, 256));
    switch (rng.uniform(0, 3)) {
      case 0:
        cv::rectangle(image, p, p + cv::Point(rng.uniform(3, 40), rng.uniform(3, 40)), grey,
                      cv::FILLED);
        break;
      case 1:
        cv::circle(image, p, rng.uniform(2, 20), grey, cv::FILLED, cv::LINE_AA);
        break;
      default:
        cv::line(image, p, p + cv::Point(rng.uniform(-50, 50), rng.uniform(-50, 50)), grey,
                 rng.uniform(1, 4));
    }
  }
  cv::Mat noise(rows, cols, CV_16SC1);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  cv::Mat noisy;
  cv::add(image, noise, noisy, cv::noArray(), CV_8UC1);  // saturating
  return noisy;
}

// Flat blocks of four grey levels, no blur or noise: many 4-connected corners of
// equal score, which exercises the tie rules of the blob suppression.
cv::Mat PosterizedImage(int rows, int cols, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat image(rows, cols, CV_8UC1, cv::Scalar(100));
  for (int i = 0; i < std::max(4, rows * cols / 300); ++i) {
    const cv::Point p(rng.uniform(0, cols), rng.uniform(0, rows));
    const cv::Scalar grey(50 * rng.uniform(1, 5));
    if (rng.uniform(0, 2) == 0) {
      cv::rectangle(image, p, p + cv::Point(rng.uniform(1, 12), rng.uniform(1, 12)), grey,
                    cv::FILLED);
    } else {
      cv::circle(image, p, rng.uniform(1, 6), grey, cv::FILLED);
    }
  }
  return image;
}

// Black with white dots and blocks: differences of 255, the top score 254.
cv::Mat SaturatedImage(int rows, int cols, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat image(rows, cols, CV_8UC1, cv::Scalar(0));
  for (int i = 0; i < std::max(4, rows * cols / 200); ++i) {
    const cv::Point p(rng.uniform(0, cols), rng.uniform(0, rows));
    cv::rectangle(image, p, p + cv::Point(rng.uniform(0, 4), rng.uniform(0, 4)), cv::Scalar(255),
                  cv::FILLED);
  }
  return image;
}

struct TestImage {
  std::string name;
  cv::Mat image;
};

std::vector<TestImage> AgastTestImages() {
  std::vector<TestImage> images;
  const cv::Size sizes[] = {{640, 480}, {333, 257}, {64, 48}, {17, 13}, {8, 7}, {7, 7}, {6, 9}};
  uint64_t seed = 1;
  for (const cv::Size& s : sizes) {
    const std::string size = std::to_string(s.width) + "x" + std::to_string(s.height);
    images.push_back({"textured " + size, TexturedImage(s.height, s.width, seed++)});
    images.push_back({"posterized " + size, PosterizedImage(s.height, s.width, seed++)});
    images.push_back({"saturated " + size, SaturatedImage(s.height, s.width, seed++)});
  }
  // A view into a larger image (row step != width).
  cv::Mat big = TexturedImage(300, 400, seed++);
  images.push_back({"ROI 201x150", big(cv::Rect(37, 41, 201, 150))});
  return images;
}

std::string Describe(const cv::KeyPoint& k) {
  return "(" + std::to_string(k.pt.x) + ", " + std::to_string(k.pt.y) + ") response " +
         std::to_string(k.response);
}

void ExpectSameKeypoints(const std::vector<cv::KeyPoint>& actual,
                         const std::vector<cv::KeyPoint>& expected, const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  for (size_t i = 0; i < actual.size(); ++i) {
    const cv::KeyPoint& a = actual[i];
    const cv::KeyPoint& e = expected[i];
    ASSERT_TRUE(a.pt == e.pt && a.response == e.response && a.size == e.size &&
                a.angle == e.angle && a.octave == e.octave && a.class_id == e.class_id)
        << what << ": keypoint " << i << " is " << Describe(a) << ", cv::AGAST has " << Describe(e);
  }
}

TEST(Agast, EqualsOpenCvAgastExactly) {
  size_t raw_total = 0, kept_total = 0, equal_neighbours = 0, top_scores = 0;
  for (const TestImage& t : AgastTestImages()) {
    for (int threshold : {5, 10, 20, 40}) {
      for (bool nonmax : {false, true}) {
        const std::string what =
            t.name + " threshold " + std::to_string(threshold) + (nonmax ? " nonmax" : " raw");
        const auto expected = internal::ReferenceAgast(t.image, threshold, nonmax);
        ExpectSameKeypoints(internal::Agast(t.image, threshold, nonmax), expected, what);
        (nonmax ? kept_total : raw_total) += expected.size();
        if (nonmax) continue;
        for (size_t i = 0; i < expected.size(); ++i) {
          top_scores += expected[i].response == 254.0f;
          equal_neighbours += i > 0 && expected[i - 1].pt.y == expected[i].pt.y &&
                              expected[i - 1].pt.x + 1 == expected[i].pt.x &&
                              expected[i - 1].response == expected[i].response;
        }
      }
    }
  }
  // The comparison is not vacuous: many corners, blobs that suppression thins
  // out, ties inside blobs, and the clamp at 254 all occur.
  EXPECT_GT(raw_total, 100000u);
  EXPECT_LT(kept_total, raw_total / 2);
  EXPECT_GT(kept_total, 10000u);
  EXPECT_GT(equal_neighbours, 1000u);
  EXPECT_GT(top_scores, 100u);
}

// Brute-force segment test: some arc of 9 contiguous circle pixels all brighter
// than centre + b or all darker than centre - b.
bool IsCorner(const cv::Mat& image, int x, int y, int b) {
  // The radius-3 circle, counter-clockwise from the left (RingOffsets starts
  // elsewhere and turns the other way).
  static const cv::Point kCircle[16] = {{-3, 0}, {-3, 1},  {-2, 2},  {-1, 3}, {0, 3},  {1, 3},
                                        {2, 2},  {3, 1},   {3, 0},   {3, -1}, {2, -2}, {1, -3},
                                        {0, -3}, {-1, -3}, {-2, -2}, {-3, -1}};
  const int c = image.at<uchar>(y, x);
  for (int sign : {1, -1}) {
    for (int start = 0; start < 16; ++start) {
      bool arc = true;
      for (int k = 0; k < 9 && arc; ++k) {
        const cv::Point d = kCircle[(start + k) % 16];
        const int p = image.at<uchar>(y + d.y, x + d.x);
        arc = sign * (p - c) > b;
      }
      if (arc) return true;
    }
  }
  return false;
}

// The largest b in [threshold, 254] at which the pixel is a corner (threshold
// if none), by bisection as agast_cornerScore does.
int BisectedScore(const cv::Mat& image, int x, int y, int threshold) {
  int lo = threshold, hi = 255;  // corner at lo (or lo = threshold), not at hi
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    (IsCorner(image, x, y, mid) ? lo : hi) = mid;
  }
  return lo;
}

TEST(Agast, ScoreEqualsBisectionOnEveryPixel) {
  int ring[16];
  size_t corners = 0;
  for (const TestImage& t : AgastTestImages()) {
    if (t.image.cols > 64) continue;  // the small ones, every pixel
    internal::RingOffsets(static_cast<int>(t.image.step), ring);
    for (int threshold : {5, 20, 40, 254, 255}) {
      for (int y = 3; y < t.image.rows - 3; ++y) {
        for (int x = 3; x < t.image.cols - 3; ++x) {
          const int expected = BisectedScore(t.image, x, y, threshold);
          corners += IsCorner(t.image, x, y, threshold);
          ASSERT_EQ(internal::OastScore(&t.image.at<uchar>(y, x), ring, threshold), expected)
              << t.name << " pixel (" << x << ", " << y << ") threshold " << threshold;
        }
      }
    }
  }
  EXPECT_GT(corners, 500u);
}

// DetectLevel's bucketing as it was written before (hash of cells, partial_sort
// of the raster-ordered members, then a row-major sort), for comparison.
std::vector<Corner> ReferenceBucketing(const std::vector<cv::KeyPoint>& keypoints, cv::Size size,
                                       int level, const CornerOptions& o) {
  const int grid_cols = (size.width + o.cell_size - 1) / o.cell_size;
  std::map<int, std::vector<cv::KeyPoint>> cells;
  for (const cv::KeyPoint& kp : keypoints) {
    if (kp.pt.x < o.border || kp.pt.y < o.border || kp.pt.x >= size.width - o.border ||
        kp.pt.y >= size.height - o.border) {
      continue;
    }
    cells[static_cast<int>(kp.pt.y) / o.cell_size * grid_cols +
          static_cast<int>(kp.pt.x) / o.cell_size]
        .push_back(kp);
  }
  std::vector<Corner> corners;
  for (auto& [cell, members] : cells) {
    size_t keep = members.size();
    if (o.max_per_cell > 0 && keep > static_cast<size_t>(o.max_per_cell)) {
      keep = o.max_per_cell;
      std::partial_sort(
          members.begin(), members.begin() + keep, members.end(),
          [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
    }
    for (size_t i = 0; i < keep; ++i) {
      corners.push_back({members[i].pt.x, members[i].pt.y, level, members[i].response});
    }
  }
  std::sort(corners.begin(), corners.end(),
            [](const Corner& a, const Corner& b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
  return corners;
}

void ExpectSameCorners(const std::vector<Corner>& actual, const std::vector<Corner>& expected,
                       const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  for (size_t i = 0; i < actual.size(); ++i) {
    ASSERT_TRUE(actual[i].x == expected[i].x && actual[i].y == expected[i].y &&
                actual[i].level == expected[i].level && actual[i].score == expected[i].score)
        << what << ": corner " << i << " is (" << actual[i].x << ", " << actual[i].y << ") score "
        << actual[i].score << ", expected (" << expected[i].x << ", " << expected[i].y << ") score "
        << expected[i].score;
  }
}

TEST(DetectLevel, AgastAndFastEqualOpenCvWithBucketing) {
  size_t total = 0;
  for (const TestImage& t : AgastTestImages()) {
    for (int max_per_cell : {0, 1, 4}) {
      for (int cell_size : {16, 32}) {
        for (bool nonmax : {true, false}) {
          CornerOptions o;
          o.max_per_cell = max_per_cell;
          o.cell_size = cell_size;
          o.nonmax_suppression = nonmax;
          o.threshold = 10;
          o.border = max_per_cell == 1 ? 0 : 4;
          const std::string what = t.name + " max_per_cell " + std::to_string(max_per_cell) +
                                   " cell " + std::to_string(cell_size) +
                                   (nonmax ? " nonmax" : " raw");
          o.detector = CornerDetector::kAgast;
          const auto agast = ReferenceBucketing(
              internal::ReferenceAgast(t.image, o.threshold, nonmax), t.image.size(), 2, o);
          ExpectSameCorners(DetectLevel(t.image, 2, o), agast, "AGAST " + what);
          total += agast.size();
          o.detector = CornerDetector::kFast;
          std::vector<cv::KeyPoint> fast;
          cv::FAST(t.image, fast, o.threshold, nonmax, cv::FastFeatureDetector::TYPE_9_16);
          ExpectSameCorners(DetectLevel(t.image, 2, o),
                            ReferenceBucketing(fast, t.image.size(), 2, o), "FAST " + what);
        }
      }
    }
  }
  EXPECT_GT(total, 50000u);
}

TEST(DetectCorners, AgastPyramidEqualsOpenCv) {
  const cv::Mat image = TexturedImage(480, 640, 99);
  CornerOptions options;  // defaults: AGAST, 4 levels, threshold 20
  const auto pyramid = BuildPyramid(image, options.num_levels);
  std::vector<Corner> expected;
  for (int level = 0; level < options.num_levels; ++level) {
    const float scale = static_cast<float>(1 << level);
    for (Corner c :
         ReferenceBucketing(internal::ReferenceAgast(pyramid[level], options.threshold, true),
                            pyramid[level].size(), level, options)) {
      c.x = (c.x + 0.5f) * scale - 0.5f;
      c.y = (c.y + 0.5f) * scale - 0.5f;
      expected.push_back(c);
    }
  }
  EXPECT_GT(expected.size(), 1000u);
  ExpectSameCorners(DetectCorners(image, options), expected, "4-level pyramid");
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
