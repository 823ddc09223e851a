// Test and benchmark helper: a textured room rendered by ray casting, with exact
// depth, and a smooth hand-held-like camera trajectory. Planes carry procedural
// photo-like texture (multi-scale noise plus blobs), so corners and patches
// behave as on real images; images and depth are exact unless noise is asked for.
#pragma once

#include <algorithm>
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
  // Compiled on its own (test_scene.cc), without sanitizer instrumentation: see there.
  void Render(const Intrinsics& K, const Pose& T_world_cam, cv::Mat* gray, cv::Mat* depth) const;

 private:
  static double Sample(const cv::Mat& t, double u, double v);
  std::vector<TexturedPlane> planes_;
};

// Distance of a room-frame point to the nearest surface of Room (its five planes).
inline double RoomSurfaceDistance(const Eigen::Vector3d& x) {
  return std::min({std::abs(x.z() - 3.0), std::abs(x.y() - 1.2), std::abs(x.x() + 2.2),
                   std::abs(x.x() - 2.2), std::abs(x.y() + 1.5)});
}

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

// Position error between two poses (metres; same frame, no alignment).
inline double PositionError(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm();
}

// A camera at `position` turned by yaw (about y), then pitch (about x), then roll
// (about z), in degrees.
inline Pose Looking(double yaw_deg, double pitch_deg, const Eigen::Vector3d& position,
                    double roll_deg = 0.0) {
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  T.translation() = position;
  return T;
}

// Views of Room(1) along a trajectory: the true poses with their exact grey images and
// depths (TestCamera()).
struct RenderedSequence {
  std::vector<Pose> truth;
  std::vector<cv::Mat> gray, depth;
};
RenderedSequence RenderSequence(const std::vector<Pose>& truth);

}  // namespace mavcore::slam::testing
