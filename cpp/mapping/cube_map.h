// The thesis' occupancy cube map (3.5.3): the space is cut into equal cubes (10 cm for a
// 50x50x20 cm vehicle); each cube keeps the number of inlier points that fell into it,
// the last camera position that added one, and a state the supervisor and the planner
// read. Storage is sparse (a hash map of the cubes seen so far) and cubes vanish when
// they have not been refreshed within a travelled distance or a time, because the pose
// drift makes old observations unreliable.
//
// States and transitions (our reading of 3.5.3, which calls a new cube free and never
// says when a cube is unknown):
//   unknown   no cube stored: never observed, or vanished;
//   free      crossed by a ray of an inserted cloud (observed empty), or just created;
//   occupied  at least one point fell in it;
//   obstacle  its inlier count reached the threshold (outliers stay below it);
//   target    marked by the caller (a detected target);
//   ignored   on an optical ray from a target view point to the target.
// free -> occupied -> obstacle on points; target and ignored are set only by MarkTarget
// and stay until the cube vanishes (points still count into them).
// The thesis only counts (its cubes collect sparse triangulated points). With dense depth
// clouds counting alone does not keep outliers out over a long run: a cube of free space
// that stays in view collects stray points without end (1% outliers over 90 frames made
// ~100 obstacle cubes in free space at threshold 10). So the rays are used as evidence
// too: per cloud a cube gains the points that fell in it and loses
// round(free_weight x the rays that crossed it). A free cube in view is crossed by about
// a thousand rays for each stray point it collects; a surface cube is crossed only by
// rays grazing it, fewer than ten for each point it collects, so free_weight = 0.1 keeps
// a wide margin both ways. The state follows the count (free at 0, occupied below the
// threshold, obstacle from it on). free_weight = 0 is the thesis' pure counting.
#pragma once

#include <octomap/OcTree.h>
#include <octomap/OcTreeKey.h>

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <shared_mutex>
#include <unordered_map>
#include <utility>
#include <vector>

namespace mavcore::mapping {

enum class CubeState : uint8_t {
  kUnknown = 0,
  kFree = 1,
  kOccupied = 2,
  kObstacle = 3,
  kTarget = 4,
  kIgnored = 5,
};

struct Cube {
  uint32_t inliers = 0;                                   // points that fell in the cube
  Eigen::Vector3f last_camera = Eigen::Vector3f::Zero();  // camera that added the last one
  double last_time = 0.0;                                 // time of the last refresh (s)
  double last_odometer = 0.0;  // travelled distance at the last refresh (m)
  CubeState state = CubeState::kFree;
};

struct CubeMapOptions {
  double cube_size = 0.1;            // metres (thesis: 10 cm)
  uint32_t obstacle_threshold = 10;  // inliers for the obstacle state
  bool mark_free = true;             // cubes crossed by rays become free (observed empty)
  double free_weight = 0.1;          // inliers lost per ray crossing a cube (0: thesis counting)
  double max_range = -1.0;           // rays longer than this are ignored (m); <= 0: no limit
  double vanish_distance = 0.0;      // D: drop cubes not refreshed in this travel (m); 0: off
  double vanish_time = 0.0;          // tau: drop cubes not refreshed in this time (s); 0: off
};

// Thread-safe: one thread may insert while others query (a planner); every query
// returns copies, taken under a shared lock.
class CubeMap {
 public:
  using Key = octomap::OcTreeKey;
  using Entry = std::pair<Key, Cube>;

  explicit CubeMap(const CubeMapOptions& options = {});

  // Moves the vehicle: the odometer grows by the distance from the previous camera
  // position. Called by Insert and MarkTarget; call it alone to let cubes vanish while
  // no cloud comes in. Times must not decrease.
  void UpdatePose(const Eigen::Vector3d& camera, double time);

  // Adds n points (xyz interleaved, world frame) seen from `camera` at `time`, marks the
  // cubes their rays cross as free, then applies the vanishing criterion.
  void Insert(const float* xyz, size_t n, const Eigen::Vector3d& camera, double time);

  // Marks the cubes of the target points as target, and every cube on the optical ray
  // from `camera` (a valid target view point) to each of them as ignored.
  void MarkTarget(const float* xyz, size_t n, const Eigen::Vector3d& camera, double time);

  // Drops the cubes that failed the spatial or temporal criterion; returns how many.
  size_t Vanish();

  CubeState StateAt(const Eigen::Vector3d& point) const;
  std::optional<Cube> Find(const Eigen::Vector3d& point) const;
  // The cubes from the cube of a to the cube of b, both included, in ray order; cubes
  // not stored come with state unknown.
  std::vector<Entry> Along(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  // The stored cubes whose centre lies in the axis-aligned box [lo, hi].
  std::vector<Entry> InBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const;
  // Every stored cube.
  std::vector<Entry> Snapshot() const;

  Eigen::Vector3d Centre(const Key& key) const;
  Key KeyOf(const Eigen::Vector3d& point) const;
  // Restores a cube (used when a saved map is read back).
  void Set(const Key& key, const Cube& cube);
  void Clear();

  size_t size() const;
  double odometer() const;
  double time() const;
  const CubeMapOptions& options() const { return options_; }
  // Restores the vehicle's odometer and clock (used when a saved map is read back).
  void SetClock(double odometer, double time);

 private:
  using KeyCounts = std::unordered_map<Key, uint32_t, Key::KeyHash>;
  // The unlocked parts of the public calls (the caller holds the lock).
  void MovePose(const Eigen::Vector3d& camera, double time);
  // Throws std::invalid_argument naming the first non-finite point.
  void CheckPoints(const float* xyz, size_t n) const;
  size_t DropStale();
  Cube& Touch(const Key& key);
  void Refresh(Cube& cube) const;
  // Counts, per cube, the rays from `camera` to the points that cross it (end cube not
  // included); `ends` (optional) receives the end cubes.
  void Rays(const float* xyz, size_t n, const Eigen::Vector3d& camera, KeyCounts& crossings,
            octomap::KeySet* ends) const;
  void SetStateFromCount(Cube& cube) const;
  std::optional<Cube> FindLocked(const Key& key) const;

  const CubeMapOptions options_;
  // An empty octree used only for its key arithmetic and ray traversal (no nodes).
  const octomap::OcTree grid_;
  mutable std::shared_mutex mutex_;
  std::unordered_map<Key, Cube, Key::KeyHash> cubes_;
  Eigen::Vector3d last_camera_ = Eigen::Vector3d::Zero();
  bool has_pose_ = false;
  double odometer_ = 0.0;
  double time_ = 0.0;
};

}  // namespace mavcore::mapping
