// One camera frame: grey pyramid, corners per level (row-indexed for fast search
// around a predicted projection) and the optional metric depth image.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "features/corners.h"

namespace mavcore::slam {

// The frame image the tracker wants from what a camera gives: an 8-bit grey image is
// returned as is (a header sharing its pixels), an 8-bit 3-channel one is taken as
// RGB order and converted (OpenCV's RGB2GRAY weights). Anything else, or an empty
// image, throws std::invalid_argument.
cv::Mat ToGray(const cv::Mat& image);

struct Level {
  cv::Mat image;                     // CV_8UC1
  std::vector<cv::Point2f> corners;  // level pixels, sorted by row then column
  std::vector<int> row_start;        // first corner index with y >= row (size rows + 1)
  bool has_corners = false;          // corners detected (see Frame::Create)

  // Indices [begin, end) of corners whose row is in [y0, y1].
  std::pair<int, int> CornerRows(int y0, int y1) const;
};

struct Frame {
  double timestamp = 0.0;
  std::vector<Level> levels;
  cv::Mat depth;  // CV_32FC1 metres at level 0, 0 = no reading; empty without depth

  // Builds the pyramid and detects corners on the levels >= detect_min_level (the
  // others wait for DetectCorners). `gray` is copied (the frame may become a keyframe
  // that outlives the caller's buffer); `depth` is copied when given and must have
  // the image's size.
  static Frame Create(const cv::Mat& gray, const cv::Mat& depth, double timestamp,
                      const features::CornerOptions& options, int detect_min_level = 0);
  // Detects the corners of the levels that have none yet (before the frame becomes
  // a keyframe: new map points and epipolar search need every level's corners).
  void DetectCorners(const features::CornerOptions& options);

  int Width() const { return levels[0].image.cols; }
  int Height() const { return levels[0].image.rows; }
  bool HasDepth() const { return !depth.empty(); }
  // Depth (m) at a level-0 pixel, 0 when out of the image or not measured. A
  // reading is taken only if the 3x3 neighbourhood agrees within 3% (edges of
  // depth discontinuities give mixed-pixel errors otherwise).
  float DepthAt(double u, double v) const;

 private:
  void DetectLevel(size_t k, const features::CornerOptions& options);
};

}  // namespace mavcore::slam
