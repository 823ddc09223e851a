// Distributed mapping (thesis Fig 3.1: tracking on each vehicle, mapping and the
// global map on a ground station). The vehicle tracks against a local replica of
// the server's map, so tracking never waits on the network; its keyframe proposals
// go to a RemoteKeyFrameSink, from which the Python link (mavcore.net) sends them.
// The server inserts them into its Mapper and sends the map back as MapState
// records, which ApplyMapState writes into the replica. The wire format is Python's
// (mavcore/net/wire.py); here are only the C++ records it is made from.
#pragma once

#include <array>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "slam/map.h"
#include "slam/mapper.h"
#include "slam/options.h"
#include "slam/relocalizer.h"
#include "slam/tracker.h"

namespace mavcore::slam {

// Vehicle side: keyframe candidates wait here until the link takes them; Submit
// never blocks on the network.
class RemoteKeyFrameSink : public KeyFrameSink {
 public:
  // The map start must be done by the server (it owns the ids): the initializer
  // sends the candidate, waits for the reply, applies the server's map to the
  // replica and returns the keyframe id, or -1 when the server refused (too few
  // depth points, or a map exists already: the tracker then relocalizes in it).
  using Initializer = std::function<int(const KeyFrameCandidate&)>;
  void SetInitializer(Initializer initializer);

  int InitializeFromDepth(KeyFrameCandidate keyframe) override;
  // The monocular two-view start is not supported over the network (throws).
  void InitializeFromTwoViews(KeyFrameCandidate first, KeyFrameCandidate second,
                              const std::vector<PointSeed>& seeds) override;
  void Submit(KeyFrameCandidate keyframe) override;
  // Queued plus sent but not yet in the replica (the tracker proposes at most one
  // more while more than one waits, as with the local mapper).
  int Pending() const override;

  // Accumulated until the next Submit, then sent with that candidate.
  void RecordSearches(const std::vector<int>& searched, const std::vector<int>& found) override;

  // A queued candidate with the search counts (point id, searched, found) recorded
  // since the previous one: the server adds them to its map before inserting the
  // candidate, as the local mapper sees them at that keyframe.
  struct Queued {
    KeyFrameCandidate keyframe;
    std::vector<std::array<int, 3>> searches;
  };
  // The queued candidates, oldest first (the queue is emptied).
  std::vector<Queued> Take();
  // Candidates sent whose keyframe is not yet in the replica (set by the link).
  void SetInFlight(int n);

 private:
  mutable std::mutex mutex_;
  std::deque<Queued> queue_;
  std::map<int, std::array<int, 2>> searches_;  // point id: searched, found
  int in_flight_ = 0;
  Initializer initializer_;
};

// One keyframe as transferred: the image and depth only when the receiver lacks them.
struct KeyFrameRecord {
  int id = -1;
  int tracker = 0;
  Intrinsics camera;
  Pose T_world_cam = Pose::Identity();
  double mean_depth = 1.0;
  double timestamp = 0.0;
  cv::Mat image;  // level 0, CV_8UC1; empty when not sent
  cv::Mat depth;  // CV_32FC1 or empty
};

// The map's contents (keyframes and points, with everything the trackers and the
// relocalizer use), as the server sends it.
struct MapState {
  int next_keyframe_id = 0;
  int next_point_id = 0;
  std::vector<KeyFrameRecord> keyframes;
  std::vector<MapPoint> points;
};

// The map's state under its read lock; keyframe images only where with_image(id).
MapState ExportMapState(const Map& map, const std::function<bool(int)>& with_image);

// Replaces the replica's keyframes and points by `state` under the write lock.
// Keyframes the replica has keep their frames (pyramid and corners); new ones are
// built from the record's image (the pyramid and corners are deterministic, as in
// Load). Returns the ids of new keyframes sent without an image: then nothing is
// applied (the caller asks for a full snapshot). Signatures of new keyframes are
// computed outside the lock when the relocalizer is enabled.
std::vector<int> ApplyMapState(Map& map, const MapState& state, const SlamOptions& options);

// The candidate's frame rebuilt on the server from its level-0 image and depth.
std::shared_ptr<const Frame> RebuildFrame(const cv::Mat& image, const cv::Mat& depth,
                                          double timestamp, const SlamOptions& options);

// Adds search counts (point id, searched, found) to the map's points (write lock).
void AddSearchCounts(Map& map, const std::vector<std::array<int, 3>>& searches);

// A vehicle: one tracker against a replica map, feeding a RemoteKeyFrameSink.
class VehicleTracker {
 public:
  VehicleTracker(const Intrinsics& camera, const SlamOptions& options);
  TrackingResult Track(const cv::Mat& gray, const cv::Mat& depth, double timestamp);
  RemoteKeyFrameSink& sink() { return sink_; }
  std::shared_ptr<Map> map() const { return map_; }
  const SlamOptions& options() const { return options_; }
  std::vector<int> Apply(const MapState& state) { return ApplyMapState(*map_, state, options_); }

 private:
  SlamOptions options_;
  std::shared_ptr<Map> map_;
  RemoteKeyFrameSink sink_;
  std::unique_ptr<Tracker> tracker_;
  std::mutex track_mutex_;
};

}  // namespace mavcore::slam
