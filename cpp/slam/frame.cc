#include "slam/frame.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace mavcore::slam {

cv::Mat ToGray(const cv::Mat& image) {
  MAVCORE_CHECK(!image.empty(), "frame image is empty");
  MAVCORE_CHECK(image.type() == CV_8UC1 || image.type() == CV_8UC3,
                "frame image must be 8-bit grey or 8-bit RGB, got OpenCV type "
                    << image.type() << " with " << image.channels() << " channels");
  if (image.type() == CV_8UC1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  return gray;
}

std::pair<int, int> Level::CornerRows(int y0, int y1) const {
  const int rows = static_cast<int>(row_start.size()) - 1;
  y0 = std::clamp(y0, 0, rows);
  y1 = std::clamp(y1 + 1, 0, rows);
  return {row_start[y0], row_start[y1]};
}

Frame Frame::Create(const cv::Mat& gray, const cv::Mat& depth, double timestamp,
                    const features::CornerOptions& options, int detect_min_level) {
  MAVCORE_CHECK(!gray.empty() && gray.type() == CV_8UC1,
                "frame image must be a non-empty 8-bit grey image");
  MAVCORE_CHECK(gray.cols >= 64 && gray.rows >= 48,
                "frame image too small for a 4-level pyramid: " << gray.cols << "x" << gray.rows);
  Frame frame;
  frame.timestamp = timestamp;
  if (!depth.empty()) {
    MAVCORE_CHECK(depth.type() == CV_32FC1, "depth must be float32 metres");
    MAVCORE_CHECK(depth.size() == gray.size(), "depth size " << depth.cols << "x" << depth.rows
                                                             << " differs from image size "
                                                             << gray.cols << "x" << gray.rows);
    frame.depth = depth.clone();
  }
  const std::vector<cv::Mat> pyramid = features::BuildPyramid(gray.clone(), options.num_levels);
  frame.levels.resize(pyramid.size());
  for (size_t k = 0; k < pyramid.size(); ++k) {
    Level& level = frame.levels[k];
    level.image = pyramid[k];
    level.row_start.assign(level.image.rows + 1, 0);
  }
  for (size_t k = std::max(detect_min_level, 0); k < pyramid.size(); ++k)
    frame.DetectLevel(k, options);
  return frame;
}

void Frame::DetectCorners(const features::CornerOptions& options) {
  for (size_t k = 0; k < levels.size(); ++k) {
    if (!levels[k].has_corners) DetectLevel(k, options);
  }
}

void Frame::DetectLevel(size_t k, const features::CornerOptions& options) {
  Level& level = levels[k];
  level.corners.clear();
  for (const features::Corner& c :
       features::DetectLevel(level.image, static_cast<int>(k), options)) {
    level.corners.emplace_back(c.x, c.y);  // already sorted by row, then column
  }
  level.row_start.assign(level.image.rows + 1, static_cast<int>(level.corners.size()));
  int row = 0;
  for (size_t i = 0; i < level.corners.size(); ++i) {
    const int y = static_cast<int>(level.corners[i].y);
    while (row <= y) level.row_start[row++] = static_cast<int>(i);
  }
  level.has_corners = true;
}

float Frame::DepthAt(double u, double v) const {
  if (depth.empty()) return 0.0f;
  const int x = static_cast<int>(std::lround(u));
  const int y = static_cast<int>(std::lround(v));
  if (x < 1 || y < 1 || x >= depth.cols - 1 || y >= depth.rows - 1) return 0.0f;
  const float z = depth.at<float>(y, x);
  if (!(z > 0.0f) || !std::isfinite(z)) return 0.0f;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const float n = depth.at<float>(y + dy, x + dx);
      if (!(n > 0.0f) || std::abs(n - z) > 0.03f * z) return 0.0f;
    }
  }
  return z;
}

}  // namespace mavcore::slam
