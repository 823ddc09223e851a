#include "features/corners.h"

#include <algorithm>
#include <unordered_map>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace mavcore::features {

namespace {

void CheckOptions(const CornerOptions& o) {
  MAVCORE_CHECK(o.num_levels >= 1 && o.num_levels <= 8,
                "num_levels must be in [1, 8], got " << o.num_levels);
  MAVCORE_CHECK(o.threshold > 0 && o.threshold < 256,
                "threshold must be in [1, 255], got " << o.threshold);
  MAVCORE_CHECK(o.cell_size > 0, "cell_size must be positive, got " << o.cell_size);
  MAVCORE_CHECK(o.max_per_cell >= 0,
                "max_per_cell must be >= 0, got " << o.max_per_cell);
  MAVCORE_CHECK(o.border >= 0, "border must be >= 0, got " << o.border);
}

void CheckImage(const cv::Mat& image) {
  MAVCORE_CHECK(!image.empty(), "image is empty");
  MAVCORE_CHECK(image.type() == CV_8UC1,
                "image must be single-channel 8-bit, got OpenCV type " << image.type());
}

}  // namespace

std::vector<cv::Mat> BuildPyramid(const cv::Mat& gray, int num_levels) {
  CheckImage(gray);
  MAVCORE_CHECK(num_levels >= 1, "num_levels must be >= 1, got " << num_levels);
  std::vector<cv::Mat> pyramid;
  pyramid.reserve(num_levels);
  pyramid.push_back(gray);
  for (int k = 1; k < num_levels; ++k) {
    const cv::Mat& prev = pyramid.back();
    MAVCORE_CHECK(prev.cols >= 2 && prev.rows >= 2,
                  "image too small for " << num_levels << " pyramid levels");
    cv::Mat next;
    // 2x2 box averaging, as PTAM's half-sampling: cheap and alias-free enough
    // for corner detection.
    cv::resize(prev, next, cv::Size((prev.cols + 1) / 2, (prev.rows + 1) / 2), 0, 0,
               cv::INTER_AREA);
    pyramid.push_back(next);
  }
  return pyramid;
}

std::vector<Corner> DetectLevel(const cv::Mat& level_image, int level,
                                const CornerOptions& options) {
  CheckOptions(options);
  CheckImage(level_image);
  std::vector<cv::KeyPoint> keypoints;
  if (options.detector == CornerDetector::kFast) {
    cv::FAST(level_image, keypoints, options.threshold, options.nonmax_suppression,
             cv::FastFeatureDetector::TYPE_9_16);
  } else {
    cv::AGAST(level_image, keypoints, options.threshold, options.nonmax_suppression,
              cv::AgastFeatureDetector::OAST_9_16);
  }

  const int border = options.border;
  const int cols = level_image.cols;
  const int rows = level_image.rows;
  const int grid_cols = (cols + options.cell_size - 1) / options.cell_size;
  std::unordered_map<int, std::vector<const cv::KeyPoint*>> cells;
  for (const cv::KeyPoint& kp : keypoints) {
    if (kp.pt.x < border || kp.pt.y < border || kp.pt.x >= cols - border ||
        kp.pt.y >= rows - border) {
      continue;
    }
    const int cell = static_cast<int>(kp.pt.y) / options.cell_size * grid_cols +
                     static_cast<int>(kp.pt.x) / options.cell_size;
    cells[cell].push_back(&kp);
  }

  std::vector<Corner> corners;
  corners.reserve(keypoints.size());
  for (auto& [cell, members] : cells) {
    auto by_score = [](const cv::KeyPoint* a, const cv::KeyPoint* b) {
      return a->response > b->response;
    };
    size_t keep = members.size();
    if (options.max_per_cell > 0 && keep > static_cast<size_t>(options.max_per_cell)) {
      keep = options.max_per_cell;
      std::partial_sort(members.begin(), members.begin() + keep, members.end(), by_score);
    }
    for (size_t i = 0; i < keep; ++i) {
      corners.push_back({members[i]->pt.x, members[i]->pt.y, level, members[i]->response});
    }
  }
  // Deterministic order (row-major) whatever the hash map did.
  std::sort(corners.begin(), corners.end(), [](const Corner& a, const Corner& b) {
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  return corners;
}

std::vector<Corner> DetectCorners(const std::vector<cv::Mat>& pyramid,
                                  const CornerOptions& options) {
  CheckOptions(options);
  MAVCORE_CHECK(!pyramid.empty(), "pyramid has no levels");
  std::vector<Corner> all;
  const int levels = std::min<int>(options.num_levels, pyramid.size());
  for (int level = 0; level < levels; ++level) {
    const float scale = static_cast<float>(1 << level);
    for (Corner c : DetectLevel(pyramid[level], level, options)) {
      // Pixel centres: level-k pixel u covers level-0 pixels [u*2^k, (u+1)*2^k).
      c.x = (c.x + 0.5f) * scale - 0.5f;
      c.y = (c.y + 0.5f) * scale - 0.5f;
      all.push_back(c);
    }
  }
  return all;
}

std::vector<Corner> DetectCorners(const cv::Mat& gray, const CornerOptions& options) {
  CheckOptions(options);
  return DetectCorners(BuildPyramid(gray, options.num_levels), options);
}

}  // namespace mavcore::features
