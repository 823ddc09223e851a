#include "mapping/occupancy.h"

#include <octomap/AbstractOcTree.h>

#include <cmath>
#include <iostream>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/check.h"

namespace mavcore::mapping {

namespace {

// OctoMap reports progress ("Writing N nodes...") and errors on std::cerr. While a file
// is written or read this keeps that text instead, so that a library user sees no chatter
// and a failure carries OctoMap's own reason in its exception.
class CaptureCerr {
 public:
  CaptureCerr() : saved_(std::cerr.rdbuf(text_.rdbuf())) {}
  ~CaptureCerr() { std::cerr.rdbuf(saved_); }
  std::string text() const { return text_.str(); }

 private:
  std::ostringstream text_;
  std::streambuf* saved_;
};

std::string Reason(const CaptureCerr& capture) {
  std::string t = capture.text();
  // OctoMap may echo bytes of a corrupt file: keep the message printable ASCII (a
  // Python exception message must be valid text).
  for (char& c : t) {
    if (c != '\n' && (c < 0x20 || c > 0x7e)) c = '?';
  }
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  return t.empty() ? "" : " (OctoMap: " + t + ")";
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void ApplyOptions(octomap::OcTree& tree, const OccupancyOptions& o) {
  tree.setProbHit(o.prob_hit);
  tree.setProbMiss(o.prob_miss);
  tree.setClampingThresMin(o.clamp_min);
  tree.setClampingThresMax(o.clamp_max);
  tree.setOccupancyThres(o.occupied_threshold);
}

void CheckOptions(const OccupancyOptions& o) {
  MAVCORE_CHECK(o.resolution > 0.0, "resolution must be positive, got " << o.resolution);
  MAVCORE_CHECK(o.prob_hit > 0.5 && o.prob_hit < 1.0,
                "prob_hit must be in (0.5, 1), got " << o.prob_hit);
  MAVCORE_CHECK(o.prob_miss > 0.0 && o.prob_miss < 0.5,
                "prob_miss must be in (0, 0.5), got " << o.prob_miss);
  MAVCORE_CHECK(o.clamp_min > 0.0 && o.clamp_min < o.clamp_max && o.clamp_max < 1.0,
                "need 0 < clamp_min < clamp_max < 1, got " << o.clamp_min << ", " << o.clamp_max);
  MAVCORE_CHECK(o.occupied_threshold > 0.0 && o.occupied_threshold < 1.0,
                "occupied_threshold must be in (0, 1), got " << o.occupied_threshold);
}

}  // namespace

OccupancyMap::OccupancyMap(const OccupancyOptions& options) : options_(options) {
  CheckOptions(options_);
  tree_ = std::make_unique<octomap::OcTree>(options_.resolution);
  ApplyOptions(*tree_, options_);
}

OccupancyMap::OccupancyMap(std::unique_ptr<octomap::OcTree> tree, const OccupancyOptions& options)
    : options_(options), tree_(std::move(tree)) {}

void OccupancyMap::Insert(const float* xyz, size_t n, const Eigen::Vector3d& origin) {
  // OctoMap itself only prints a warning and skips a ray with a NaN or inf end, and casts
  // garbage rays from a non-finite origin: refuse both instead of mapping part of a cloud.
  MAVCORE_CHECK(origin.allFinite(), "sensor origin (" << origin.transpose() << ") is not finite");
  octomap::Pointcloud scan;
  scan.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const float x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
    MAVCORE_CHECK(std::isfinite(x) && std::isfinite(y) && std::isfinite(z),
                  "point " << i << " (" << x << " " << y << " " << z << ") is not finite");
    scan.push_back(x, y, z);
  }
  std::unique_lock lock(mutex_);
  tree_->insertPointCloud(scan, octomap::point3d(origin.x(), origin.y(), origin.z()),
                          options_.max_range > 0.0 ? options_.max_range : -1.0,
                          /*lazy_eval=*/false, options_.discretize);
}

size_t OccupancyMap::num_leaves() const {
  std::shared_lock lock(mutex_);
  return tree_->getNumLeafNodes();
}

size_t OccupancyMap::memory_bytes() const {
  std::shared_lock lock(mutex_);
  return tree_->memoryUsage();
}

Occupancy OccupancyMap::Classify(const octomap::OcTreeKey& key) const {
  const octomap::OcTreeNode* node = tree_->search(key);
  if (node == nullptr) return Occupancy::kUnknown;
  return tree_->isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
}

Occupancy OccupancyMap::At(const Eigen::Vector3d& p) const {
  octomap::OcTreeKey key;
  if (!tree_->coordToKeyChecked(p.x(), p.y(), p.z(), key)) return Occupancy::kUnknown;
  std::shared_lock lock(mutex_);
  return Classify(key);
}

std::vector<Occupancy> OccupancyMap::Along(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           std::vector<Eigen::Vector3d>* centres) const {
  octomap::KeyRay ray;
  const octomap::point3d pa(a.x(), a.y(), a.z()), pb(b.x(), b.y(), b.z());
  MAVCORE_CHECK(tree_->computeRayKeys(pa, pb, ray), "segment leaves the octree's key range");
  std::vector<octomap::OcTreeKey> keys(ray.begin(), ray.end());
  keys.push_back(tree_->coordToKey(pb));  // computeRayKeys stops before the end cell
  std::vector<Occupancy> states;
  states.reserve(keys.size());
  if (centres) centres->clear();
  std::shared_lock lock(mutex_);
  for (const auto& key : keys) {
    states.push_back(Classify(key));
    if (centres) {
      const octomap::point3d c = tree_->keyToCoord(key);
      centres->emplace_back(c.x(), c.y(), c.z());
    }
  }
  return states;
}

std::vector<Eigen::Vector3d> OccupancyMap::Cells(Occupancy state) const {
  std::vector<Eigen::Vector3d> out;
  const double res = tree_->getResolution();
  std::shared_lock lock(mutex_);
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    const bool occupied = tree_->isNodeOccupied(*it);
    if ((state == Occupancy::kOccupied) != occupied || state == Occupancy::kUnknown) continue;
    const double size = it.getSize();
    const octomap::point3d c = it.getCoordinate();
    // A pruned leaf covers (size / res)^3 cells of the finest level.
    const int n = static_cast<int>(std::lround(size / res));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          out.emplace_back(c.x() - size / 2 + (i + 0.5) * res, c.y() - size / 2 + (j + 0.5) * res,
                           c.z() - size / 2 + (k + 0.5) * res);
  }
  return out;
}

void OccupancyMap::Save(const std::string& path) const {
  MAVCORE_CHECK(EndsWith(path, ".bt") || EndsWith(path, ".ot"),
                "occupancy file must end in .bt or .ot: " << path);
  std::ostringstream bytes;
  {
    std::shared_lock lock(mutex_);
    CaptureCerr capture;
    const bool ok = EndsWith(path, ".bt") ? tree_->writeBinaryConst(bytes) : tree_->write(bytes);
    if (!ok) throw std::runtime_error("cannot write occupancy map " + path + Reason(capture));
  }
  WriteFileAtomically(path, bytes.str());  // old file or complete new one, never torn
}

std::unique_ptr<OccupancyMap> OccupancyMap::Load(const std::string& path) {
  MAVCORE_CHECK(EndsWith(path, ".bt") || EndsWith(path, ".ot"),
                "occupancy file must end in .bt or .ot: " << path);
  CaptureCerr capture;
  std::unique_ptr<octomap::OcTree> tree;
  if (EndsWith(path, ".bt")) {
    tree = std::make_unique<octomap::OcTree>(0.1);
    if (!tree->readBinary(path)) {
      throw std::runtime_error("cannot read OctoMap binary file " + path + Reason(capture));
    }
  } else {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(path));
    if (!any) throw std::runtime_error("cannot read OctoMap file " + path + Reason(capture));
    auto* as_octree = dynamic_cast<octomap::OcTree*>(any.get());
    if (!as_octree) {
      throw std::runtime_error(path + " holds a " + any->getTreeType() + ", not an OcTree");
    }
    any.release();
    tree.reset(as_octree);
  }
  OccupancyOptions options;
  options.resolution = tree->getResolution();
  options.prob_hit = tree->getProbHit();
  options.prob_miss = tree->getProbMiss();
  options.clamp_min = tree->getClampingThresMin();
  options.clamp_max = tree->getClampingThresMax();
  options.occupied_threshold = tree->getOccupancyThres();
  return std::unique_ptr<OccupancyMap>(new OccupancyMap(std::move(tree), options));
}

}  // namespace mavcore::mapping
