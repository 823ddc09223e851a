#include "slam/epipolar.h"

#include <algorithm>

#include "common/check.h"
#include "slam/patch.h"

namespace mavcore::slam {

namespace {

// Midpoint triangulation of two rays (camera centres and world directions). Returns
// false for near-parallel rays.
bool Triangulate(const Eigen::Vector3d& ca, const Eigen::Vector3d& da, const Eigen::Vector3d& cb,
                 const Eigen::Vector3d& db, Eigen::Vector3d* point) {
  const Eigen::Vector3d w = ca - cb;
  const double a = da.dot(da), b = da.dot(db), c = db.dot(db), d = da.dot(w), e = db.dot(w);
  const double denom = a * c - b * b;
  if (denom < 1e-9) return false;
  const double sa = (b * e - c * d) / denom;
  const double sb = (a * e - b * d) / denom;
  if (sa <= 0 || sb <= 0) return false;
  *point = 0.5 * ((ca + sa * da) + (cb + sb * db));
  return true;
}

}  // namespace

EpipolarMatchResult EpipolarMatch(const EpipolarView& source, const EpipolarView& target, int level,
                                  const Eigen::Vector2d& corner_uv, double source_mean_depth,
                                  const EpipolarOptions& options) {
  MAVCORE_CHECK(source.frame != nullptr && target.frame != nullptr,
                "epipolar search needs both frames");
  MAVCORE_CHECK(level >= 0 && level < static_cast<int>(source.frame->levels.size()) &&
                    level < static_cast<int>(target.frame->levels.size()),
                "pyramid level " << level << " missing in a frame");
  EpipolarMatchResult result;
  const PatchTemplate t =
      WarpTemplate(source.frame->levels[level].image, corner_uv, Eigen::Matrix2d::Identity());
  if (!t.valid) return result;
  const Eigen::Vector2d uv0 = LevelToZero(corner_uv, level);
  const Pose T_target_source = target.T_world_cam.inverse() * source.T_world_cam;
  const Eigen::Vector3d ray = source.camera.Backproject(uv0, 1.0);
  const double zmin = std::max(options.min_depth_factor * source_mean_depth, options.min_depth_m);
  const double zmax = options.max_depth_factor * source_mean_depth;
  const Eigen::Vector3d a = T_target_source * (ray * zmin);
  const Eigen::Vector3d b = T_target_source * (ray * zmax);
  if (a.z() <= 0 || b.z() <= 0) return result;
  const Intrinsics Kt = target.camera.AtLevel(level);
  const Eigen::Vector2d ea = Kt.Project(a), eb = Kt.Project(b);
  const Eigen::Vector2d dir = (eb - ea);
  const double len = dir.norm();
  if (len < 1e-6) return result;
  const Eigen::Vector2d unit = dir / len;
  const double band = options.band_pixels;
  const Level& tl = target.frame->levels[level];
  const auto [begin, end] =
      tl.CornerRows(static_cast<int>(std::floor(std::min(ea.y(), eb.y()) - band)),
                    static_cast<int>(std::ceil(std::max(ea.y(), eb.y()) + band)));
  float best_score = static_cast<float>(options.max_zmssd_per_pixel * kPatchPixels);
  int best = -1;
  for (int i = begin; i < end; ++i) {
    const Eigen::Vector2d q(tl.corners[i].x, tl.corners[i].y);
    const Eigen::Vector2d rel = q - ea;
    const double along = rel.dot(unit);
    if (along < -band || along > len + band) continue;
    if (std::abs(rel.x() * unit.y() - rel.y() * unit.x()) > band) continue;
    const float score = Zmssd(t, tl.image, static_cast<int>(q.x()), static_cast<int>(q.y()));
    if (score < best_score) {
      best_score = score;
      best = i;
    }
  }
  if (best < 0) return result;
  Eigen::Vector2d match(tl.corners[best].x, tl.corners[best].y);
  if (!RefineSubPixel(t, tl.image, &match)) return result;
  const Eigen::Vector2d match0 = LevelToZero(match, level);
  const Eigen::Vector3d ca = source.T_world_cam.translation();
  const Eigen::Vector3d cb = target.T_world_cam.translation();
  const Eigen::Vector3d da = source.T_world_cam.linear() * ray;
  const Eigen::Vector3d db = target.T_world_cam.linear() * target.camera.Backproject(match0, 1.0);
  // Below the parallax gate the depth is too uncertain.
  if (da.normalized().dot(db.normalized()) > std::cos(options.min_parallax_rad)) return result;
  Eigen::Vector3d X;
  if (!Triangulate(ca, da, cb, db, &X)) return result;
  const Eigen::Vector3d pa = source.T_world_cam.inverse() * X;
  const Eigen::Vector3d pb = target.T_world_cam.inverse() * X;
  if (pa.z() <= 0 || pb.z() <= 0) return result;
  const double max_error = options.max_reprojection_sigmas * static_cast<double>(1 << level);
  if ((source.camera.Project(pa) - uv0).norm() > max_error ||
      (target.camera.Project(pb) - match0).norm() > max_error) {
    return result;
  }
  result.found = true;
  result.position = X;
  result.target_uv = match0;
  return result;
}

}  // namespace mavcore::slam
