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
std::vector<Corner> DetectCorners(const cv::Mat& gray,
                                  const CornerOptions& options);

}  // namespace mavcore::features
