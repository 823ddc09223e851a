#include "slam/system.h"

#include <chrono>

#include "common/check.h"

namespace mavcore::slam {

SlamSystem::SlamSystem(const Intrinsics& camera, const SlamOptions& options)
    : options_(options), map_(std::make_shared<Map>()) {
  MAVCORE_CHECK(options.tracker.corners.num_levels >= 1 && options.tracker.corners.num_levels <= 6,
                "pyramid levels must be in [1, 6]");
  MAVCORE_CHECK(options.mapper.map_min_level >= 0 &&
                    options.mapper.map_min_level < options.tracker.corners.num_levels,
                "map_min_level must be a pyramid level");
  MAVCORE_CHECK(options.mapper.local_ba_keyframes >= 2, "local BA needs at least 2 keyframes");
  mapper_ = std::make_unique<Mapper>(map_, options_);
  trackers_.push_back(std::make_unique<Tracker>(0, map_, mapper_.get(), camera, options_));
  tracker_mutexes_.emplace_back();
}

SlamSystem::~SlamSystem() {
  // The mapper thread stops before the trackers and the map go away.
  mapper_.reset();
}

TrackingResult SlamSystem::Track(const cv::Mat& gray, const cv::Mat& depth, double timestamp,
                                 int tracker) {
  MAVCORE_CHECK(tracker >= 0 && tracker < NumTrackers(), "no tracker " << tracker);
  mapper_->ThrowIfFailed();
  std::lock_guard<std::mutex> lock(tracker_mutexes_[tracker]);
  return trackers_[tracker]->Track(gray, depth, timestamp);
}

int SlamSystem::AddTracker(const Intrinsics& camera) {
  const int id = NumTrackers();
  trackers_.push_back(std::make_unique<Tracker>(id, map_, mapper_.get(), camera, options_));
  tracker_mutexes_.emplace_back();
  return id;
}

void SlamSystem::SetTrackerPose(int tracker, const Pose& T_world_cam) {
  MAVCORE_CHECK(tracker >= 0 && tracker < NumTrackers(), "no tracker " << tracker);
  std::lock_guard<std::mutex> lock(tracker_mutexes_[tracker]);
  trackers_[tracker]->SetPose(T_world_cam);
}

MergeReport SlamSystem::MergeFrom(const SlamSystem& other, const MergeOptions& options) {
  MAVCORE_CHECK(&other != this, "a map cannot be merged with itself");
  const auto start = std::chrono::steady_clock::now();
  other.mapper_->WaitIdle();
  mapper_->WaitIdle();
  MergeReport report = MergeMapsInto(map_.get(), *other.map_, options_, options);
  if (options.seam_ba_iterations > 0 && !report.seam_keyframes.empty()) {
    const auto ba_start = std::chrono::steady_clock::now();
    mapper_->AdjustKeyFrames(report.seam_keyframes, options.seam_ba_iterations,
                             options.max_seam_fixed_keyframes);
    report.seam_ba_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - ba_start)
            .count();
  }
  report.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return report;
}

const Tracker& SlamSystem::tracker(int id) const {
  MAVCORE_CHECK(id >= 0 && id < NumTrackers(), "no tracker " << id);
  return *trackers_[id];
}

}  // namespace mavcore::slam
