// Patch matching of the tracker (PTAM style, thesis 3.1.1): the 8x8 patch a map
// point was seen with in its source keyframe is warped by the affine map between
// the source view and the predicted view, then compared by zero-mean SSD with the
// corners found near the predicted projection, and refined to sub-pixel accuracy
// by inverse-compositional alignment.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "slam/frame.h"

namespace mavcore::slam {

constexpr int kPatchSize = 8;
constexpr int kPatchPixels = kPatchSize * kPatchSize;

// Bilinear sample of an 8-bit image at (x, y); the caller keeps (x, y) inside.
inline float Bilinear(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const float ax = static_cast<float>(x - x0);
  const float ay = static_cast<float>(y - y0);
  const uint8_t* r0 = image.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = r0 + image.step[0];
  return (1.f - ay) * ((1.f - ax) * r0[0] + ax * r0[1]) + ay * ((1.f - ax) * r1[0] + ax * r1[1]);
}

struct PatchTemplate {
  // Zero-mean intensities of the patch, row-major; offsets (i - 4, j - 4) from the centre.
  float pixels[kPatchPixels];
  // Template gradients (x, y) for the sub-pixel refinement.
  float grad_x[kPatchPixels];
  float grad_y[kPatchPixels];
  Eigen::Matrix2d hessian_inv = Eigen::Matrix2d::Zero();
  bool valid = false;
};

// Samples the template from `source` (the source keyframe's level image) around
// `source_uv` (source level pixels); `source_from_target` maps a target-level pixel
// offset to a source-level pixel offset. Invalid when the patch leaves the image or
// has no texture.
PatchTemplate WarpTemplate(const cv::Mat& source, const Eigen::Vector2d& source_uv,
                           const Eigen::Matrix2d& source_from_target);

// Zero-mean SSD of the template against `image` at integer centre (x, y).
float Zmssd(const PatchTemplate& t, const cv::Mat& image, int x, int y);

struct PatchMatch {
  bool found = false;
  Eigen::Vector2d uv;  // level pixels
  float score = 0.f;   // zero-mean SSD
};

// Best corner of `level` within `radius` of `predicted` (level pixels) whose
// zero-mean SSD is below `max_score`, refined to sub-pixel accuracy.
PatchMatch SearchCorners(const PatchTemplate& t, const Level& level,
                         const Eigen::Vector2d& predicted, double radius, float max_score);

// Best integer position within `radius` of `predicted` (level pixels), without a
// corner list (levels whose corners were not detected), then as SearchCorners.
PatchMatch SearchDense(const PatchTemplate& t, const cv::Mat& image,
                       const Eigen::Vector2d& predicted, double radius, float max_score);

// Inverse-compositional translation refinement of `uv` (level pixels). Returns
// false when it diverges or leaves the image.
bool RefineSubPixel(const PatchTemplate& t, const cv::Mat& image, Eigen::Vector2d* uv,
                    int iterations = 6);

}  // namespace mavcore::slam
