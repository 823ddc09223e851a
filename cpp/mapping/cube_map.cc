#include "mapping/cube_map.h"

#include <algorithm>
#include <cmath>
#include <mutex>

#include "common/check.h"

namespace mavcore::mapping {

namespace {

// Checked before the key grid is built with it.
double CheckedCubeSize(const CubeMapOptions& o) {
  MAVCORE_CHECK(o.cube_size > 0.0, "cube_size must be positive, got " << o.cube_size);
  return o.cube_size;
}

}  // namespace

CubeMap::CubeMap(const CubeMapOptions& options)
    : options_(options), grid_(CheckedCubeSize(options)) {
  MAVCORE_CHECK(options.obstacle_threshold >= 1, "obstacle_threshold must be >= 1");
  MAVCORE_CHECK(options.free_weight >= 0.0,
                "free_weight must be >= 0, got " << options.free_weight);
  MAVCORE_CHECK(options.vanish_distance >= 0.0 && options.vanish_time >= 0.0,
                "vanishing distance and time must be >= 0 (0 = off)");
}

void CubeMap::MovePose(const Eigen::Vector3d& camera, double time) {
  MAVCORE_CHECK(camera.allFinite() && std::isfinite(time),
                "camera position and time must be finite");
  MAVCORE_CHECK(!has_pose_ || time >= time_,
                "time must not decrease: " << time << " after " << time_);
  if (has_pose_) odometer_ += (camera - last_camera_).norm();
  last_camera_ = camera;
  time_ = time;
  has_pose_ = true;
}

void CubeMap::CheckPoints(const float* xyz, size_t n) const {
  for (size_t i = 0; i < n; ++i) {
    MAVCORE_CHECK(
        std::isfinite(xyz[3 * i]) && std::isfinite(xyz[3 * i + 1]) && std::isfinite(xyz[3 * i + 2]),
        "point " << i << " is not finite");
  }
}

void CubeMap::UpdatePose(const Eigen::Vector3d& camera, double time) {
  std::unique_lock lock(mutex_);
  MovePose(camera, time);
}

size_t CubeMap::Vanish() {
  std::unique_lock lock(mutex_);
  return DropStale();
}

void CubeMap::SetClock(double odometer, double time) {
  std::unique_lock lock(mutex_);
  odometer_ = odometer;
  time_ = time;
}

void CubeMap::Set(const Key& key, const Cube& cube) {
  std::unique_lock lock(mutex_);
  cubes_[key] = cube;
}

void CubeMap::Clear() {
  std::unique_lock lock(mutex_);
  cubes_.clear();
}

size_t CubeMap::size() const {
  std::shared_lock lock(mutex_);
  return cubes_.size();
}

double CubeMap::odometer() const {
  std::shared_lock lock(mutex_);
  return odometer_;
}

double CubeMap::time() const {
  std::shared_lock lock(mutex_);
  return time_;
}

CubeMap::Key CubeMap::KeyOf(const Eigen::Vector3d& p) const {
  Key key;
  MAVCORE_CHECK(grid_.coordToKeyChecked(p.x(), p.y(), p.z(), key),
                "point (" << p.transpose() << ") outside the cube map's range");
  return key;
}

Eigen::Vector3d CubeMap::Centre(const Key& key) const {
  const octomap::point3d c = grid_.keyToCoord(key);
  return {c.x(), c.y(), c.z()};
}

void CubeMap::Refresh(Cube& cube) const {
  cube.last_time = time_;
  cube.last_odometer = odometer_;
}

Cube& CubeMap::Touch(const Key& key) {
  auto [it, inserted] = cubes_.try_emplace(key);
  if (inserted) it->second.state = CubeState::kFree;  // 3.5.3: a new cube starts free
  Refresh(it->second);
  return it->second;
}

void CubeMap::Rays(const float* xyz, size_t n, const Eigen::Vector3d& camera, KeyCounts& crossings,
                   octomap::KeySet* ends) const {
  const octomap::point3d origin(camera.x(), camera.y(), camera.z());
  octomap::KeyRay ray;
  for (size_t i = 0; i < n; ++i) {
    const octomap::point3d end(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    if (options_.max_range > 0.0 && (end - origin).norm() > options_.max_range) continue;
    Key end_key;
    if (!grid_.coordToKeyChecked(end, end_key)) continue;
    if (ends) ends->insert(end_key);
    if (!grid_.computeRayKeys(origin, end, ray)) continue;
    for (const Key& key : ray) ++crossings[key];  // a ray visits a cube once
  }
}

void CubeMap::SetStateFromCount(Cube& cube) const {
  if (cube.state == CubeState::kTarget || cube.state == CubeState::kIgnored) return;
  cube.state = cube.inliers == 0                            ? CubeState::kFree
               : cube.inliers < options_.obstacle_threshold ? CubeState::kOccupied
                                                            : CubeState::kObstacle;
}

void CubeMap::Insert(const float* xyz, size_t n, const Eigen::Vector3d& camera, double time) {
  std::unique_lock lock(mutex_);
  CheckPoints(xyz, n);  // before anything changes: a refused cloud leaves the map as it was
  MovePose(camera, time);
  KeyCounts hits, crossings;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    if (options_.max_range > 0.0 && (p - camera).norm() > options_.max_range) continue;
    ++hits[KeyOf(p)];
  }
  if (options_.mark_free) Rays(xyz, n, camera, crossings, nullptr);
  // Inliers a cube loses for the rays of this cloud that crossed it (0 = thesis counting).
  auto loss = [&](const Key& key) -> uint32_t {
    auto it = crossings.find(key);
    if (it == crossings.end() || options_.free_weight <= 0.0) return 0;
    return static_cast<uint32_t>(std::lround(options_.free_weight * it->second));
  };
  const Eigen::Vector3f cam = camera.cast<float>();
  for (const auto& [key, count] : hits) {
    Cube& cube = Touch(key);
    const uint32_t lost = loss(key);
    cube.inliers = cube.inliers + count > lost ? cube.inliers + count - lost : 0;
    cube.last_camera = cam;
    SetStateFromCount(cube);  // a point: occupied; enough of them: obstacle
  }
  for (const auto& [key, count] : crossings) {
    if (hits.count(key)) continue;
    Cube& cube = Touch(key);  // observed: a new cube is free, a known one refreshed
    cube.inliers -= std::min(cube.inliers, loss(key));
    SetStateFromCount(cube);
  }
  DropStale();
}

void CubeMap::MarkTarget(const float* xyz, size_t n, const Eigen::Vector3d& camera, double time) {
  std::unique_lock lock(mutex_);
  CheckPoints(xyz, n);  // Rays() would skip a NaN target point without a word
  MovePose(camera, time);
  KeyCounts crossed;
  octomap::KeySet ends;
  Rays(xyz, n, camera, crossed, &ends);
  for (const auto& [key, count] : crossed) {
    if (!ends.count(key)) Touch(key).state = CubeState::kIgnored;  // on an optical ray
  }
  for (const Key& key : ends) Touch(key).state = CubeState::kTarget;
}

size_t CubeMap::DropStale() {
  if (options_.vanish_distance <= 0.0 && options_.vanish_time <= 0.0) return 0;
  size_t dropped = 0;
  for (auto it = cubes_.begin(); it != cubes_.end();) {
    const Cube& c = it->second;
    const bool far =
        options_.vanish_distance > 0.0 && odometer_ - c.last_odometer > options_.vanish_distance;
    const bool old = options_.vanish_time > 0.0 && time_ - c.last_time > options_.vanish_time;
    if (far || old) {
      it = cubes_.erase(it);
      ++dropped;
    } else {
      ++it;
    }
  }
  return dropped;
}

std::optional<Cube> CubeMap::FindLocked(const Key& key) const {
  auto it = cubes_.find(key);
  if (it == cubes_.end()) return std::nullopt;
  return it->second;
}

std::optional<Cube> CubeMap::Find(const Eigen::Vector3d& p) const {
  Key key;
  if (!grid_.coordToKeyChecked(p.x(), p.y(), p.z(), key)) return std::nullopt;
  std::shared_lock lock(mutex_);
  return FindLocked(key);
}

CubeState CubeMap::StateAt(const Eigen::Vector3d& p) const {
  const std::optional<Cube> c = Find(p);
  return c ? c->state : CubeState::kUnknown;
}

std::vector<CubeMap::Entry> CubeMap::Along(const Eigen::Vector3d& a,
                                           const Eigen::Vector3d& b) const {
  octomap::KeyRay ray;
  MAVCORE_CHECK(grid_.computeRayKeys(octomap::point3d(a.x(), a.y(), a.z()),
                                     octomap::point3d(b.x(), b.y(), b.z()), ray),
                "segment leaves the cube map's range");
  std::vector<Key> keys(ray.begin(), ray.end());
  keys.push_back(KeyOf(b));  // computeRayKeys stops before the end cube
  Cube unknown;
  unknown.state = CubeState::kUnknown;
  std::vector<Entry> out;
  out.reserve(keys.size());
  std::shared_lock lock(mutex_);
  for (const Key& k : keys) out.emplace_back(k, FindLocked(k).value_or(unknown));
  return out;
}

std::vector<CubeMap::Entry> CubeMap::InBox(const Eigen::Vector3d& lo,
                                           const Eigen::Vector3d& hi) const {
  MAVCORE_CHECK((lo.array() <= hi.array()).all(), "box needs lo <= hi on every axis");
  const Key klo = KeyOf(lo), khi = KeyOf(hi);
  auto inside = [&](const Key& k) {
    const Eigen::Vector3d c = Centre(k);
    return (c.array() >= lo.array()).all() && (c.array() <= hi.array()).all();
  };
  const double cells = double(khi[0] - klo[0] + 1) * (khi[1] - klo[1] + 1) * (khi[2] - klo[2] + 1);
  std::vector<Entry> out;
  std::shared_lock lock(mutex_);
  if (cells < static_cast<double>(cubes_.size())) {
    // A small box: visit its cubes instead of the whole map.
    for (unsigned x = klo[0]; x <= khi[0]; ++x)
      for (unsigned y = klo[1]; y <= khi[1]; ++y)
        for (unsigned z = klo[2]; z <= khi[2]; ++z) {
          const Key k(x, y, z);
          auto it = cubes_.find(k);
          if (it != cubes_.end() && inside(k)) out.emplace_back(k, it->second);
        }
  } else {
    for (const auto& [k, cube] : cubes_) {
      if (inside(k)) out.emplace_back(k, cube);
    }
  }
  return out;
}

std::vector<CubeMap::Entry> CubeMap::Snapshot() const {
  std::shared_lock lock(mutex_);
  return {cubes_.begin(), cubes_.end()};
}

}  // namespace mavcore::mapping
