// The mapping task (thesis 3.1.1), in its own thread: inserts keyframes sent by
// any number of trackers, creates map points from depth ("depth initialization",
// 3.1.2) or by epipolar search and triangulation, runs local and periodic global
// bundle adjustment and culls bad points and redundant keyframes.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "slam/map.h"
#include "slam/options.h"
#include "slam/relocalizer.h"

namespace mavcore::slam {

// A keyframe proposed by a tracker, with the map points it matched.
struct KeyFrameCandidate {
  int tracker = 0;
  std::shared_ptr<const Frame> frame;
  Intrinsics camera;
  Pose T_world_cam = Pose::Identity();
  std::vector<std::pair<int, Observation>> matches;  // point id, its measurement
  bool use_depth_for_points = false;                 // seed new points from this frame's depth
  // The keyframe the tracker located this frame against, and that keyframe's pose at
  // the time: the mapper moves the candidate with it when BA moved the map in between.
  int reference_keyframe = -1;
  Pose reference_T_world_kf = Pose::Identity();
};

// A triangulated point handed over by the monocular initializer.
struct PointSeed {
  Eigen::Vector3d position;
  Observation first;   // in the first keyframe (the patch source)
  Observation second;  // in the second keyframe
};

struct MapperStats {
  int keyframes_processed = 0;
  int local_ba_runs = 0;
  int global_ba_runs = 0;
  int points_created_from_depth = 0;
  int points_triangulated = 0;
  int points_culled = 0;
  int keyframes_culled = 0;
  int ba_stopped_early = 0;   // BAs cut short to insert a waiting keyframe
  int scale_corrections = 0;  // depth-every-frame: Algorithm 1 rescalings of the local map
  double last_scale = 0.0;    // the last keyframe's Algorithm 1 ratio (visual / depth)
  double last_local_ba_ms = 0.0;
  double last_global_ba_ms = 0.0;
};

// The mapper failed: an exception escaped the processing of a keyframe. The
// message names the keyframe and the original error. Python: mavcore.slam.MapperError.
class MapperError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where a tracker sends its keyframes: the local Mapper, or (distributed mapping) a
// link to a map server that owns the mapper. Implementations are thread-safe.
class KeyFrameSink {
 public:
  virtual ~KeyFrameSink() = default;
  // Synchronous map start from one RGB-D frame; returns the keyframe id, throws
  // std::invalid_argument when the frame gives too few depth points.
  virtual int InitializeFromDepth(KeyFrameCandidate keyframe) = 0;
  // Synchronous monocular map start from two keyframes and triangulated points.
  virtual void InitializeFromTwoViews(KeyFrameCandidate first, KeyFrameCandidate second,
                                      const std::vector<PointSeed>& seeds) = 0;
  // Queues a keyframe candidate.
  virtual void Submit(KeyFrameCandidate keyframe) = 0;
  // Keyframes waiting or being processed (the tracker proposes at most one more).
  virtual int Pending() const = 0;
  // The points a tracker searched for in a frame and those it found (inliers of an
  // accepted pose). The tracker counts them in the map it tracks against (point
  // culling uses the counts); a remote sink forwards them to the server's map.
  virtual void RecordSearches(const std::vector<int>& searched, const std::vector<int>& found) {
    (void)searched;
    (void)found;
  }
};

class Mapper : public KeyFrameSink {
 public:
  Mapper(std::shared_ptr<Map> map, const SlamOptions& options);
  ~Mapper();
  Mapper(const Mapper&) = delete;
  Mapper& operator=(const Mapper&) = delete;

  // Synchronous map start from one RGB-D frame (no initialization motion needed).
  // Returns the keyframe id; throws when the frame yields too few depth points.
  int InitializeFromDepth(KeyFrameCandidate keyframe) override;
  // Synchronous monocular map start from two keyframes and triangulated points.
  void InitializeFromTwoViews(KeyFrameCandidate first, KeyFrameCandidate second,
                              const std::vector<PointSeed>& seeds) override;

  // Queues a keyframe (processed in the mapper thread, or right away when
  // options.mapper.synchronous). Thread-safe: any tracker may call it.
  // Synchronous mode throws MapperError when processing fails; a failed mapper
  // drops what it is given.
  void Submit(KeyFrameCandidate keyframe) override;
  // Blocks until every submitted keyframe has been processed; throws MapperError
  // when the mapper has failed.
  void WaitIdle();
  // Failure is final: an exception in Process (the mapper thread, or the caller's
  // in synchronous mode) is kept, the queue dropped, and every later ThrowIfFailed
  // / WaitIdle throws MapperError naming it. The map stays readable (each update
  // is under the map lock) but may hold a half-processed keyframe.
  void ThrowIfFailed() const;
  bool Failed() const;
  // Keyframes waiting or being processed.
  int Pending() const override;
  MapperStats Stats() const;
  // A bundle adjustment with `keyframes` free and the other keyframes observing their
  // points fixed (the seam of a map merge), between the mapper's keyframes. With
  // `max_fixed_keyframes` > 0 only that many fixed keyframes take part: those that
  // observe the most of the free keyframes' points (the strongest covisibility);
  // the observations of the others are left out.
  void AdjustKeyFrames(const std::vector<int>& keyframes, int iterations,
                       int max_fixed_keyframes = 0);
  // Keyframes since the last global BA (saved with the map for identical continuation).
  int KeyFramesSinceGlobalBa() const { return keyframes_since_global_ba_; }
  void RestoreKeyFramesSinceGlobalBa(int n) { keyframes_since_global_ba_ = n; }

 private:
  void Run();
  void Process(KeyFrameCandidate keyframe);
  // Process, turning any exception into the mapper's failure (returns false then).
  bool ProcessOrFail(KeyFrameCandidate keyframe);
  int InsertKeyFrame(const KeyFrameCandidate& keyframe);
  void AddPoints(int keyframe_id, bool use_depth);
  void CorrectScale(int keyframe_id, const KeyFrameCandidate& keyframe);
  // The relocalizer's signature of a keyframe whose points exist (computed outside
  // the map lock, stored under the exclusive lock).
  void DescribeKeyFrame(int keyframe_id);
  void BundleAdjust(const std::vector<int>& keyframes, int iterations, bool global,
                    int max_fixed_keyframes = 0);
  void CullKeyFrames(const std::vector<int>& candidates);
  std::vector<int> NewestKeyFrames(int count) const;
  // Another keyframe is queued (never in synchronous mode).
  bool KeyFrameWaiting() const;

  std::shared_ptr<Map> map_;
  SlamOptions options_;
  Relocalizer relocalizer_;

  mutable std::mutex queue_mutex_;
  std::condition_variable queue_cv_;
  std::condition_variable idle_cv_;
  std::deque<KeyFrameCandidate> queue_;
  int busy_ = 0;
  bool stop_ = false;
  std::string failure_;        // empty while the mapper works
  int keyframes_started_ = 0;  // queued keyframes taken up (debug_fail_at_keyframe)
  std::mutex process_mutex_;   // one keyframe at a time, whichever thread runs it

  mutable std::mutex stats_mutex_;
  MapperStats stats_;
  int keyframes_since_global_ba_ = 0;
  std::thread thread_;
};

}  // namespace mavcore::slam
