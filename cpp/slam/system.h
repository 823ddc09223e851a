// The SLAM system: one shared map, one mapper thread and any number of trackers
// (tracker 0 is created with the system; more cameras or vehicles join with
// AddTracker). Also the map persistence entry points.
#pragma once

#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "slam/map.h"
#include "slam/mapper.h"
#include "slam/merge.h"
#include "slam/options.h"
#include "slam/tracker.h"

namespace mavcore::slam {

class SlamSystem {
 public:
  SlamSystem(const Intrinsics& camera, const SlamOptions& options);
  ~SlamSystem();

  // Tracks one frame with tracker `tracker`. Thread-safe: different trackers run in
  // parallel, calls on the same tracker one after the other, Save in between (only
  // AddTracker must not run concurrently with anything).
  // Track, WaitForMapper and Save throw MapperError once the mapper has failed
  // (an exception in the mapper thread): the system is then failed for good.
  TrackingResult Track(const cv::Mat& gray, const cv::Mat& depth, double timestamp,
                       int tracker = 0);
  // Adds a tracker for another camera; it tracks once given a pose (SetTrackerPose).
  int AddTracker(const Intrinsics& camera);
  void SetTrackerPose(int tracker, const Pose& T_world_cam);
  int NumTrackers() const { return static_cast<int>(trackers_.size()); }

  // Map server (slam/remote.h): keyframes of remote trackers go straight to the
  // mapper (the server tracks nothing itself).
  int InitializeFromDepth(KeyFrameCandidate keyframe) {
    mapper_->ThrowIfFailed();
    return mapper_->InitializeFromDepth(std::move(keyframe));
  }
  void Submit(KeyFrameCandidate keyframe) {
    mapper_->ThrowIfFailed();
    mapper_->Submit(std::move(keyframe));
  }

  // Blocks until the mapper has processed every queued keyframe.
  void WaitForMapper() { mapper_->WaitIdle(); }
  std::shared_ptr<Map> map() const { return map_; }
  MapperStats mapper_stats() const { return mapper_->Stats(); }
  const SlamOptions& options() const { return options_; }
  const Tracker& tracker(int id) const;

  // Merges `other`'s map into this one (this map's frame and ids kept; see merge.h),
  // then one bundle adjustment over the seam. Both mappers are drained first; the
  // other system is only read. Throws std::runtime_error without a verified overlap
  // (this map is then unchanged).
  MergeReport MergeFrom(const SlamSystem& other, const MergeOptions& options);

  // Writes the map, the trackers' states and `metadata` (free text, e.g. the
  // Python configuration) to `path`: versioned, checksummed binary written to a
  // temporary file and renamed into place. Waits for the mapper first.
  void Save(const std::string& path, const std::string& metadata = "");
  // Reads a file written by Save; throws std::runtime_error naming the file for a
  // missing, truncated, corrupt or wrong-version file.
  static std::unique_ptr<SlamSystem> Load(const std::string& path, const SlamOptions& options);
  // The metadata text of a saved map (to rebuild the options before Load).
  static std::string ReadMetadata(const std::string& path);

 private:
  SlamOptions options_;
  std::shared_ptr<Map> map_;
  std::unique_ptr<Mapper> mapper_;
  std::vector<std::unique_ptr<Tracker>> trackers_;
  std::deque<std::mutex> tracker_mutexes_;  // one per tracker: Track, SetTrackerPose, Save
};

}  // namespace mavcore::slam
