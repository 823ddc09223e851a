#include "slam/scale.h"

#include <cmath>
#include <limits>

#include "common/check.h"

namespace mavcore::slam {

double DisparityToDepth(double disparity, double reference_depth, double focal, double baseline) {
  MAVCORE_CHECK(reference_depth > 0 && focal > 0 && baseline > 0,
                "reference depth, focal length and baseline must be positive");
  // (3.3) Z_i = Z_f / (1 + Z_f d_i / (f b))
  const double denom = 1.0 + reference_depth / (focal * baseline) * disparity;
  MAVCORE_CHECK(denom > 0, "disparity " << disparity << " lies beyond infinity");
  return reference_depth / denom;
}

double DepthToDisparity(double depth, double reference_depth, double focal, double baseline) {
  MAVCORE_CHECK(depth > 0, "depth must be positive, got " << depth);
  return (reference_depth / depth - 1.0) * focal * baseline / reference_depth;
}

Eigen::Vector3d DepthPixelToPoint(const Intrinsics& ir, double x, double y, double depth,
                                  const Eigen::Vector2d& distortion_correction) {
  // (3.4) X = Z/f (x - x_c + delta_x), Y = Z/f (y - y_c + delta_y)
  return {depth / ir.fx * (x - ir.cx + distortion_correction.x()),
          depth / ir.fy * (y - ir.cy + distortion_correction.y()), depth};
}

cv::Mat RegisterDepth(const cv::Mat& depth_ir, const Intrinsics& ir, const Intrinsics& rgb,
                      const Pose& T_rgb_ir) {
  MAVCORE_CHECK(depth_ir.type() == CV_32FC1, "depth must be float32 metres");
  cv::Mat out(rgb.height, rgb.width, CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < depth_ir.rows; ++v) {
    const float* row = depth_ir.ptr<float>(v);
    for (int u = 0; u < depth_ir.cols; ++u) {
      if (!(row[u] > 0.f)) continue;
      // (3.6) p^RGB = t + R p^IR
      const Eigen::Vector3d p = T_rgb_ir * DepthPixelToPoint(ir, u, v, row[u]);
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = rgb.Project(p);
      const int x = static_cast<int>(std::lround(uv.x()));
      const int y = static_cast<int>(std::lround(uv.y()));
      if (x < 0 || y < 0 || x >= rgb.width || y >= rgb.height) continue;
      float& z = out.at<float>(y, x);
      if (z == 0.f || p.z() < z) z = static_cast<float>(p.z());
    }
  }
  return out;
}

ScaleEstimate EstimateScale(const std::vector<double>& visual_distances,
                            const std::vector<double>& depth_distances) {
  MAVCORE_CHECK(visual_distances.size() == depth_distances.size(),
                visual_distances.size()
                    << " visual distances for " << depth_distances.size() << " depth distances");
  ScaleEstimate est;
  const size_t n = visual_distances.size();
  std::vector<double> s(n, 0.0);
  est.kept.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    if (depth_distances[i] > 0 && visual_distances[i] > 0) {
      s[i] = visual_distances[i] / depth_distances[i];  // (3.9)
      est.kept[i] = 1;
    }
  }
  bool deleted = true;
  while (deleted) {
    deleted = false;
    double sum = 0.0, sum_sq = 0.0;
    int count = 0;
    for (size_t i = 0; i < n; ++i) {
      if (!est.kept[i]) continue;
      sum += s[i];
      sum_sq += s[i] * s[i];
      ++count;
    }
    if (count == 0) {
      est = ScaleEstimate{0.0, 0.0, 0, std::vector<char>(n, 0)};
      return est;
    }
    est.scale = sum / count;
    est.sigma = std::sqrt(std::max(0.0, sum_sq / count - est.scale * est.scale));
    est.num_kept = count;
    if (est.sigma <= 1e-12 * est.scale) break;
    for (size_t i = 0; i < n; ++i) {
      if (est.kept[i] && std::abs(s[i] - est.scale) >= 2.0 * est.sigma) {
        est.kept[i] = 0;
        deleted = true;
      }
    }
  }
  return est;
}

}  // namespace mavcore::slam
