#include "slam/remote.h"

#include <stdexcept>

#include "common/check.h"

namespace mavcore::slam {

void RemoteKeyFrameSink::SetInitializer(Initializer initializer) {
  std::lock_guard<std::mutex> lock(mutex_);
  initializer_ = std::move(initializer);
}

int RemoteKeyFrameSink::InitializeFromDepth(KeyFrameCandidate keyframe) {
  Initializer initializer;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    initializer = initializer_;
  }
  // logic_error, not MAVCORE_CHECK's invalid_argument: the tracker takes that for "too
  // few depth points" and would try again silently.
  if (!initializer)
    throw std::logic_error("remote keyframe sink has no initializer (not connected)");
  const int id = initializer(keyframe);
  // The tracker's "not yet" signal: it tries again next frame (or relocalizes when
  // the server's map is in the replica now).
  if (id < 0) throw std::invalid_argument("the map server did not start a map from this frame");
  return id;
}

void RemoteKeyFrameSink::InitializeFromTwoViews(KeyFrameCandidate, KeyFrameCandidate,
                                                const std::vector<PointSeed>&) {
  throw std::logic_error("the monocular two-view start is not supported by the map server");
}

void RemoteKeyFrameSink::Submit(KeyFrameCandidate keyframe) {
  std::lock_guard<std::mutex> lock(mutex_);
  Queued q{std::move(keyframe), {}};
  q.searches.reserve(searches_.size());
  for (const auto& [point, n] : searches_) q.searches.push_back({point, n[0], n[1]});
  searches_.clear();
  queue_.push_back(std::move(q));
}

void RemoteKeyFrameSink::RecordSearches(const std::vector<int>& searched,
                                        const std::vector<int>& found) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (int point : searched) ++searches_[point][0];
  for (int point : found) ++searches_[point][1];
}

void AddSearchCounts(Map& map, const std::vector<std::array<int, 3>>& searches) {
  auto lock = map.WriteLock();
  for (const auto& [point, searched, found] : searches) {
    auto it = map.points.find(point);
    if (it == map.points.end()) continue;  // culled meanwhile
    it->second.times_searched += searched;
    it->second.times_found += found;
  }
}

int RemoteKeyFrameSink::Pending() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(queue_.size()) + in_flight_;
}

std::vector<RemoteKeyFrameSink::Queued> RemoteKeyFrameSink::Take() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Queued> out(std::make_move_iterator(queue_.begin()),
                          std::make_move_iterator(queue_.end()));
  queue_.clear();
  return out;
}

void RemoteKeyFrameSink::SetInFlight(int n) {
  std::lock_guard<std::mutex> lock(mutex_);
  in_flight_ = n;
}

MapState ExportMapState(const Map& map, const std::function<bool(int)>& with_image) {
  MapState state;
  auto lock = map.ReadLock();
  state.next_keyframe_id = map.next_keyframe_id;
  state.next_point_id = map.next_point_id;
  state.keyframes.reserve(map.keyframes.size());
  for (const auto& [id, kf] : map.keyframes) {
    KeyFrameRecord r;
    r.id = id;
    r.tracker = kf.tracker;
    r.camera = kf.camera;
    r.T_world_cam = kf.T_world_cam;
    r.mean_depth = kf.mean_depth;
    r.timestamp = kf.frame->timestamp;
    if (with_image(id)) {
      r.image = kf.frame->levels[0].image;  // immutable: shared, not copied
      r.depth = kf.frame->depth;
    }
    state.keyframes.push_back(std::move(r));
  }
  state.points.reserve(map.points.size());
  for (const auto& [id, p] : map.points) state.points.push_back(p);
  return state;
}

std::shared_ptr<const Frame> RebuildFrame(const cv::Mat& image, const cv::Mat& depth,
                                          double timestamp, const SlamOptions& options) {
  MAVCORE_CHECK(!image.empty() && image.type() == CV_8UC1, "keyframe image must be 8-bit grey");
  MAVCORE_CHECK(depth.empty() || (depth.type() == CV_32FC1 && depth.size() == image.size()),
                "keyframe depth must be float32 of the image's size");
  return std::make_shared<Frame>(Frame::Create(image, depth, timestamp, options.tracker.corners));
}

std::vector<int> ApplyMapState(Map& map, const MapState& state, const SlamOptions& options) {
  // Validate against the state itself first: nothing is applied from a bad record.
  std::map<int, const KeyFrameRecord*> records;
  for (const KeyFrameRecord& r : state.keyframes) {
    MAVCORE_CHECK(r.id >= 0 && r.id < state.next_keyframe_id,
                  "keyframe id " << r.id << " out of range");
    MAVCORE_CHECK(records.emplace(r.id, &r).second, "keyframe " << r.id << " sent twice");
  }
  for (const MapPoint& p : state.points) {
    MAVCORE_CHECK(p.id >= 0 && p.id < state.next_point_id, "point id " << p.id << " out of range");
    MAVCORE_CHECK(records.count(p.source_keyframe) > 0,
                  "point " << p.id << " without its source keyframe " << p.source_keyframe);
    MAVCORE_CHECK(p.source_level >= 0 && p.source_level < options.tracker.corners.num_levels,
                  "point " << p.id << " has a bad level");
    for (const Observation& o : p.observations) {
      MAVCORE_CHECK(records.count(o.keyframe) > 0,
                    "point " << p.id << " observed in missing keyframe " << o.keyframe);
    }
  }
  // The frames of keyframes new to the replica, built outside the lock.
  std::map<int, std::shared_ptr<const Frame>> known;
  {
    auto lock = map.ReadLock();
    for (const auto& [id, kf] : map.keyframes) known.emplace(id, kf.frame);
  }
  std::vector<int> missing, added;
  std::map<int, std::shared_ptr<const Frame>> frames;
  for (const auto& [id, r] : records) {
    auto it = known.find(id);
    if (it != known.end()) {
      frames.emplace(id, it->second);
    } else if (r->image.empty()) {
      missing.push_back(id);
    } else {
      frames.emplace(id, RebuildFrame(r->image, r->depth, r->timestamp, options));
      added.push_back(id);
    }
  }
  if (!missing.empty()) return missing;
  {
    auto lock = map.WriteLock();
    std::map<int, KeyFrame> keyframes;
    for (const auto& [id, r] : records) {
      KeyFrame kf;
      kf.id = id;
      kf.tracker = r->tracker;
      kf.frame = frames.at(id);
      kf.camera = r->camera;
      kf.T_world_cam = r->T_world_cam;
      kf.mean_depth = r->mean_depth;
      auto old = map.keyframes.find(id);
      if (old != map.keyframes.end()) kf.signature = old->second.signature;
      keyframes.emplace(id, std::move(kf));
    }
    map.keyframes = std::move(keyframes);
    map.points.clear();
    for (const MapPoint& p : state.points) map.points.emplace(p.id, p);
    map.next_keyframe_id = state.next_keyframe_id;
    map.next_point_id = state.next_point_id;
    ++map.version;
  }
  if (options.relocalizer.enabled) {
    const Relocalizer relocalizer(options.relocalizer);
    for (int id : added) {
      std::vector<ObservedPoint> points;
      std::shared_ptr<const Frame> frame;
      Intrinsics camera;
      {
        auto lock = map.ReadLock();
        auto it = map.keyframes.find(id);
        if (it == map.keyframes.end()) continue;
        frame = it->second.frame;
        camera = it->second.camera;
        points = Relocalizer::ObservedPoints(map, id);
      }
      auto signature = relocalizer.Describe(*frame, camera, points);
      auto lock = map.WriteLock();
      auto it = map.keyframes.find(id);
      if (it != map.keyframes.end()) it->second.signature = std::move(signature);
    }
  }
  return {};
}

VehicleTracker::VehicleTracker(const Intrinsics& camera, const SlamOptions& options)
    : options_(options), map_(std::make_shared<Map>()) {
  tracker_ = std::make_unique<Tracker>(0, map_, &sink_, camera, options_);
}

TrackingResult VehicleTracker::Track(const cv::Mat& gray, const cv::Mat& depth, double timestamp) {
  std::lock_guard<std::mutex> lock(track_mutex_);
  return tracker_->Track(gray, depth, timestamp);
}

}  // namespace mavcore::slam
