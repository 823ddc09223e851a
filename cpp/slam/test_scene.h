// Test and benchmark helper: a textured room rendered by ray casting, with exact
// depth, and a smooth hand-held-like camera trajectory. Planes carry procedural
// photo-like texture (multi-scale noise plus blobs), so corners and patches
// behave as on real images; images and depth are exact unless noise is asked for.
#pragma once

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "slam/geometry.h"

namespace mavcore::slam::testing {

struct TexturedPlane {
  Eigen::Vector3d origin, axis_u, axis_v;  // world frame; axes unit and orthogonal
  double metres_per_pixel = 0.004;
  cv::Mat texture;  // CV_32FC1 grey levels
};

inline cv::Mat MakeTexture(int size, unsigned seed) {
  cv::RNG rng(seed);
  cv::Mat coarse(size / 32, size / 32, CV_32FC1), mid(size / 8, size / 8, CV_32FC1),
      fine(size, size, CV_32FC1);
  rng.fill(coarse, cv::RNG::UNIFORM, 0, 1);
  rng.fill(mid, cv::RNG::UNIFORM, 0, 1);
  rng.fill(fine, cv::RNG::UNIFORM, 0, 1);
  cv::resize(coarse, coarse, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
  cv::resize(mid, mid, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 1.5);
  cv::Mat tex = 120.0 * coarse + 80.0 * mid + 60.0 * fine;
  for (int i = 0; i < size / 6; ++i) {
    const cv::Point c(rng.uniform(0, size), rng.uniform(0, size));
    const int r = rng.uniform(3, 14);
    const double value = rng.uniform(0.0, 255.0);
    if (i % 2) {
      cv::circle(tex, c, r, cv::Scalar(value), cv::FILLED, cv::LINE_AA);
    } else {
      cv::rectangle(tex, c, c + cv::Point(r, r + 3), cv::Scalar(value), cv::FILLED);
    }
  }
  cv::normalize(tex, tex, 10, 245, cv::NORM_MINMAX);
  return tex;
}

class Room {
 public:
  // A room seen from the origin looking along +z: back wall at z = 3, floor at
  // y = 1.2 (y down), side walls at x = +-2.2, ceiling at y = -1.5.
  explicit Room(unsigned seed = 1) {
    const int size = 1024;
    auto add = [&](Eigen::Vector3d o, Eigen::Vector3d u, Eigen::Vector3d v, unsigned s) {
      planes_.push_back(TexturedPlane{o, u, v, 0.006, MakeTexture(size, seed * 17 + s)});
    };
    add({-3, -3, 3.0}, {1, 0, 0}, {0, 1, 0}, 1);
    add({-3, 1.2, -3}, {1, 0, 0}, {0, 0, 1}, 2);
    add({-2.2, -3, -3}, {0, 0, 1}, {0, 1, 0}, 3);
    add({2.2, -3, -3}, {0, 0, 1}, {0, 1, 0}, 4);
    add({-3, -1.5, -3}, {1, 0, 0}, {0, 0, 1}, 5);
  }

  // Renders grey image (CV_8UC1) and depth along z (CV_32FC1 metres).
  void Render(const Intrinsics& K, const Pose& T_world_cam, cv::Mat* gray, cv::Mat* depth) const {
    gray->create(K.height, K.width, CV_8UC1);
    depth->create(K.height, K.width, CV_32FC1);
    const Eigen::Matrix3d R = T_world_cam.linear();
    const Eigen::Vector3d c = T_world_cam.translation();
    for (int y = 0; y < K.height; ++y) {
      uint8_t* g = gray->ptr<uint8_t>(y);
      float* d = depth->ptr<float>(y);
      for (int x = 0; x < K.width; ++x) {
        const Eigen::Vector3d ray = R * Eigen::Vector3d((x - K.cx) / K.fx, (y - K.cy) / K.fy, 1.0);
        double best = 1e30;
        const TexturedPlane* hit = nullptr;
        for (const TexturedPlane& p : planes_) {
          const Eigen::Vector3d n = p.axis_u.cross(p.axis_v);
          const double denom = n.dot(ray);
          if (std::abs(denom) < 1e-9) continue;
          const double s = n.dot(p.origin - c) / denom;  // = depth along z (ray has z = 1)
          if (s > 1e-3 && s < best) {
            best = s;
            hit = &p;
          }
        }
        if (hit == nullptr) {
          g[x] = 0;
          d[x] = 0.f;
          continue;
        }
        const Eigen::Vector3d X = c + best * ray - hit->origin;
        const double tu = X.dot(hit->axis_u) / hit->metres_per_pixel;
        const double tv = X.dot(hit->axis_v) / hit->metres_per_pixel;
        g[x] = cv::saturate_cast<uint8_t>(Sample(hit->texture, tu, tv));
        d[x] = static_cast<float>(best);
      }
    }
  }

 private:
  static double Sample(const cv::Mat& t, double u, double v) {
    const int n = t.cols;
    u = std::fmod(u, n - 1.0);
    v = std::fmod(v, n - 1.0);
    if (u < 0) u += n - 1.0;
    if (v < 0) v += n - 1.0;
    const int x = static_cast<int>(u), y = static_cast<int>(v);
    const double ax = u - x, ay = v - y;
    const float* r0 = t.ptr<float>(y);
    const float* r1 = t.ptr<float>(std::min(y + 1, n - 1));
    const int x1 = std::min(x + 1, n - 1);
    return (1 - ay) * ((1 - ax) * r0[x] + ax * r0[x1]) + ay * ((1 - ax) * r1[x] + ax * r1[x1]);
  }
  std::vector<TexturedPlane> planes_;
};

// Smooth trajectory: a figure-of-eight-ish sway of ~0.3 m with a few degrees of
// yaw and pitch, `frames` poses at 30 Hz.
inline std::vector<Pose> SwayTrajectory(int frames, double speed = 1.0) {
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double t = speed * i / 30.0;
    Pose T = Pose::Identity();
    T.translation() = Eigen::Vector3d(0.3 * std::sin(0.9 * t), 0.08 * std::sin(1.8 * t),
                                      0.25 * std::sin(0.45 * t));
    T.linear() = (Eigen::AngleAxisd(0.12 * std::sin(0.7 * t), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.05 * std::sin(1.1 * t), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    poses.push_back(T);
  }
  return poses;
}

// Translation RMSE between estimated and true poses (same frame, no alignment).
inline double TranslationRmse(const std::vector<Pose>& est, const std::vector<Pose>& truth) {
  double sum = 0;
  for (size_t i = 0; i < est.size(); ++i)
    sum += (est[i].translation() - truth[i].translation()).squaredNorm();
  return std::sqrt(sum / est.size());
}

inline Intrinsics TestCamera() { return Intrinsics{525.0, 525.0, 319.5, 239.5, 640, 480}; }

}  // namespace mavcore::slam::testing
