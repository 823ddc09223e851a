#include "slam/patch.h"

#include <Eigen/LU>
#include <cmath>
#include <limits>

namespace mavcore::slam {

namespace {
constexpr int kHalf = kPatchSize / 2;
}

PatchTemplate WarpTemplate(const cv::Mat& source, const Eigen::Vector2d& source_uv,
                           const Eigen::Matrix2d& source_from_target) {
  PatchTemplate t;
  // Sample a 10x10 grid (one pixel of border) so that central differences give the
  // gradients of the inner 8x8 patch.
  constexpr int kGrid = kPatchSize + 2;
  float grid[kGrid * kGrid];
  const double max_x = source.cols - 2.0;
  const double max_y = source.rows - 2.0;
  for (int r = 0; r < kGrid; ++r) {
    for (int c = 0; c < kGrid; ++c) {
      const Eigen::Vector2d off(c - 1 - kHalf, r - 1 - kHalf);
      const Eigen::Vector2d p = source_uv + source_from_target * off;
      if (p.x() < 0.0 || p.y() < 0.0 || p.x() > max_x || p.y() > max_y) return t;
      grid[r * kGrid + c] = Bilinear(source, p.x(), p.y());
    }
  }
  double mean = 0.0;
  for (int r = 0; r < kPatchSize; ++r) {
    for (int c = 0; c < kPatchSize; ++c) mean += grid[(r + 1) * kGrid + c + 1];
  }
  mean /= kPatchPixels;
  Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
  double energy = 0.0;
  for (int r = 0; r < kPatchSize; ++r) {
    for (int c = 0; c < kPatchSize; ++c) {
      const int g = (r + 1) * kGrid + c + 1;
      const int i = r * kPatchSize + c;
      t.pixels[i] = static_cast<float>(grid[g] - mean);
      t.grad_x[i] = 0.5f * (grid[g + 1] - grid[g - 1]);
      t.grad_y[i] = 0.5f * (grid[g + kGrid] - grid[g - kGrid]);
      h(0, 0) += t.grad_x[i] * t.grad_x[i];
      h(0, 1) += t.grad_x[i] * t.grad_y[i];
      h(1, 1) += t.grad_y[i] * t.grad_y[i];
      energy += t.pixels[i] * t.pixels[i];
    }
  }
  h(1, 0) = h(0, 1);
  // Flat patches cannot be matched (mean intensity step below ~3 grey levels).
  if (energy < 9.0 * kPatchPixels || h.determinant() < 1e-6) return t;
  t.hessian_inv = h.inverse();
  t.valid = true;
  return t;
}

float Zmssd(const PatchTemplate& t, const cv::Mat& image, int x, int y) {
  if (x < kHalf || y < kHalf || x + kHalf > image.cols || y + kHalf > image.rows) {
    return std::numeric_limits<float>::max();
  }
  int values[kPatchPixels];
  int sum = 0;
  for (int r = 0; r < kPatchSize; ++r) {
    const uint8_t* row = image.ptr<uint8_t>(y - kHalf + r) + (x - kHalf);
    for (int c = 0; c < kPatchSize; ++c) {
      values[r * kPatchSize + c] = row[c];
      sum += row[c];
    }
  }
  const float mean = static_cast<float>(sum) / kPatchPixels;
  float ssd = 0.f;
  for (int i = 0; i < kPatchPixels; ++i) {
    const float d = (values[i] - mean) - t.pixels[i];
    ssd += d * d;
  }
  return ssd;
}

PatchMatch SearchDense(const PatchTemplate& t, const cv::Mat& image,
                       const Eigen::Vector2d& predicted, double radius, float max_score) {
  PatchMatch best;
  // Without corners a flat target (a black frame, a blank wall) scores the template's
  // own energy: accept only clearly better fits.
  float energy = 0.f;
  for (float v : t.pixels) energy += v * v;
  best.score = std::min(max_score, 0.5f * energy);
  const int r = static_cast<int>(std::ceil(radius));
  const int cx = static_cast<int>(std::lround(predicted.x()));
  const int cy = static_cast<int>(std::lround(predicted.y()));
  const double r2 = radius * radius;
  int bx = 0, by = 0;
  for (int y = cy - r; y <= cy + r; ++y) {
    for (int x = cx - r; x <= cx + r; ++x) {
      if ((x - predicted.x()) * (x - predicted.x()) + (y - predicted.y()) * (y - predicted.y()) >
          r2)
        continue;
      const float score = Zmssd(t, image, x, y);  // FLT_MAX outside the image
      if (score < best.score) {
        best.score = score;
        bx = x;
        by = y;
        best.found = true;
      }
    }
  }
  if (!best.found) return best;
  best.uv = Eigen::Vector2d(bx, by);
  best.found = RefineSubPixel(t, image, &best.uv);
  return best;
}

bool RefineSubPixel(const PatchTemplate& t, const cv::Mat& image, Eigen::Vector2d* uv,
                    int iterations) {
  Eigen::Vector2d p = *uv;
  for (int it = 0; it < iterations; ++it) {
    if (p.x() < kHalf + 1 || p.y() < kHalf + 1 || p.x() > image.cols - kHalf - 2 ||
        p.y() > image.rows - kHalf - 2) {
      return false;
    }
    float values[kPatchPixels];
    float mean = 0.f;
    for (int r = 0; r < kPatchSize; ++r) {
      for (int c = 0; c < kPatchSize; ++c) {
        const float v = Bilinear(image, p.x() + c - kHalf, p.y() + r - kHalf);
        values[r * kPatchSize + c] = v;
        mean += v;
      }
    }
    mean /= kPatchPixels;
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (int i = 0; i < kPatchPixels; ++i) {
      const float e = (values[i] - mean) - t.pixels[i];
      b.x() += t.grad_x[i] * e;
      b.y() += t.grad_y[i] * e;
    }
    // Inverse composition: the template moved by delta, so the estimate moves back.
    const Eigen::Vector2d delta = t.hessian_inv * b;
    p -= delta;
    if (delta.squaredNorm() < 1e-4) break;
  }
  if ((p - *uv).norm() > 2.5) return false;
  *uv = p;
  return true;
}

PatchMatch SearchCorners(const PatchTemplate& t, const Level& level,
                         const Eigen::Vector2d& predicted, double radius, float max_score) {
  PatchMatch best;
  best.score = max_score;
  const double r2 = radius * radius;
  const auto [begin, end] = level.CornerRows(static_cast<int>(std::floor(predicted.y() - radius)),
                                             static_cast<int>(std::ceil(predicted.y() + radius)));
  int best_index = -1;
  for (int i = begin; i < end; ++i) {
    const cv::Point2f& c = level.corners[i];
    const double dx = c.x - predicted.x();
    const double dy = c.y - predicted.y();
    if (dx * dx + dy * dy > r2) continue;
    const float score = Zmssd(t, level.image, static_cast<int>(c.x), static_cast<int>(c.y));
    if (score < best.score) {
      best.score = score;
      best_index = i;
    }
  }
  if (best_index < 0) return best;
  best.uv = Eigen::Vector2d(level.corners[best_index].x, level.corners[best_index].y);
  best.found = RefineSubPixel(t, level.image, &best.uv);
  return best;
}

}  // namespace mavcore::slam
