#include "slam/merge.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <unordered_map>

#include "common/check.h"
#include "common/timing.h"
#include "slam/patch.h"
#include "slam/relocalizer.h"

namespace mavcore::slam {

namespace {

using Sim3 = Eigen::Matrix4d;  // [s R | t; 0 1]

Eigen::Vector3d Apply(const Sim3& S, const Eigen::Vector3d& x) {
  return S.topLeftCorner<3, 3>() * x + S.topRightCorner<3, 1>();
}

double ScaleOf(const Sim3& S) { return std::cbrt(S.topLeftCorner<3, 3>().determinant()); }

// A camera pose of B moved into A's frame: rotation R R_b, centre s R c_b + t.
Pose ApplyToPose(const Sim3& S, const Pose& T_b_cam) {
  const double s = ScaleOf(S);
  const Eigen::Matrix3d R = S.topLeftCorner<3, 3>() / s;
  Pose T = Pose::Identity();
  T.linear() = R * T_b_cam.linear();
  T.translation() = Apply(S, T_b_cam.translation());
  Normalize(T);
  return T;
}

struct Correspondence {
  Eigen::Vector3d x_b, x_a;
  Eigen::Vector2d uv_b;  // the B point's measurement in the B keyframe (level-0 pixels)
};

// Umeyama's least-squares similarity (or rigid motion) from B to A points.
Sim3 Fit(const std::vector<Correspondence>& c, const std::vector<int>& use, bool with_scale) {
  Eigen::Matrix3Xd src(3, use.size()), dst(3, use.size());
  for (size_t i = 0; i < use.size(); ++i) {
    src.col(i) = c[use[i]].x_b;
    dst.col(i) = c[use[i]].x_a;
  }
  return Eigen::umeyama(src, dst, with_scale);
}

std::vector<int> Inliers(const std::vector<Correspondence>& c, const Sim3& S, double distance) {
  std::vector<int> in;
  for (size_t i = 0; i < c.size(); ++i) {
    if ((Apply(S, c[i].x_b) - c[i].x_a).norm() <= distance) in.push_back(static_cast<int>(i));
  }
  return in;
}

// Fit to all, then twice to the inliers of the previous fit (the PnP check leaves few
// outliers; this drops the ones a 3D distance exposes).
Sim3 RobustFit(const std::vector<Correspondence>& c, bool with_scale, double distance,
               std::vector<int>* inliers) {
  std::vector<int> use(c.size());
  for (size_t i = 0; i < c.size(); ++i) use[i] = static_cast<int>(i);
  Sim3 S = Fit(c, use, with_scale);
  for (int round = 0; round < 2; ++round) {
    use = Inliers(c, S, distance);
    if (use.size() < 3) break;
    S = Fit(c, use, with_scale);
  }
  *inliers = Inliers(c, S, distance);
  return S;
}

// A B keyframe relocalized in A and confirmed.
struct KeyFrameMatch {
  int b_keyframe = -1;
  int a_keyframe = -1;
  Sim3 S = Sim3::Identity();
  std::vector<Correspondence> correspondences;
};

// Per-pixel small-image distance of a B keyframe to an A keyframe (cameras may differ).
double SmallImageDistance(const SmallImage& query, const SmallImage& kf) {
  const double d =
      query.SameCamera(kf) ? query.Distance(kf) : query.InCamera(kf.camera()).Distance(kf);
  return d / (kf.width() * kf.height());
}

// B keyframe `kb` located in A from its own map points: their descriptors matched
// with those of the points of A's best keyframes, PnP RANSAC on the A points and the
// B points' measurements in kb. The PnP inliers are the 3D correspondences (B point,
// A point, its measurement); false when PnP finds no pose. The pose itself is not
// kept: the 3D fit of the correspondences is checked against the image instead.
bool LocateInA(const KeyFrame& kb, const std::map<int, MapPoint>& b_points, const Map& a,
               const std::vector<int>& ranked, const RelocalizerOptions& ro,
               std::vector<Correspondence>* out) {
  out->clear();
  const KeyFrameSignature& sb = *kb.signature;
  MapPointDescriptors a_side;
  {
    auto lock = a.ReadLock();
    a_side = DescriptorsOfKeyFrames(a, ranked, ro.descriptor_keyframes);
  }
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  std::vector<Correspondence> pairs;
  for (const cv::DMatch& m : MatchDescriptors(sb.descriptors, a_side.descriptors, ro)) {
    auto bp = b_points.find(sb.point_ids[m.queryIdx]);
    if (bp == b_points.end()) continue;
    const Observation* seen = nullptr;
    for (const Observation& o : bp->second.observations) {
      if (o.keyframe == kb.id) seen = &o;
    }
    if (seen == nullptr) continue;
    const Eigen::Vector3d& x_a = a_side.positions[m.trainIdx];
    object.emplace_back(static_cast<float>(x_a.x()), static_cast<float>(x_a.y()),
                        static_cast<float>(x_a.z()));
    image.emplace_back(static_cast<float>(seen->uv.x()), static_cast<float>(seen->uv.y()));
    pairs.push_back(Correspondence{bp->second.position, x_a, seen->uv});
  }
  std::vector<int> inliers;
  if (!SolvePnpRansac(object, image, kb.camera, ro, &inliers)) return false;
  for (int i : inliers) out->push_back(pairs[i]);
  return true;
}

// The affine map from target-level pixel offsets (the view of `T_world_target`, level
// `target_level`) to source-level pixel offsets around world point X, for a surface
// facing the target camera.
Eigen::Matrix2d SourceFromTarget(const Eigen::Vector3d& X, const Pose& T_world_source,
                                 const Intrinsics& K_source, int source_level,
                                 const Pose& T_world_target, const Intrinsics& K_target,
                                 int target_level) {
  const Eigen::Vector3d pt = T_world_target.inverse() * X;
  const Eigen::Vector3d ps = T_world_source.inverse() * X;
  Eigen::Matrix<double, 2, 3> J;  // projection Jacobian in the source camera
  J << K_source.fx / ps.z(), 0, -K_source.fx * ps.x() / (ps.z() * ps.z()), 0, K_source.fy / ps.z(),
      -K_source.fy * ps.y() / (ps.z() * ps.z());
  const Eigen::Matrix3d R_source_target =
      T_world_source.linear().transpose() * T_world_target.linear();
  Eigen::Matrix<double, 3, 2> lateral;  // a level-0 target pixel offset in target metres
  lateral << pt.z() / K_target.fx, 0, 0, pt.z() / K_target.fy, 0, 0;
  return J * R_source_target * lateral * std::ldexp(1.0, target_level - source_level);
}

struct PatchView {
  const Frame* frame = nullptr;
  Pose T_world_cam;
  Intrinsics camera;
  int level = 0;
  Eigen::Vector2d uv0;  // level-0 pixels
};

// Do the two views show the same surface patch? The first view's patch is warped
// into the second's; zero-mean SSD per pixel.
bool PatchesAgree(const PatchView& a, const PatchView& b, const Eigen::Vector3d& X,
                  double max_per_pixel) {
  if (a.level >= static_cast<int>(a.frame->levels.size()) ||
      b.level >= static_cast<int>(b.frame->levels.size()))
    return false;
  const Eigen::Vector3d pa = a.T_world_cam.inverse() * X, pb = b.T_world_cam.inverse() * X;
  if (pa.z() <= 1e-6 || pb.z() <= 1e-6) return false;
  const Eigen::Matrix2d M =
      SourceFromTarget(X, a.T_world_cam, a.camera, a.level, b.T_world_cam, b.camera, b.level);
  const PatchTemplate ta =
      WarpTemplate(a.frame->levels[a.level].image, ZeroToLevel(a.uv0, a.level), M);
  const PatchTemplate tb = WarpTemplate(b.frame->levels[b.level].image, ZeroToLevel(b.uv0, b.level),
                                        Eigen::Matrix2d::Identity());
  if (!ta.valid || !tb.valid) return false;
  double ssd = 0.0;
  for (int i = 0; i < kPatchPixels; ++i) {
    const double d = ta.pixels[i] - tb.pixels[i];
    ssd += d * d;
  }
  return ssd / kPatchPixels <= max_per_pixel;
}

// A hash grid of A's points with cells of the fuse radius.
class PointGrid {
 public:
  explicit PointGrid(double cell) : cell_(cell) {}
  void Add(int id, const Eigen::Vector3d& x) { cells_[Key(Cell(x))].push_back({id, x}); }
  // Ids within `radius` (<= cell) of x, nearest first.
  std::vector<std::pair<double, int>> Near(const Eigen::Vector3d& x, double radius) const {
    std::vector<std::pair<double, int>> out;
    const Eigen::Vector3i c = Cell(x);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const auto& [id, y] : it->second) {
            const double d = (y - x).norm();
            if (d <= radius) out.emplace_back(d, id);
          }
        }
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& x) const {
    return (x / cell_).array().floor().cast<int>();
  }
  static long long Key(const Eigen::Vector3i& c) {
    return (static_cast<long long>(c.x() & 0x1fffff) << 42) |
           (static_cast<long long>(c.y() & 0x1fffff) << 21) | (c.z() & 0x1fffff);
  }
  double cell_;
  std::unordered_map<long long, std::vector<std::pair<int, Eigen::Vector3d>>> cells_;
};

}  // namespace

MergeReport MergeMapsInto(Map* a, const Map& b, const SlamOptions& slam,
                          const MergeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  MAVCORE_CHECK(a != nullptr && a != &b, "merge needs two different maps");
  MAVCORE_CHECK(options.min_keyframes >= 1 && options.min_correspondences >= 3,
                "merge needs at least one keyframe and three correspondences");
  MAVCORE_CHECK(options.fuse_radius > 0, "fuse_radius must be positive");
  MergeReport report;

  std::map<int, KeyFrame> b_keyframes;
  std::map<int, MapPoint> b_points;
  {
    auto lock = b.ReadLock();
    b_keyframes = b.keyframes;
    b_points = b.points;
  }
  // A's signatures (the relocalizer locks A itself: no lock is held across its calls).
  std::map<int, std::shared_ptr<const KeyFrameSignature>> a_signatures;
  {
    auto lock = a->ReadLock();
    for (const auto& [id, kf] : a->keyframes) a_signatures[id] = kf.signature;
  }

  // 1. Overlap. Ranking only (no ESM candidates): the pose comes from PnP.
  RelocalizerOptions ranking = slam.relocalizer;
  ranking.small_image_candidates = 0;
  ranking.small_image_shortlist = 0;
  ranking.use_descriptors = true;
  const Relocalizer relocalizer(ranking);
  struct Query {
    double distance;
    int b_keyframe;
    std::vector<int> ranked;
  };
  std::vector<Query> queries;
  for (const auto& [id, kf] : b_keyframes) {
    if (!kf.signature || kf.signature->small_image.empty()) continue;
    Query q{0.0, id, {}};
    relocalizer.SmallImageCandidates(*a, kf.signature->small_image, &q.ranked);
    if (q.ranked.empty()) continue;
    auto best = a_signatures.find(q.ranked.front());
    if (best == a_signatures.end() || !best->second) continue;  // A grew meanwhile
    q.distance = SmallImageDistance(kf.signature->small_image, best->second->small_image);
    queries.push_back(std::move(q));
  }
  std::stable_sort(queries.begin(), queries.end(),
                   [](const Query& x, const Query& y) { return x.distance < y.distance; });

  std::vector<KeyFrameMatch> verified;
  for (const Query& q : queries) {
    if (report.keyframes_tried >= options.max_query_keyframes ||
        static_cast<int>(verified.size()) >= options.enough_keyframes)
      break;
    ++report.keyframes_tried;
    const KeyFrame& kb = b_keyframes.at(q.b_keyframe);
    KeyFrameMatch m;
    m.b_keyframe = kb.id;
    m.a_keyframe = q.ranked.front();
    if (!LocateInA(kb, b_points, *a, q.ranked, ranking, &m.correspondences)) continue;
    if (static_cast<int>(m.correspondences.size()) < options.min_correspondences) continue;
    std::vector<int> inliers;
    m.S = RobustFit(m.correspondences, options.estimate_scale, options.inlier_distance, &inliers);
    if (static_cast<int>(inliers.size()) < options.min_correspondences) continue;
    // The keyframe moved by its own transform must explain its image: a majority of
    // the kept A points reprojected onto the keyframe's measurements.
    const Pose T_cam_a = ApplyToPose(m.S, kb.T_world_cam).inverse();
    size_t reprojected = 0;
    for (int i : inliers) {
      const Correspondence& c = m.correspondences[i];
      const Eigen::Vector3d p = T_cam_a * c.x_a;
      reprojected +=
          p.z() > 1e-6 && (kb.camera.Project(p) - c.uv_b).norm() <= ranking.pnp_reprojection_px;
    }
    if (reprojected < options.min_reprojected_fraction * inliers.size()) continue;
    std::vector<Correspondence> kept;
    for (int i : inliers) kept.push_back(m.correspondences[i]);
    m.correspondences = std::move(kept);
    verified.push_back(std::move(m));
  }
  report.keyframes_verified = static_cast<int>(verified.size());
  report.overlap_ms = MillisSince(start);

  // 2. One transform: each verified keyframe's hypothesis scored on every
  // correspondence; the keyframes mostly consistent with the best one are kept.
  std::vector<Correspondence> all;
  for (const KeyFrameMatch& m : verified)
    all.insert(all.end(), m.correspondences.begin(), m.correspondences.end());
  int best = -1;
  size_t best_score = 0;
  for (size_t k = 0; k < verified.size(); ++k) {
    const size_t score = Inliers(all, verified[k].S, options.inlier_distance).size();
    if (score > best_score) {
      best_score = score;
      best = static_cast<int>(k);
    }
  }
  std::vector<Correspondence> consensus;
  if (best >= 0) {
    for (const KeyFrameMatch& m : verified) {
      const size_t in =
          Inliers(m.correspondences, verified[best].S, options.inlier_distance).size();
      if (2 * in < m.correspondences.size()) {
        ++report.keyframes_rejected;
        continue;
      }
      ++report.keyframes_matched;
      consensus.insert(consensus.end(), m.correspondences.begin(), m.correspondences.end());
    }
  }
  if (report.keyframes_matched < options.min_keyframes) {
    throw std::runtime_error(
        "no verified overlap between the maps: " + std::to_string(report.keyframes_matched) +
        " consistent keyframe match(es) of " + std::to_string(report.keyframes_tried) + " tried (" +
        std::to_string(report.keyframes_verified) + " verified, " +
        std::to_string(options.min_keyframes) + " needed)");
  }
  std::vector<int> inliers;
  const Sim3 S = RobustFit(consensus, options.estimate_scale, options.inlier_distance, &inliers);
  report.T_a_b = S;
  report.scale = ScaleOf(S);
  report.correspondences = static_cast<int>(consensus.size());
  report.inliers = static_cast<int>(inliers.size());
  double sq = 0.0;
  for (int i : inliers) sq += (Apply(S, consensus[i].x_b) - consensus[i].x_a).squaredNorm();
  report.inlier_rms_m = inliers.empty() ? 0.0 : std::sqrt(sq / inliers.size());

  // 3. B into A: fresh ids, aligned poses and points, duplicates fused.
  const auto fuse_start = std::chrono::steady_clock::now();
  auto lock = a->WriteLock();
  std::map<int, int> keyframe_id;  // B id -> merged id
  for (const auto& [id, kf] : b_keyframes) keyframe_id[id] = a->next_keyframe_id++;
  std::map<int, KeyFrame> moved_keyframes;
  for (const auto& [id, kf] : b_keyframes) {
    KeyFrame k = kf;
    k.id = keyframe_id.at(id);
    k.T_world_cam = ApplyToPose(S, kf.T_world_cam);
    k.mean_depth = kf.mean_depth * report.scale;
    moved_keyframes.emplace(k.id, std::move(k));
  }
  PointGrid grid(options.fuse_radius);
  for (const auto& [id, p] : a->points) grid.Add(id, p.position);
  std::map<int, int> point_id;                 // B id -> merged id
  std::map<int, std::vector<int>> fused_into;  // A point -> merged keyframes observing it
  for (const auto& [bid, bp] : b_points) {
    const Eigen::Vector3d x = Apply(S, bp.position);
    auto src = moved_keyframes.find(
        keyframe_id.count(bp.source_keyframe) ? keyframe_id.at(bp.source_keyframe) : -1);
    int target = -1;
    double target_distance = 0.0;
    if (src != moved_keyframes.end()) {
      const PatchView vb{src->second.frame.get(), src->second.T_world_cam, src->second.camera,
                         bp.source_level, bp.source_uv};
      for (const auto& [d, aid] : grid.Near(x, options.fuse_radius)) {
        const MapPoint& ap = a->points.at(aid);
        auto akf = a->keyframes.find(ap.source_keyframe);
        if (akf == a->keyframes.end()) continue;
        const PatchView va{akf->second.frame.get(), akf->second.T_world_cam, akf->second.camera,
                           ap.source_level, ap.source_uv};
        if (PatchesAgree(va, vb, ap.position, options.max_patch_zmssd_per_pixel)) {
          target = aid;
          target_distance = d;
          break;
        }
      }
    }
    if (target >= 0) {
      MapPoint& ap = a->points.at(target);
      for (Observation o : bp.observations) {
        o.keyframe = keyframe_id.at(o.keyframe);
        const bool seen =
            std::any_of(ap.observations.begin(), ap.observations.end(),
                        [&](const Observation& e) { return e.keyframe == o.keyframe; });
        if (!seen) ap.observations.push_back(o);
      }
      point_id[bid] = target;
      ++report.points_fused;
      report.fused_distances.push_back(target_distance);
      std::vector<int>& seen_by = fused_into[target];
      for (const Observation& o : ap.observations) seen_by.push_back(o.keyframe);
      continue;
    }
    MapPoint p = bp;
    p.id = a->next_point_id++;
    p.position = x;
    p.source_keyframe = keyframe_id.at(bp.source_keyframe);
    for (Observation& o : p.observations) o.keyframe = keyframe_id.at(o.keyframe);
    point_id[bid] = p.id;
    a->points.emplace(p.id, std::move(p));
    ++report.points_added;
  }
  // Signatures keep their small images and descriptors; their point ids follow the
  // renumbering (a fused point's descriptor now describes the A point).
  for (auto& [id, k] : moved_keyframes) {
    if (k.signature) {
      auto s = std::make_shared<KeyFrameSignature>(*k.signature);
      for (int& pid : s->point_ids) pid = point_id.count(pid) ? point_id.at(pid) : -1;
      k.signature = std::move(s);
    }
    a->keyframes.emplace(id, std::move(k));
  }
  report.keyframes_added = static_cast<int>(moved_keyframes.size());
  ++a->version;
  report.fuse_ms = MillisSince(fuse_start);

  // The seam: keyframes observing fused points, those seeing the most first.
  std::map<int, int> seam_count;
  for (const auto& [aid, kfs] : fused_into)
    for (int k : kfs) ++seam_count[k];
  std::vector<std::pair<int, int>> ranked_seam;
  for (const auto& [k, n] : seam_count) ranked_seam.emplace_back(-n, k);
  std::sort(ranked_seam.begin(), ranked_seam.end());
  for (const auto& [n, k] : ranked_seam) {
    if (static_cast<int>(report.seam_keyframes.size()) >= options.max_seam_keyframes) break;
    report.seam_keyframes.push_back(k);
  }
  std::sort(report.seam_keyframes.begin(), report.seam_keyframes.end());
  report.total_ms = MillisSince(start);
  return report;
}

}  // namespace mavcore::slam
