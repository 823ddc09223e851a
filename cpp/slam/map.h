// The shared map: keyframes and point features with their image patches.
//
// Locking (thesis 3.1.3): one std::shared_mutex guards the whole map. Trackers take
// shared locks only to snapshot what they need (poses, point positions); the mapper
// computes outside the lock and takes the exclusive lock only to write results back.
// Keyframe images are immutable and shared through shared_ptr<const Frame>, so a
// tracker can keep sampling patches of a keyframe after releasing the lock, even if
// the mapper culls that keyframe meanwhile. Keyframes and points carry the id of the
// tracker that created them, so several trackers can feed one map.
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <vector>

#include "slam/frame.h"
#include "slam/geometry.h"
#include "slam/relocalizer.h"

namespace mavcore::slam {

struct Observation {
  int keyframe = -1;
  int level = 0;       // pyramid level the feature was measured on
  Eigen::Vector2d uv;  // level-0 pixels
  double depth = 0.0;  // measured depth (m) at uv, 0 = none
};

struct KeyFrame {
  int id = -1;
  int tracker = 0;
  std::shared_ptr<const Frame> frame;
  Intrinsics camera;
  Pose T_world_cam = Pose::Identity();
  double mean_depth = 1.0;  // of its points, for keyframe selection and epipolar search
  // The relocalizer's description (small image, descriptors of its points), set by
  // the mapper once the keyframe's points exist; null until then.
  std::shared_ptr<const KeyFrameSignature> signature;
};

struct MapPoint {
  int id = -1;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world frame
  // The patch source: a keyframe, its level and the feature position there.
  int source_keyframe = -1;
  int source_level = 0;
  Eigen::Vector2d source_uv = Eigen::Vector2d::Zero();  // level-0 pixels
  bool from_depth = false;  // initialized from a depth reading (else triangulated)
  std::vector<Observation> observations;
  // Tracking statistics for culling (written under the exclusive lock).
  int times_searched = 0;
  int times_found = 0;
};

// A pose tracked against keyframe `reference` when that keyframe was at
// `reference_then`, moved rigidly with the keyframe to where the map has it now
// (`reference_now`, e.g. after a bundle adjustment wrote back). Without this, a pose
// estimated against the map before a BA write-back is used against the map after it.
inline Pose MoveWithReference(const Pose& T_world_x, const Pose& reference_then,
                              const Pose& reference_now) {
  if (reference_then.matrix() == reference_now.matrix()) return T_world_x;  // exact when unmoved
  Pose T = reference_now * (reference_then.inverse() * T_world_x);
  Normalize(T);
  return T;
}

class Map {
 public:
  std::shared_lock<std::shared_mutex> ReadLock() const {
    return std::shared_lock<std::shared_mutex>(mutex_);
  }
  std::unique_lock<std::shared_mutex> WriteLock() {
    return std::unique_lock<std::shared_mutex>(mutex_);
  }

  // Members below are accessed with the matching lock held.
  std::map<int, KeyFrame> keyframes;
  std::map<int, MapPoint> points;
  int next_keyframe_id = 0;
  int next_point_id = 0;
  // Incremented by every write that changes geometry (BA, new points, culling).
  long long version = 0;

  // Removes a keyframe, re-sourcing the patches of points that used it and
  // dropping points left without observations. Exclusive lock held by caller.
  void RemoveKeyFrame(int id);
  // Removes point `id` if present. Exclusive lock held by caller.
  void RemovePoint(int id) { points.erase(id); }

 private:
  mutable std::shared_mutex mutex_;
};

}  // namespace mavcore::slam
