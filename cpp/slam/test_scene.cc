// The ray-cast room's renderer, in its own translation unit so that the sanitizer
// trees compile it without instrumentation (cpp/slam/CMakeLists.txt): it is test
// scaffolding, not code under test, and instrumented it took about 90 % of the
// C++ tests' time under AddressSanitizer (perf, Slam.AlgorithmOneScaleIsOneOnAMetricMap:
// its out-of-line, instrumented Eigen calls). Without sanitizers it compiles as before.
#include "slam/test_scene.h"

namespace mavcore::slam::testing {

void Room::Render(const Intrinsics& K, const Pose& T_world_cam, cv::Mat* gray,
                  cv::Mat* depth) const {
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

double Room::Sample(const cv::Mat& t, double u, double v) {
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

RenderedSequence RenderSequence(const std::vector<Pose>& truth) {
  RenderedSequence s;
  s.truth = truth;
  const Room room(1);
  for (const Pose& T : truth) {
    cv::Mat g, d;
    room.Render(TestCamera(), T, &g, &d);
    s.gray.push_back(g);
    s.depth.push_back(d);
  }
  return s;
}

}  // namespace mavcore::slam::testing
