// The tracking task (thesis 3.1.1): constant-velocity prediction, map points
// projected into the predicted view, warped-patch search around each projection,
// coarse-to-fine robust pose refinement, a quality score with an explicit LOST
// state, and keyframe proposals to the mapper. One Tracker per camera or vehicle;
// several trackers can share one map and one mapper.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "slam/map.h"
#include "slam/mapper.h"
#include "slam/options.h"
#include "slam/pose_optimizer.h"
#include "slam/relocalizer.h"

namespace mavcore::slam {

enum class TrackingState { kNotInitialized, kInitializing, kOk, kLost };
const char* TrackingStateName(TrackingState state);

// Why a frame got no pose (TrackingResult::reason). Every rejection names one, so a
// run can say how often each check fired (timings.csv, the run summary).
enum class LostReason {
  kNone,              // tracked (or initializing normally)
  kNoDepth,           // first frame: too few corners with a valid depth to start a map
  kNoFeatures,        // too few corners in the frame (black, blank or blurred image)
  kNotRegistered,     // the map was built by another tracker and this one has no pose yet
  kFewVisiblePoints,  // too few map points project into the predicted view
  kFewMatches,        // fewer of the searched points found in the image than min_inliers
  kNotConverged,      // the robust pose refinement diverged
  kFewInliers,        // fewer inliers than min_inliers
  kLowInlierRatio,    // inliers / matches below min_inlier_ratio
  kScaleGate,         // Algorithm 1's visual/depth scale ratio off 1 (a false lock)
  kRecoveryCheck,     // leaving LOST: the stricter re-acquisition checks failed
  kMotionCheck,       // unreachable from the last published pose with bounded accelerations
};
const char* LostReasonName(LostReason reason);

// Where a pose published after LOST (or a rejected frame, or for a new camera) came
// from: the last good pose searched widely, or a relocalizer candidate.
enum class RecoverySource { kNone, kLastPose, kSmallImage, kDescriptors };
const char* RecoverySourceName(RecoverySource source);

struct StageTimings {
  double frame_ms = 0.0;           // pyramid and corners
  double prediction_ms = 0.0;      // motion model and map snapshot
  double coarse_ms = 0.0;          // coarse search and pose
  double fine_ms = 0.0;            // fine search and pose
  double scale_ms = 0.0;           // Algorithm 1
  double keyframe_ms = 0.0;        // keyframe decision (and insertion when synchronous)
  double relocalization_ms = 0.0;  // recovery: relocalizer and the tracking attempts
  double total_ms = 0.0;
  double cpu_ms = 0.0;  // CPU time of the tracking thread (one core, load-independent)
};

struct TrackingResult {
  TrackingState state = TrackingState::kNotInitialized;
  double timestamp = 0.0;
  Pose T_world_cam = Pose::Identity();
  // World-frame covariance of (translation, rotation) of T_world_cam; very large
  // when the pose is not tracked.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e6;
  double quality = 0.0;  // inliers / searched points
  int searched = 0;
  int matched = 0;
  int inliers = 0;
  LostReason reason = LostReason::kNone;
  // A pose published by the recovery: its source and the keyframe it matched.
  RecoverySource recovered_by = RecoverySource::kNone;
  int recovered_keyframe = -1;
  bool keyframe_added = false;
  // Algorithm 1 scale ratio (visual / depth distances) of this frame, 0 when not computed.
  double scale = 0.0;
  int scale_inliers = 0;
  // A tracked pose relative to the keyframe it was tracked against, as the map had
  // that keyframe then (-1 / identity when not tracked). Composed with the
  // keyframe's pose after the map's last BA, it is the frame's pose in the finished
  // map (ORB-SLAM saves its trajectories this way).
  int reference_keyframe = -1;
  Pose T_keyframe_cam = Pose::Identity();
  StageTimings timings;
};

// The tracker's own state, saved with the map so that tracking continues identically.
struct TrackerState {
  TrackingState state = TrackingState::kNotInitialized;
  Pose T_world_cam = Pose::Identity();
  Eigen::Matrix<double, 6, 1> velocity = Eigen::Matrix<double, 6, 1>::Zero();  // per second
  double last_timestamp = 0.0;
  bool has_last = false;
  double sigma_translation = 0.02;  // prediction error scales for the search radius
  double sigma_rotation = 0.02;
  int frames_since_keyframe = 0;
  // Inliers of the frame that became this tracker's last keyframe (after a (re)start:
  // of its first tracked frame; 0 = not measured yet): the yardstick of "weak" tracking.
  int keyframe_inliers = 0;
  // The keyframe that contributed most inliers to the last good pose, and its pose
  // then. Before each frame the tracker's pose follows that keyframe if the mapper
  // moved it (BA write-back, scale correction). Not saved: Save re-anchors first.
  int reference_keyframe = -1;
  Pose reference_T_world_kf = Pose::Identity();
  // For the motion check (not saved either: after loading, the first frames are
  // checked loosely): when the last pose was published, the velocity then, and how
  // many frames in a row were tracked (2 or more: the velocity is measured).
  double last_good_timestamp = -1e300;
  Eigen::Matrix<double, 6, 1> last_good_velocity = Eigen::Matrix<double, 6, 1>::Zero();
  int good_streak = 0;
  // RMS deviation of the published poses from the motion-model extrapolation
  // (estimation noise plus real accelerations): world translation (m), rotation (rad).
  double motion_residual_rms_translation = 0.0;
  double motion_residual_rms_rotation = 0.0;
};

class Tracker {
 public:
  Tracker(int id, std::shared_ptr<Map> map, KeyFrameSink* mapper, const Intrinsics& camera,
          const SlamOptions& options);

  // `gray`: CV_8UC1 undistorted image; `depth`: CV_32FC1 metres (0 = none) of the
  // same size, or empty. Timestamps must increase.
  TrackingResult Track(const cv::Mat& gray, const cv::Mat& depth, double timestamp);

  // Registers this tracker into an existing map at a known pose (e.g. from the
  // relocalizer); the next frame is tracked from there.
  void SetPose(const Pose& T_world_cam);
  // Moves the tracker's pose with its reference keyframe to the current map (done
  // before each frame; call it before saving so that the saved pose is current).
  void Reanchor();

  const TrackerState& State() const { return state_; }
  void RestoreState(const TrackerState& state) { state_ = state; }
  int id() const { return id_; }
  const Intrinsics& camera() const { return camera_; }

 private:
  struct KeyFrameRef {
    int id = -1;
    std::shared_ptr<const Frame> frame;
    Intrinsics camera;
    Pose T_cam_world;
    double mean_depth = 1.0;  // of its points (keyframe decision)
  };
  struct Candidate {
    int point = -1;
    Eigen::Vector3d position;
    int source = -1;  // index into the snapshot's keyframes
    int source_level = 0;
    Eigen::Vector2d source_uv;  // source level pixels
    int level = 0;              // search level in the new frame
    Eigen::Vector2d uv;         // predicted, level-0 pixels
    double z = 0.0;
    Eigen::Matrix2d source_from_target;
  };
  struct Match {
    int candidate;
    Eigen::Vector2d uv;  // level-0
    int level;
  };

  // What the stages of one frame share: the frame, the map snapshot taken under the
  // read lock and the motion-model prediction.
  struct FrameWork {
    std::shared_ptr<Frame> frame;
    double timestamp = 0.0;
    bool lost = false;  // the tracker was LOST before this frame
    double dt = 0.0;    // since the last tracked or lost frame
    Pose T_cw_last = Pose::Identity();
    Pose T_cw_pred = Pose::Identity();
    std::vector<KeyFrameRef> keyframes;
    std::vector<Candidate> candidates;
    std::vector<int> visible;  // candidates projecting into the predicted view
  };
  // The fine stage's outcome: the searched candidates, matches, their measurements
  // (with depth whenever the frame has it) and the refined pose.
  struct FineResult {
    std::vector<int> searched;
    std::vector<Match> matches;
    std::vector<PoseMeasurement> measurements;
    PoseEstimate est;
  };

  TrackingResult TrackImpl(const cv::Mat& gray, const cv::Mat& depth, double timestamp);
  // The first frame: a map from depth (or the monocular two-view start).
  TrackingResult Initialize(const std::shared_ptr<Frame>& frame, TrackingResult result);
  // Stage "prediction": re-anchoring, constant-velocity prediction and the map
  // snapshot under the shared lock.
  void TakeSnapshot(FrameWork& w);
  // The map snapshot for another view pose (recovery attempts).
  void TakeSnapshotAt(FrameWork& w, const Pose& T_cam_world);
  void SnapshotLocked(FrameWork& w, const Pose& T_cam_world) const;
  void SelectVisible(FrameWork& w, const Pose& T_cam_world) const;
  // Recovery: tries the last pose (when `has_last_pose`), the relocalizer's small-image
  // candidates and its descriptor candidate, each with a wide search and then a
  // normal one judged by the recovery checks; the first accepted pose is published.
  TrackingResult Recover(FrameWork& w, TrackingResult result, bool has_last_pose);
  // Stage "coarse": few points on the coarse levels, wide radius; returns the
  // refined pose (or `T_start` when too few coarse matches).
  Pose CoarseStage(FrameWork& w, const Pose& T_start);
  // Stage "fine": every level, small radius around `T_start`.
  FineResult FineStage(FrameWork& w, const Pose& T_start);
  // Stage "accept": the checks a pose must pass before it is published, in order;
  // fills the result's counts and Algorithm 1 ratio. kNone when accepted.
  // `recovering`: the stricter recovery checks replace the motion check.
  LostReason Accept(const FrameWork& w, const FineResult& fine, bool recovering,
                    TrackingResult* result) const;
  // Point statistics for culling (times searched / found), one short exclusive lock.
  void RecordSearchStatistics(const FrameWork& w, const FineResult& fine, bool accepted);
  // Stage "motion update": the published pose, velocity, prediction error scales
  // and the reference keyframe.
  void UpdateMotion(const FrameWork& w, const FineResult& fine);
  // Stage "keyframe decision": proposes the frame to the mapper when it adds view.
  bool DecideKeyFrame(const FrameWork& w, const FineResult& fine, int searched);
  // A LOST frame: the last good pose kept, the motion model reset.
  void MarkLost(double timestamp);

  std::vector<PoseMeasurement> Measurements(const FrameWork& w, const std::vector<Match>& matches,
                                            bool with_depth) const;
  // How far T_cam_world is from the motion-model extrapolation of the last published
  // pose, and how far it may be (bounded accelerations plus the estimation noise).
  struct MotionDeviation {
    bool checked = false;  // false before the first published pose
    bool velocity_measured = false;
    double translation = 0.0, allowed_translation = 0.0;  // m
    double rotation = 0.0, allowed_rotation = 0.0;        // rad
  };
  MotionDeviation DeviationFromMotionModel(const Pose& T_cam_world, const Pose& T_cw_last_good,
                                           double timestamp) const;
  // Updates the RMS deviation of published poses (the noise term of the check).
  void RecordMotionResidual(const Pose& T_cam_world, const Pose& T_cw_last_good, double timestamp);
  // False when T_cam_world is farther from the motion-model extrapolation of the
  // last published pose (T_cw_last_good, re-anchored) than TrackerOptions' bounded
  // accelerations allow: a false lock or a slid map region jumps in one frame.
  bool MotionIsPlausible(const Pose& T_cam_world, const Pose& T_cw_last_good,
                         double timestamp) const;
  // Bookkeeping of the motion check when a pose is published (state_.velocity set).
  void RecordPublished(double timestamp);
  // Mean image displacement (level-0 pixels) of the chosen candidates between two poses.
  static double MeanProjectionShift(const Intrinsics& camera,
                                    const std::vector<Candidate>& candidates,
                                    const std::vector<int>& chosen, const Pose& T_a,
                                    const Pose& T_b);
  bool Project(const Pose& T_cam_world, const std::vector<KeyFrameRef>& keyframes,
               Candidate* c) const;
  std::vector<Match> Search(const Frame& frame, const std::vector<KeyFrameRef>& keyframes,
                            std::vector<Candidate>& candidates, const std::vector<int>& chosen,
                            const Pose& T_cam_world, double base_radius, bool lost);
  // Re-anchoring with the map's read lock held by the caller.
  void ReanchorLocked();
  // Sets the reference keyframe (read lock not needed: the id and pose are given).
  void SetReference(int keyframe, const Pose& T_world_kf);
  TrackingResult InitializeMono(const std::shared_ptr<Frame>& frame, TrackingResult result);

  int id_;
  std::shared_ptr<Map> map_;
  KeyFrameSink* mapper_;  // the local mapper or a remote map server's link
  Intrinsics camera_;
  SlamOptions options_;
  Relocalizer relocalizer_;
  TrackerState state_;
  // Views this tracker proposed as keyframes that the map does not hold yet (queued in
  // the mapper, or sent to the map server and not yet in the replica), oldest first;
  // only the newest mapper_->Pending() of them are still on their way. Not saved.
  struct ProposedView {
    Pose T_world_cam;
    double mean_depth;
  };
  std::deque<ProposedView> proposed_views_;

  // Monocular initialization: reference frame and corners tracked by KLT.
  std::shared_ptr<Frame> init_reference_;
  std::vector<cv::Point2f> init_reference_points_;
  std::vector<cv::Point2f> init_tracked_points_;
  cv::Mat init_previous_;
};

}  // namespace mavcore::slam
