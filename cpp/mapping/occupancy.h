// Probabilistic occupancy octree (OctoMap) fed with sampled clouds (thesis 3.5.3).
//
// Each cloud is inserted with its sensor origin: the end cell of every ray gains
// occupancy evidence and the cells the ray crosses lose it (free space by ray casting).
// Cells no ray reached are unknown. Files are OctoMap's own .bt (binary, maximum
// likelihood) and .ot (full probabilities), so octovis and the OctoMap tools open them.
#pragma once

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <shared_mutex>
#include <string>
#include <vector>

namespace mavcore::mapping {

enum class Occupancy : uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };

struct OccupancyOptions {
  double resolution = 0.1;    // leaf size in metres (thesis: 10 cm cubes)
  double max_range = -1.0;    // rays are cut at this range (metres); <= 0: no limit
  double prob_hit = 0.7;      // OctoMap sensor model, end cell of a ray
  double prob_miss = 0.4;     // cells crossed by a ray
  double clamp_min = 0.1192;  // probability clamping (OctoMap defaults)
  double clamp_max = 0.971;
  double occupied_threshold = 0.5;  // a cell above this probability is occupied
  bool discretize = false;          // one ray per end cell (OctoMap computeDiscreteUpdate)
};

// Thread-safe: one thread may insert while others query (a planner).
class OccupancyMap {
 public:
  explicit OccupancyMap(const OccupancyOptions& options = {});

  // Inserts n points (xyz interleaved, world frame) seen from `origin`.
  void Insert(const float* xyz, size_t n, const Eigen::Vector3d& origin);

  Occupancy At(const Eigen::Vector3d& point) const;
  // Cells from the cell of `a` to the cell of `b` (both included) in ray order, with
  // their state; `centres` (optional) receives the cell centres.
  std::vector<Occupancy> Along(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               std::vector<Eigen::Vector3d>* centres = nullptr) const;
  // Centres of the occupied (or free) cells at the map resolution; pruned leaves are
  // expanded so that two maps of the same resolution compare cell by cell.
  std::vector<Eigen::Vector3d> Cells(Occupancy state) const;

  double resolution() const { return options_.resolution; }
  size_t num_leaves() const;
  size_t memory_bytes() const;
  const OccupancyOptions& options() const { return options_; }

  // Writes .bt (binary) or .ot (full) by the file extension; throws std::runtime_error
  // when the file cannot be written.
  void Save(const std::string& path) const;
  // Reads a .bt or .ot file written by Save or by any OctoMap tool.
  static std::unique_ptr<OccupancyMap> Load(const std::string& path);

 private:
  OccupancyMap(std::unique_ptr<octomap::OcTree> tree, const OccupancyOptions& options);
  Occupancy Classify(const octomap::OcTreeKey& key) const;

  OccupancyOptions options_;
  std::unique_ptr<octomap::OcTree> tree_;
  mutable std::shared_mutex mutex_;
};

}  // namespace mavcore::mapping
