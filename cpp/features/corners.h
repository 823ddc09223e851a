// FAST / AGAST corners over an image pyramid, spread evenly by grid bucketing.
//
// The tracker of thesis 3.1 (PTAM) detects corners on every level of a 4-level
// pyramid; bucketing keeps the strongest few per grid cell so that corners cover
// the whole image instead of clustering on one textured patch.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace mavcore::features {

enum class CornerDetector { kFast, kAgast };

struct CornerOptions {
  // AGAST (OAST 9/16) by default; FAST-9 as an option (thesis 3.1.2).
  CornerDetector detector = CornerDetector::kAgast;
  // Pyramid levels, each half the size of the previous one.
  int num_levels = 4;
  // Intensity difference threshold of the segment test.
  int threshold = 20;
  // Non-maximum suppression inside the detector.
  bool nonmax_suppression = true;
  // Grid cell side in pixels of the level being bucketed.
  int cell_size = 32;
  // Strongest corners kept per cell and level (0 = keep all).
  int max_per_cell = 4;
  // Corners closer than this to the border of their level are dropped, so that a
  // patch of this half-size around them is inside the image.
  int border = 4;
};

struct Corner {
  float x;      // column in level-0 pixels
  float y;      // row in level-0 pixels
  int level;    // pyramid level it was detected on (0 = full resolution)
  float score;  // detector response
};

// Half-sampled pyramid: level 0 is `gray` itself (not copied), level k has size
// ceil(size / 2^k). Throws std::invalid_argument for an empty or non-8-bit image.
std::vector<cv::Mat> BuildPyramid(const cv::Mat& gray, int num_levels);

// Corners of one level image, bucketed, in that level's own pixel coordinates.
std::vector<Corner> DetectLevel(const cv::Mat& level_image, int level,
                                const CornerOptions& options);

// Corners of all levels of `pyramid`, coordinates mapped to level 0 by
// x0 = (x_k + 0.5) 2^k - 0.5 (pixel centres).
std::vector<Corner> DetectCorners(const std::vector<cv::Mat>& pyramid,
                                  const CornerOptions& options);

// Convenience: build the pyramid of `gray` and detect on it.
std::vector<Corner> DetectCorners(const cv::Mat& gray, const CornerOptions& options);

// The steps of DetectLevel, exposed for the equivalence test and the benchmark.
namespace internal {

// AGAST OAST 9/16 keypoints of `image` in raster order, response = corner score,
// equal (positions, responses, order) to cv::AGAST(image, kp, threshold, nonmax,
// OAST_9_16) on an empty `kp`; computed with cv::FAST's SIMD segment test, a
// closed-form score and the blob suppression of cv::AGAST (see corners.cc).
std::vector<cv::KeyPoint> Agast(const cv::Mat& image, int threshold, bool nonmax);

// cv::AGAST itself (OpenCV 4.6 has no SIMD for it: 4.9 ms against 1.0 ms for
// cv::FAST on level 0 of a 640x480 floor frame), the reference `Agast` is tested
// against and bench_corners compares with.
std::vector<cv::KeyPoint> ReferenceAgast(const cv::Mat& image, int threshold, bool nonmax);

// OAST 9/16 score of the pixel at `p` (at least 3 pixels inside the image), as
// cv::AGAST's bisection: the largest b in [threshold, 254] at which it is a
// segment-test corner, `threshold` if it is none. `ring` holds the 16 circle
// offsets in bytes (RingOffsets).
int OastScore(const uchar* p, const int ring[16], int threshold);
void RingOffsets(int step, int ring[16]);

// The grid bucketing of DetectLevel: keypoints outside the border dropped, the
// max_per_cell strongest kept per cell; result sorted by row, then column.
std::vector<Corner> BucketCorners(const std::vector<cv::KeyPoint>& keypoints, cv::Size size,
                                  int level, const CornerOptions& options);

}  // namespace internal

}  // namespace mavcore::features
