#include "mapping/subsampling.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"

namespace mavcore::mapping {

SubsamplingOptions FullDensityOptions() {
  SubsamplingOptions o;
  o.step_rows_near = o.step_rows_far = 1;
  o.step_cols_near = o.step_cols_far = 1;
  return o;
}

void CheckOptions(const SubsamplingOptions& o) {
  MAVCORE_CHECK(o.cell_rows > 0 && o.cell_cols > 0,
                "cell size must be positive, got " << o.cell_rows << "x" << o.cell_cols);
  MAVCORE_CHECK(o.step_rows_near >= 1 && o.step_rows_far >= 1 && o.step_cols_near >= 1 &&
                    o.step_cols_far >= 1,
                "sampling steps must be >= 1, got rows "
                    << o.step_rows_near << ".." << o.step_rows_far << ", cols " << o.step_cols_near
                    << ".." << o.step_cols_far);
  MAVCORE_CHECK(o.z_min > 0.0 && o.z_max > o.z_min,
                "need 0 < z_min < z_max, got z_min=" << o.z_min << " z_max=" << o.z_max);
}

namespace {

// (3.12) for one image axis.
int Step(int near_step, int far_step, double z_c, double z_min, double z_max) {
  const double z = std::clamp(z_c, z_min, z_max);
  const double step = far_step + (near_step - far_step) * (z_max - z) / (z_max - z_min);
  return std::max(1, static_cast<int>(std::lround(step)));
}

bool Valid(float z) { return std::isfinite(z) && z > 0.0f; }

}  // namespace

SamplingSteps StepsForDepth(const SubsamplingOptions& o, double z_c) {
  CheckOptions(o);
  // std::clamp passes a NaN through and lround(NaN) is undefined (it gave steps 1 x 1).
  MAVCORE_CHECK(std::isfinite(z_c), "cell depth z_c must be finite, got " << z_c);
  return {Step(o.step_rows_near, o.step_rows_far, z_c, o.z_min, o.z_max),
          Step(o.step_cols_near, o.step_cols_far, z_c, o.z_min, o.z_max)};
}

ColoredCloud SubsampleDepth(const cv::Mat& depth, const cv::Mat& rgb, const PinholeIntrinsics& K,
                            const Eigen::Matrix4d& T_world_cam, const SubsamplingOptions& o) {
  CheckOptions(o);
  MAVCORE_CHECK(!depth.empty() && depth.type() == CV_32FC1,
                "depth must be a non-empty float32 (H, W) image in metres");
  MAVCORE_CHECK(rgb.empty() || (rgb.type() == CV_8UC3 && rgb.size() == depth.size()),
                "rgb must be empty or a uint8 (H, W, 3) image of the depth's size "
                    << depth.rows << "x" << depth.cols);
  MAVCORE_CHECK(K.fx > 0 && K.fy > 0, "focal lengths must be positive");

  const Eigen::Matrix3f R = T_world_cam.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T_world_cam.topRightCorner<3, 1>().cast<float>();
  const float inv_fx = static_cast<float>(1.0 / K.fx);
  const float inv_fy = static_cast<float>(1.0 / K.fy);
  const float cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
  const bool full = o.step_rows_near == 1 && o.step_rows_far == 1 && o.step_cols_near == 1 &&
                    o.step_cols_far == 1;

  ColoredCloud cloud;
  cloud.origin = T_world_cam.topRightCorner<3, 1>();
  const size_t expected = full ? depth.total() : depth.total() / 25;
  cloud.xyz.reserve(3 * expected);
  if (!rgb.empty()) cloud.rgb.reserve(3 * expected);

  auto add = [&](int r, int c, float z) {
    // (1.2) back-projection, then p_world = R p_cam + t.
    const Eigen::Vector3f p_cam((c - cx) * inv_fx * z, (r - cy) * inv_fy * z, z);
    const Eigen::Vector3f p = R * p_cam + t;
    cloud.xyz.insert(cloud.xyz.end(), {p.x(), p.y(), p.z()});
    if (!rgb.empty()) {
      const uint8_t* px = rgb.ptr<uint8_t>(r) + 3 * c;
      cloud.rgb.insert(cloud.rgb.end(), {px[0], px[1], px[2]});
    }
  };

  for (int r0 = 0; r0 < depth.rows; r0 += o.cell_rows) {
    const int r1 = std::min(depth.rows, r0 + o.cell_rows);
    for (int c0 = 0; c0 < depth.cols; c0 += o.cell_cols) {
      const int c1 = std::min(depth.cols, c0 + o.cell_cols);
      SamplingSteps steps{1, 1};
      if (!full) {
        // Z_C of (3.12): mean of the cell's valid depths.
        double sum = 0.0;
        int count = 0;
        for (int r = r0; r < r1; ++r) {
          const float* row = depth.ptr<float>(r);
          for (int c = c0; c < c1; ++c) {
            if (Valid(row[c])) {
              sum += row[c];
              ++count;
            }
          }
        }
        if (count == 0) continue;
        steps = {Step(o.step_rows_near, o.step_rows_far, sum / count, o.z_min, o.z_max),
                 Step(o.step_cols_near, o.step_cols_far, sum / count, o.z_min, o.z_max)};
      }
      // The sampling grid is centred in the cell (offset half a step, at most half the
      // cell) so that neighbouring cells with equal steps join into one regular grid.
      const int dr = std::min(steps.rows / 2, (r1 - r0 - 1) / 2);
      const int dc = std::min(steps.cols / 2, (c1 - c0 - 1) / 2);
      for (int r = r0 + dr; r < r1; r += steps.rows) {
        const float* row = depth.ptr<float>(r);
        for (int c = c0 + dc; c < c1; c += steps.cols) {
          if (Valid(row[c])) add(r, c, row[c]);
        }
      }
    }
  }
  return cloud;
}

}  // namespace mavcore::mapping
