#include "slam/relocalizer.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

#include "common/check.h"
#include "slam/map.h"

namespace mavcore::slam {

namespace {

constexpr int kOrbPatchRadius = 15;  // ORB's 31x31 patch

// Orientation of a corner by its intensity centroid (ORB's measure), degrees.
float IntensityCentroidAngle(const cv::Mat& image, int x, int y) {
  double m01 = 0.0, m10 = 0.0;
  for (int dy = -kOrbPatchRadius; dy <= kOrbPatchRadius; ++dy) {
    const uint8_t* row = image.ptr<uint8_t>(y + dy);
    const int half =
        static_cast<int>(std::sqrt(double(kOrbPatchRadius * kOrbPatchRadius - dy * dy)));
    for (int dx = -half; dx <= half; ++dx) {
      const double v = row[x + dx];
      m10 += dx * v;
      m01 += dy * v;
    }
  }
  return static_cast<float>(std::atan2(m01, m10) * 180.0 / M_PI);
}

const cv::Ptr<cv::ORB>& Orb() {
  // One pyramid level: the descriptor is computed on the corner's own level image.
  static const cv::Ptr<cv::ORB> orb = cv::ORB::create(
      500, 1.2f, 1, kOrbPatchRadius + 7, 0, 2, cv::ORB::HARRIS_SCORE, 2 * kOrbPatchRadius + 1);
  return orb;
}

struct KeyFrameEntry {
  int id = -1;
  Pose T_world_cam;
  std::shared_ptr<const KeyFrameSignature> signature;
};

}  // namespace

const char* RelocalizationMethodName(RelocalizationMethod method) {
  switch (method) {
    case RelocalizationMethod::kSmallImage:
      return "small_image";
    case RelocalizationMethod::kDescriptors:
      return "descriptors";
  }
  return "unknown";
}

cv::Mat DescribeCorners(const Frame& frame, const std::vector<int>& levels,
                        const std::vector<Eigen::Vector2d>& uv0, std::vector<char>* kept) {
  MAVCORE_CHECK(levels.size() == uv0.size(), "one level per corner");
  kept->assign(uv0.size(), 0);
  cv::Mat all(static_cast<int>(uv0.size()), 32, CV_8UC1);
  // ORB keeps 22 px from the border (the rotated 31x31 sampling pattern).
  const int border = kOrbPatchRadius + 7;
  for (size_t level = 0; level < frame.levels.size(); ++level) {
    const cv::Mat& image = frame.levels[level].image;
    std::vector<cv::KeyPoint> keypoints;
    for (size_t i = 0; i < uv0.size(); ++i) {
      if (levels[i] != static_cast<int>(level)) continue;
      const Eigen::Vector2d uv = ZeroToLevel(uv0[i], levels[i]);
      const int x = static_cast<int>(std::lround(uv.x())),
                y = static_cast<int>(std::lround(uv.y()));
      if (x < border || y < border || x >= image.cols - border || y >= image.rows - border)
        continue;
      keypoints.emplace_back(static_cast<float>(x), static_cast<float>(y),
                             2.0f * kOrbPatchRadius + 1, IntensityCentroidAngle(image, x, y), 0.f,
                             0, static_cast<int>(i));
    }
    if (keypoints.empty()) continue;
    cv::Mat descriptors;
    Orb()->compute(image, keypoints, descriptors);  // may drop keypoints: class_id says which
    for (int k = 0; k < descriptors.rows; ++k) {
      const int i = keypoints[k].class_id;
      descriptors.row(k).copyTo(all.row(i));
      (*kept)[i] = 1;
    }
  }
  cv::Mat out;
  for (size_t i = 0; i < uv0.size(); ++i) {
    if ((*kept)[i]) out.push_back(all.row(static_cast<int>(i)));
  }
  return out;
}

std::vector<ObservedPoint> Relocalizer::ObservedPoints(const Map& map, int id) {
  std::vector<ObservedPoint> points;
  for (const auto& [pid, p] : map.points) {
    for (const Observation& o : p.observations) {
      if (o.keyframe == id) {
        points.push_back(ObservedPoint{pid, o.level, o.uv});
        break;
      }
    }
  }
  return points;
}

MapPointDescriptors DescriptorsOfKeyFrames(const Map& map, const std::vector<int>& keyframes,
                                           int count) {
  MapPointDescriptors out;
  const int n = std::min<int>(count, static_cast<int>(keyframes.size()));
  for (int k = 0; k < n; ++k) {
    auto it = map.keyframes.find(keyframes[k]);
    if (it == map.keyframes.end() || !it->second.signature) continue;
    const KeyFrameSignature& s = *it->second.signature;
    for (size_t r = 0; r < s.point_ids.size(); ++r) {
      auto p = map.points.find(s.point_ids[r]);
      if (p == map.points.end()) continue;  // culled since
      out.point_ids.push_back(p->first);
      out.positions.push_back(p->second.position);
      out.descriptors.push_back(s.descriptors.row(static_cast<int>(r)));
    }
  }
  return out;
}

std::vector<cv::DMatch> MatchDescriptors(const cv::Mat& query, const cv::Mat& train,
                                         const RelocalizerOptions& options) {
  std::vector<cv::DMatch> out;
  if (query.empty() || train.empty()) return out;
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query, train, knn, 2);
  std::vector<char> used(train.rows, 0);
  for (const auto& m : knn) {
    if (m.empty() || m[0].distance > options.max_descriptor_distance) continue;
    if (m.size() > 1 && m[0].distance > options.descriptor_ratio * m[1].distance) continue;
    if (used[m[0].trainIdx]) continue;  // one query row per train row
    used[m[0].trainIdx] = 1;
    out.push_back(m[0]);
  }
  return out;
}

std::optional<Pose> SolvePnpRansac(const std::vector<cv::Point3f>& object,
                                   const std::vector<cv::Point2f>& image, const Intrinsics& camera,
                                   const RelocalizerOptions& options, std::vector<int>* inliers) {
  inliers->clear();
  if (static_cast<int>(object.size()) < options.pnp_min_inliers) return std::nullopt;
  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  const bool solved =
      cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, options.pnp_iterations,
                         options.pnp_reprojection_px, 0.999, *inliers, cv::SOLVEPNP_EPNP);
  if (!solved || static_cast<int>(inliers->size()) < options.pnp_min_inliers) return std::nullopt;
  cv::Mat R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  cv::cv2eigen(R_cv, R);
  cv::cv2eigen(tvec, t);
  Pose T_cam_world = Pose::Identity();
  T_cam_world.linear() = R;
  T_cam_world.translation() = t;
  Pose T_world_cam = T_cam_world.inverse();
  Normalize(T_world_cam);
  return T_world_cam;
}

std::shared_ptr<const KeyFrameSignature> Relocalizer::Describe(
    const Frame& frame, const Intrinsics& camera, const std::vector<ObservedPoint>& points) const {
  auto signature = std::make_shared<KeyFrameSignature>();
  signature->small_image = SmallImage(frame.levels[0].image, camera, options_.small_image);
  if (options_.use_descriptors && !points.empty()) {
    std::vector<int> levels;
    std::vector<Eigen::Vector2d> uv;
    for (const ObservedPoint& p : points) {
      levels.push_back(std::clamp(p.level, 0, static_cast<int>(frame.levels.size()) - 1));
      uv.push_back(p.uv);
    }
    std::vector<char> kept;
    signature->descriptors = DescribeCorners(frame, levels, uv, &kept);
    for (size_t i = 0; i < points.size(); ++i) {
      if (kept[i]) signature->point_ids.push_back(points[i].point);
    }
  }
  return signature;
}

std::vector<RelocalizationCandidate> Relocalizer::SmallImageCandidates(
    const Map& map, const SmallImage& query, std::vector<int>* ranked) const {
  std::vector<KeyFrameEntry> entries;
  {
    auto lock = map.ReadLock();
    entries.reserve(map.keyframes.size());
    for (const auto& [kid, kf] : map.keyframes) {
      if (kf.signature && !kf.signature->small_image.empty()) {
        entries.push_back(KeyFrameEntry{kid, kf.T_world_cam, kf.signature});
      }
    }
  }
  // Keyframes of another vehicle's camera (other size or intrinsics) are compared with
  // the query as their camera would have seen it: one resampled query per camera.
  std::vector<SmallImage> resampled;
  resampled.reserve(entries.size());  // never reallocated: `views` points into it
  std::vector<const SmallImage*> views(entries.size(), &query);
  for (size_t i = 0; i < entries.size(); ++i) {
    const SmallImage& kf = entries[i].signature->small_image;
    if (kf.SameCamera(query)) continue;
    auto it = std::find_if(resampled.begin(), resampled.end(),
                           [&](const SmallImage& r) { return r.SameCamera(kf); });
    if (it == resampled.end()) {
      resampled.push_back(query.InCamera(kf.camera()));
      it = resampled.end() - 1;
    }
    views[i] = &*it;
  }
  // Per pixel, so that small images of different sizes rank together.
  std::vector<std::pair<double, int>> distances;
  distances.reserve(entries.size());
  for (size_t i = 0; i < entries.size(); ++i) {
    const SmallImage& kf = entries[i].signature->small_image;
    distances.emplace_back(static_cast<double>(views[i]->Distance(kf)) / (kf.width() * kf.height()),
                           static_cast<int>(i));
  }
  std::sort(distances.begin(), distances.end());
  if (ranked) {
    ranked->clear();
    for (const auto& [d, i] : distances) ranked->push_back(entries[i].id);
  }
  // The closest small images are aligned by ESM and ranked again by the photometric
  // error left after the rotation: a keyframe a few degrees away from the query
  // (pure rotation shifts the whole image) compares badly before alignment.
  struct Aligned {
    double rms;
    int entry;
    double distance;
    Eigen::Matrix3d R_query_kf;
  };
  std::vector<Aligned> aligned;
  const int shortlist = std::max(options_.small_image_candidates, options_.small_image_shortlist);
  for (const auto& [d, i] : distances) {
    if (static_cast<int>(aligned.size()) >= shortlist) break;
    double rms = 0.0, overlap = 0.0;
    // ESM warps the query through its own camera (another vehicle's camera included).
    const Eigen::Matrix3d R =
        query.AlignRotation(entries[i].signature->small_image, Eigen::Matrix3d::Identity(),
                            options_.small_image.esm_iterations, &rms, &overlap);
    // Views that hardly overlap after alignment are no candidates.
    if (overlap < 0.5) rms = 1e9;
    aligned.push_back(Aligned{rms, i, d, R});
  }
  std::stable_sort(aligned.begin(), aligned.end(),
                   [](const Aligned& a, const Aligned& b) { return a.rms < b.rms; });
  std::vector<RelocalizationCandidate> candidates;
  for (const Aligned& a : aligned) {
    if (static_cast<int>(candidates.size()) >= options_.small_image_candidates) break;
    if (a.rms >= 1e9) break;
    const KeyFrameEntry& e = entries[a.entry];
    // The camera is placed at the keyframe, turned by the aligned rotation (about a
    // common centre).
    RelocalizationCandidate c;
    c.keyframe = e.id;
    c.method = RelocalizationMethod::kSmallImage;
    c.score = a.rms;
    c.T_world_cam = e.T_world_cam;
    c.T_world_cam.linear() = e.T_world_cam.linear() * a.R_query_kf.transpose();
    Normalize(c.T_world_cam);
    candidates.push_back(c);
  }
  return candidates;
}

std::optional<RelocalizationCandidate> Relocalizer::DescriptorCandidate(
    const Map& map, const Frame& frame, const Intrinsics& camera,
    const std::vector<int>& keyframes) const {
  if (!options_.use_descriptors || keyframes.empty()) return std::nullopt;
  // The map side: descriptors and current positions of the points of the best keyframes.
  MapPointDescriptors map_side;
  const int best_keyframe = keyframes.front();
  {
    auto lock = map.ReadLock();
    map_side = DescriptorsOfKeyFrames(map, keyframes, options_.descriptor_keyframes);
  }
  const std::vector<Eigen::Vector3d>& positions = map_side.positions;
  if (static_cast<int>(positions.size()) < options_.pnp_min_inliers) return std::nullopt;

  // The query side: its corners, spread over the levels (coarse first: more
  // repeatable under viewpoint change), at most max_query_features.
  std::vector<int> levels;
  std::vector<Eigen::Vector2d> uv0;
  for (int level = static_cast<int>(frame.levels.size()) - 1; level >= 0; --level) {
    const Level& lv = frame.levels[level];
    if (!lv.has_corners) continue;
    const int room = options_.max_query_features - static_cast<int>(uv0.size());
    if (room <= 0) break;
    const int n = static_cast<int>(lv.corners.size());
    const double step = n > room ? double(n) / room : 1.0;
    for (double i = 0; i < n && static_cast<int>(uv0.size()) < options_.max_query_features;
         i += step) {
      const cv::Point2f& c = lv.corners[static_cast<size_t>(i)];
      levels.push_back(level);
      uv0.push_back(LevelToZero(Eigen::Vector2d(c.x, c.y), level));
    }
  }
  std::vector<char> kept;
  const cv::Mat query_descriptors = DescribeCorners(frame, levels, uv0, &kept);
  if (query_descriptors.rows < options_.pnp_min_inliers) return std::nullopt;
  std::vector<Eigen::Vector2d> query_uv;
  for (size_t i = 0; i < uv0.size(); ++i) {
    if (kept[i]) query_uv.push_back(uv0[i]);
  }

  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  for (const cv::DMatch& m : MatchDescriptors(query_descriptors, map_side.descriptors, options_)) {
    const Eigen::Vector3d& X = positions[m.trainIdx];
    const Eigen::Vector2d& uv = query_uv[m.queryIdx];
    object.emplace_back(static_cast<float>(X.x()), static_cast<float>(X.y()),
                        static_cast<float>(X.z()));
    image.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
  }
  std::vector<int> inliers;
  const auto T_world_cam = SolvePnpRansac(object, image, camera, options_, &inliers);
  if (!T_world_cam) return std::nullopt;
  RelocalizationCandidate c;
  c.keyframe = best_keyframe;
  c.method = RelocalizationMethod::kDescriptors;
  c.score = static_cast<double>(inliers.size());
  c.T_world_cam = *T_world_cam;
  return c;
}

}  // namespace mavcore::slam
