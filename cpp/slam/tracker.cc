#include "slam/tracker.h"

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <opencv2/calib3d.hpp>
#include <opencv2/video/tracking.hpp>
#include <optional>
#include <unordered_map>

#include "common/check.h"
#include "common/timing.h"
#include "slam/patch.h"
#include "slam/pose_optimizer.h"
#include "slam/scale.h"

namespace mavcore::slam {

namespace {

using Clock = std::chrono::steady_clock;

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Evenly spread subset of `n` indices of `pool` (deterministic).
std::vector<int> Spread(const std::vector<int>& pool, int n) {
  if (static_cast<int>(pool.size()) <= n) return pool;
  std::vector<int> out;
  out.reserve(n);
  const double step = static_cast<double>(pool.size()) / n;
  for (int i = 0; i < n; ++i) out.push_back(pool[static_cast<size_t>(i * step)]);
  return out;
}

// Corners detected so far (the levels Frame::Create detected).
int CountCorners(const Frame& frame) {
  int n = 0;
  for (const Level& level : frame.levels) n += static_cast<int>(level.corners.size());
  return n;
}

}  // namespace

double Tracker::MeanProjectionShift(const Intrinsics& camera,
                                    const std::vector<Candidate>& candidates,
                                    const std::vector<int>& chosen, const Pose& T_a,
                                    const Pose& T_b) {
  double sum = 0.0;
  int n = 0;
  for (int i : chosen) {
    const Eigen::Vector3d pa = T_a * candidates[i].position, pb = T_b * candidates[i].position;
    if (pa.z() < 1e-3 || pb.z() < 1e-3) continue;
    sum += (camera.Project(pa) - camera.Project(pb)).norm();
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

void Tracker::RecordPublished(double timestamp) {
  state_.last_good_timestamp = timestamp;
  state_.last_good_velocity = state_.velocity;
  ++state_.good_streak;
}

Tracker::MotionDeviation Tracker::DeviationFromMotionModel(const Pose& T_cam_world,
                                                           const Pose& T_cw_last_good,
                                                           double timestamp) const {
  MotionDeviation d;
  const double since = timestamp - state_.last_good_timestamp;
  if (!(since > 0.0 && since < 1e6)) return d;  // nothing published yet (or just loaded)
  const TrackerOptions& to = options_.tracker;
  // Where the last published pose would be by now at its velocity then (a LOST
  // frame does not change either), and how far bounded accelerations, or speeds
  // when the velocity is not measured yet, can take the camera from there.
  const Pose T_cw_expected = ExpSE3(state_.last_good_velocity * since) * T_cw_last_good;
  d.velocity_measured = state_.good_streak >= 2;
  // On top, the estimation noise: the published poses themselves scatter about the
  // true motion (real Kinect data: ~1-2 cm frame to frame, which a 50 m/s^2 bound
  // alone took for a jump), measured online as the RMS deviation of accepted poses.
  const double noise_translation =
      std::max(0.01, to.motion_noise_sigmas * state_.motion_residual_rms_translation);
  const double noise_rotation =
      std::max(0.01, to.motion_noise_sigmas * state_.motion_residual_rms_rotation);
  d.allowed_translation = 0.5 * to.max_acceleration * since * since +
                          (d.velocity_measured ? 0.0 : to.max_speed * since) + noise_translation;
  d.allowed_rotation = 0.5 * to.max_angular_acceleration * since * since +
                       (d.velocity_measured ? 0.0 : to.max_angular_speed * since) + noise_rotation;
  const Pose T_world_cam = T_cam_world.inverse(), T_world_expected = T_cw_expected.inverse();
  d.translation = (T_world_cam.translation() - T_world_expected.translation()).norm();
  d.rotation =
      Eigen::AngleAxisd(T_world_expected.linear().transpose() * T_world_cam.linear()).angle();
  d.checked = true;
  return d;
}

bool Tracker::MotionIsPlausible(const Pose& T_cam_world, const Pose& T_cw_last_good,
                                double timestamp) const {
  const MotionDeviation d = DeviationFromMotionModel(T_cam_world, T_cw_last_good, timestamp);
  if (!d.checked) return true;
  if (getenv("MAVCORE_DEBUG_MOTION"))
    fprintf(stderr, "motion t %.4f/%.4f r %.4f/%.4f rms %.4f %.4f streak %d\n", d.translation,
            d.allowed_translation, d.rotation, d.allowed_rotation,
            state_.motion_residual_rms_translation, state_.motion_residual_rms_rotation,
            state_.good_streak);
  // A monocular map has an arbitrary scale: only the rotation can be checked there.
  const bool metric = options_.mode != DepthMode::kMono;
  return (!metric || d.translation <= d.allowed_translation) && d.rotation <= d.allowed_rotation;
}

void Tracker::RecordMotionResidual(const Pose& T_cam_world, const Pose& T_cw_last_good,
                                   double timestamp) {
  const MotionDeviation d = DeviationFromMotionModel(T_cam_world, T_cw_last_good, timestamp);
  if (!d.checked || !d.velocity_measured) return;
  // Slow exponential average of the squares (about the last 20 frames), so that one
  // deviation does not open the gate for the next.
  constexpr double kAlpha = 0.05;
  auto update = [](double rms, double value) {
    return std::sqrt((1.0 - kAlpha) * rms * rms + kAlpha * value * value);
  };
  state_.motion_residual_rms_translation =
      update(state_.motion_residual_rms_translation, d.translation);
  state_.motion_residual_rms_rotation = update(state_.motion_residual_rms_rotation, d.rotation);
}

const char* TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kNotInitialized:
      return "not_initialized";
    case TrackingState::kInitializing:
      return "initializing";
    case TrackingState::kOk:
      return "ok";
    case TrackingState::kLost:
      return "lost";
  }
  return "unknown";
}

const char* RecoverySourceName(RecoverySource source) {
  switch (source) {
    case RecoverySource::kNone:
      return "none";
    case RecoverySource::kLastPose:
      return "last_pose";
    case RecoverySource::kSmallImage:
      return "small_image";
    case RecoverySource::kDescriptors:
      return "descriptors";
  }
  return "unknown";
}

const char* LostReasonName(LostReason reason) {
  switch (reason) {
    case LostReason::kNone:
      return "none";
    case LostReason::kNoDepth:
      return "no_depth";
    case LostReason::kNoFeatures:
      return "no_features";
    case LostReason::kNotRegistered:
      return "not_registered";
    case LostReason::kFewVisiblePoints:
      return "few_visible_points";
    case LostReason::kFewMatches:
      return "few_matches";
    case LostReason::kNotConverged:
      return "not_converged";
    case LostReason::kFewInliers:
      return "few_inliers";
    case LostReason::kLowInlierRatio:
      return "low_inlier_ratio";
    case LostReason::kScaleGate:
      return "scale_gate";
    case LostReason::kRecoveryCheck:
      return "recovery_check";
    case LostReason::kMotionCheck:
      return "motion_check";
  }
  return "unknown";
}

Tracker::Tracker(int id, std::shared_ptr<Map> map, KeyFrameSink* mapper, const Intrinsics& camera,
                 const SlamOptions& options)
    : id_(id),
      map_(std::move(map)),
      mapper_(mapper),
      camera_(camera),
      options_(options),
      relocalizer_(options.relocalizer) {
  MAVCORE_CHECK(map_ != nullptr && mapper_ != nullptr, "tracker needs a map and a keyframe sink");
  MAVCORE_CHECK(camera.fx > 0 && camera.fy > 0 && camera.width > 0 && camera.height > 0,
                "invalid camera intrinsics");
}

void Tracker::Reanchor() {
  auto lock = map_->ReadLock();
  ReanchorLocked();
}

void Tracker::ReanchorLocked() {
  if (state_.reference_keyframe < 0) return;
  auto it = map_->keyframes.find(state_.reference_keyframe);
  if (it == map_->keyframes.end()) return;  // culled: the next good frame picks another
  const Pose& now = it->second.T_world_cam;
  // The velocity is a camera-frame twist (T_cw' = Exp(v dt) T_cw), unchanged by a
  // rigid move of the world.
  state_.T_world_cam = MoveWithReference(state_.T_world_cam, state_.reference_T_world_kf, now);
  state_.reference_T_world_kf = now;
}

void Tracker::SetReference(int keyframe, const Pose& T_world_kf) {
  state_.reference_keyframe = keyframe;
  state_.reference_T_world_kf = T_world_kf;
}

void Tracker::SetPose(const Pose& T_world_cam) {
  state_ = TrackerState{};
  state_.T_world_cam = T_world_cam;
  // Not confirmed yet: the next frame searches with the wide (lost) radius.
  state_.state = TrackingState::kLost;
}

bool Tracker::Project(const Pose& T_cam_world, const std::vector<KeyFrameRef>& keyframes,
                      Candidate* c) const {
  const Eigen::Vector3d p = T_cam_world * c->position;
  if (p.z() < 1e-3) return false;
  const Eigen::Vector2d uv = camera_.Project(p);
  if (!camera_.InImage(uv, 6.0)) return false;
  const KeyFrameRef& src = keyframes[c->source];
  const Eigen::Vector3d ps = src.T_cam_world * c->position;
  if (ps.z() < 1e-3) return false;
  // Views more than 60 degrees apart see a different patch.
  if (ps.normalized().dot((src.T_cam_world.linear() * T_cam_world.linear().transpose()) *
                          p.normalized()) < 0.5) {
    return false;
  }
  // Affine warp of a fronto-parallel patch: source level pixels -> level-0 target pixels.
  const double s = static_cast<double>(1 << c->source_level);
  Eigen::Matrix<double, 3, 2> dsrc;
  dsrc << s * ps.z() / src.camera.fx, 0.0, 0.0, s * ps.z() / src.camera.fy, 0.0, 0.0;
  const double iz = 1.0 / p.z();
  Eigen::Matrix<double, 2, 3> dproj;
  dproj << camera_.fx * iz, 0.0, -camera_.fx * p.x() * iz * iz, 0.0, camera_.fy * iz,
      -camera_.fy * p.y() * iz * iz;
  const Eigen::Matrix3d R_cur_src = T_cam_world.linear() * src.T_cam_world.linear().transpose();
  const Eigen::Matrix2d A0 = dproj * R_cur_src * dsrc;
  const double det = A0.determinant();
  if (!(det > 1e-6)) return false;
  // The level where the warped patch has its source size (PTAM's level choice).
  const int levels = static_cast<int>(options_.tracker.corners.num_levels);
  const int level = std::clamp(static_cast<int>(std::lround(0.5 * std::log2(det))), 0, levels - 1);
  const Eigen::Matrix2d A = A0 / static_cast<double>(1 << level);
  c->level = level;
  c->uv = uv;
  c->z = p.z();
  c->source_from_target = A.inverse();
  return true;
}

std::vector<Tracker::Match> Tracker::Search(const Frame& frame,
                                            const std::vector<KeyFrameRef>& keyframes,
                                            std::vector<Candidate>& candidates,
                                            const std::vector<int>& chosen, const Pose& T_cam_world,
                                            double base_radius, bool lost) {
  const TrackerOptions& to = options_.tracker;
  std::vector<Match> matches;
  matches.reserve(chosen.size());
  const float max_score = static_cast<float>(to.max_zmssd_per_pixel * kPatchPixels);
  for (int index : chosen) {
    Candidate& c = candidates[index];
    if (!Project(T_cam_world, keyframes, &c)) continue;
    const KeyFrameRef& src = keyframes[c.source];
    const PatchTemplate t =
        WarpTemplate(src.frame->levels[c.source_level].image, c.source_uv, c.source_from_target);
    if (!t.valid) continue;
    // Radius from the pose uncertainty: the prediction error scales projected to pixels.
    const double sigma_px = camera_.fx * (state_.sigma_translation / c.z + state_.sigma_rotation);
    double radius = base_radius + 2.0 * sigma_px / static_cast<double>(1 << c.level);
    if (lost) radius = std::max(radius, 3.0 * base_radius);
    radius = std::min(radius, 40.0);
    const Level& level = frame.levels[c.level];
    const Eigen::Vector2d predicted = ZeroToLevel(c.uv, c.level);
    const PatchMatch m = level.has_corners
                             ? SearchCorners(t, level, predicted, radius, max_score)
                             : SearchDense(t, level.image, predicted, radius, max_score);
    if (!m.found) continue;
    matches.push_back(Match{index, LevelToZero(m.uv, c.level), c.level});
  }
  return matches;
}

TrackingResult Tracker::Track(const cv::Mat& gray, const cv::Mat& depth, double timestamp) {
  const double cpu_start = ThreadCpuMs();
  TrackingResult result = TrackImpl(gray, depth, timestamp);
  if (result.state == TrackingState::kOk && state_.reference_keyframe >= 0) {
    result.reference_keyframe = state_.reference_keyframe;
    result.T_keyframe_cam = state_.reference_T_world_kf.inverse() * result.T_world_cam;
  }
  result.timings.cpu_ms = ThreadCpuMs() - cpu_start;
  return result;
}

TrackingResult Tracker::TrackImpl(const cv::Mat& gray, const cv::Mat& depth, double timestamp) {
  const auto start = Clock::now();
  TrackingResult result;
  result.timestamp = timestamp;
  MAVCORE_CHECK(gray.cols == camera_.width && gray.rows == camera_.height,
                "image is " << gray.cols << "x" << gray.rows << " but the camera is "
                            << camera_.width << "x" << camera_.height);
  MAVCORE_CHECK(!state_.has_last || timestamp > state_.last_timestamp,
                "timestamps must increase: " << timestamp << " after " << state_.last_timestamp);
  const bool mono = options_.mode == DepthMode::kMono;
  FrameWork w;
  w.timestamp = timestamp;
  w.frame = std::make_shared<Frame>(Frame::Create(gray, mono ? cv::Mat() : depth, timestamp,
                                                  options_.tracker.corners,
                                                  options_.tracker.detect_min_level));
  result.timings.frame_ms = MillisSince(start);

  bool map_empty;
  {
    auto lock = map_->ReadLock();
    map_empty = map_->keyframes.empty();
  }
  const bool registered =
      state_.state == TrackingState::kOk || state_.state == TrackingState::kLost;
  if (!registered && map_empty) {
    result = Initialize(w.frame, result);
    result.timings.total_ms = MillisSince(start);
    return result;
  }

  if (CountCorners(*w.frame) < options_.tracker.min_inliers) {
    // A black, blank or badly blurred image: nothing to search, nothing to relocalize.
    if (registered) {
      MarkLost(timestamp);
    } else {
      state_.last_timestamp = timestamp;
      state_.has_last = true;
    }
    result.state = registered ? TrackingState::kLost : TrackingState::kNotInitialized;
    result.reason = LostReason::kNoFeatures;
    result.T_world_cam = state_.T_world_cam;
    result.timings.total_ms = MillisSince(start);
    return result;
  }

  const auto t_pred = Clock::now();
  TakeSnapshot(w);
  result.timings.prediction_ms = MillisSince(t_pred);
  if (!registered || w.lost) {
    // LOST, or a new camera in another tracker's map: the pose comes from recovery
    // (the last pose, then the relocalizer) or not at all.
    result = Recover(w, result, /*has_last_pose=*/registered);
    result.timings.total_ms = MillisSince(start);
    return result;
  }

  const auto t_coarse = Clock::now();
  const Pose T_coarse = CoarseStage(w, w.T_cw_pred);
  result.timings.coarse_ms = MillisSince(t_coarse);

  const auto t_fine = Clock::now();
  FineResult fine = FineStage(w, T_coarse);
  // A coarse stage that moved the view by more than the fine radius may have locked
  // onto the wrong texture from a few coarse matches; the fine search around that
  // pose then finds matches consistent with it (same texture, wrong place). So the
  // fine stage also runs from the prediction, and the better-supported pose wins.
  if (MeanProjectionShift(camera_, w.candidates, Spread(w.visible, 30), T_coarse, w.T_cw_pred) >
      options_.tracker.fine_radius) {
    FineResult from_prediction = FineStage(w, w.T_cw_pred);
    if (from_prediction.est.num_inliers > fine.est.num_inliers) fine = std::move(from_prediction);
  }
  result.timings.fine_ms = MillisSince(t_fine);

  const auto t_accept = Clock::now();
  result.reason = Accept(w, fine, /*recovering=*/false, &result);
  result.timings.scale_ms = MillisSince(t_accept);
  const bool accepted = result.reason == LostReason::kNone;
  RecordSearchStatistics(w, fine, accepted);
  if (!accepted) {
    // Never publish a pose we do not trust. A map that is metric at every keyframe
    // (rgbd, depth-every-frame) can try the recovery in the same frame: a pose
    // rejected for an unusual motion or weak support is published only if the
    // stricter recovery checks confirm it, the scale check among them. A monocular
    // map (mono, depth-first-frame after its first frame) cannot check the scale, and
    // a region of it can slide with its points, so there the motion check decides.
    const bool metric_map =
        options_.mode == DepthMode::kRgbd || options_.mode == DepthMode::kDepthEveryFrame;
    if (metric_map && w.frame->HasDepth()) {
      const LostReason first_reason = result.reason;
      result = Recover(w, result, /*has_last_pose=*/true);
      if (result.state != TrackingState::kOk) result.reason = first_reason;
    } else {
      MarkLost(timestamp);
      result.state = TrackingState::kLost;
      result.T_world_cam = state_.T_world_cam;
    }
    result.timings.total_ms = MillisSince(start);
    return result;
  }

  UpdateMotion(w, fine);
  result.state = TrackingState::kOk;
  result.T_world_cam = state_.T_world_cam;
  result.covariance = fine.est.covariance;

  const auto t_kf = Clock::now();
  result.keyframe_added = DecideKeyFrame(w, fine, result.searched);
  result.timings.keyframe_ms = MillisSince(t_kf);
  result.timings.total_ms = MillisSince(start);
  return result;
}

TrackingResult Tracker::Recover(FrameWork& w, TrackingResult result, bool has_last_pose) {
  const auto start = Clock::now();
  const TrackerOptions& to = options_.tracker;
  const RelocalizerOptions& ro = options_.relocalizer;
  // The motion is unknown from here on: no prediction, wide searches.
  state_.velocity.setZero();
  state_.good_streak = 0;
  w.frame->DetectCorners(to.corners);  // every level: the relocalizer describes them

  struct Start {
    Pose T_cam_world;
    RecoverySource source;
    int keyframe;
  };
  std::vector<Start> starts;
  if (has_last_pose) starts.push_back({w.T_cw_last, RecoverySource::kLastPose, -1});
  std::vector<int> ranked;
  if (ro.enabled) {
    const SmallImage query(w.frame->levels[0].image, camera_, ro.small_image);
    for (const RelocalizationCandidate& c :
         relocalizer_.SmallImageCandidates(*map_, query, &ranked)) {
      starts.push_back({c.T_world_cam.inverse(), RecoverySource::kSmallImage, c.keyframe});
    }
  }

  LostReason best_reason =
      has_last_pose ? LostReason::kFewVisiblePoints : LostReason::kNotRegistered;
  int best_inliers = -1;
  bool descriptors_tried = false;
  // Every start is tried and the accepted pose with the most inliers wins, not the
  // first accepted: a pose shifted by a period of a repeating texture (a floor grid)
  // can pass the checks with the grid's matches, and the true pose, from another
  // start, explains more of the view (measured: 51 against 96 inliers).
  struct Accepted {
    FrameWork verify;
    FineResult fine;
    TrackingResult candidate;
    RecoverySource source;
    int keyframe;
  };
  std::optional<Accepted> best;
  for (size_t k = 0;; ++k) {
    if (k == starts.size()) {
      // After the appearance stages: descriptors + PnP, from farther viewpoints.
      if (descriptors_tried || !ro.enabled || !ro.use_descriptors || ranked.empty()) break;
      descriptors_tried = true;
      const auto c = relocalizer_.DescriptorCandidate(*map_, *w.frame, camera_, ranked);
      if (!c) break;
      starts.push_back({c->T_world_cam.inverse(), RecoverySource::kDescriptors, c->keyframe});
    }
    const Start& s = starts[k];
    // A wide search from the start pose, then a normal-radius search from what it
    // found: the checks below judge that second search, whose inlier ratio is
    // comparable with normal tracking (a wide radius admits more false matches).
    FrameWork attempt = w;
    attempt.lost = true;
    TakeSnapshotAt(attempt, s.T_cam_world);
    FineResult wide = FineStage(attempt, CoarseStage(attempt, s.T_cam_world));
    if (!wide.est.converged || wide.est.num_inliers < to.min_inliers) {
      TrackingResult scratch;
      const LostReason r = Accept(attempt, wide, /*recovering=*/true, &scratch);
      if (wide.est.num_inliers > best_inliers) best_inliers = wide.est.num_inliers, best_reason = r;
      continue;
    }
    FrameWork verify = w;
    verify.lost = false;
    TakeSnapshotAt(verify, wide.est.T_cam_world);
    const FineResult fine = FineStage(verify, wide.est.T_cam_world);
    TrackingResult candidate = result;
    const LostReason reason = Accept(verify, fine, /*recovering=*/true, &candidate);
    if (reason != LostReason::kNone) {
      if (fine.est.num_inliers > best_inliers)
        best_inliers = fine.est.num_inliers, best_reason = reason;
      continue;
    }
    if (!best || fine.est.num_inliers > best->fine.est.num_inliers) {
      best = Accepted{std::move(verify), fine, candidate, s.source, s.keyframe};
    }
  }
  if (best) {
    // Recovered: publish, with the motion model restarted and no keyframe from this
    // frame (the next frames confirm the pose first).
    RecordSearchStatistics(best->verify, best->fine, true);
    best->verify.lost = true;  // no velocity from a recovered pose
    UpdateMotion(best->verify, best->fine);
    state_.sigma_translation = TrackerState{}.sigma_translation;
    state_.sigma_rotation = TrackerState{}.sigma_rotation;
    state_.frames_since_keyframe = 0;
    state_.keyframe_inliers = 0;  // measured again on the next frame
    result = best->candidate;
    result.state = TrackingState::kOk;
    result.reason = LostReason::kNone;
    result.recovered_by = best->source;
    result.recovered_keyframe = best->keyframe;
    result.T_world_cam = state_.T_world_cam;
    result.covariance = best->fine.est.covariance;
    result.timings.relocalization_ms = MillisSince(start);
    return result;
  }
  if (has_last_pose) {
    MarkLost(w.timestamp);
  } else {  // still no pose in this map
    state_.last_timestamp = w.timestamp;
    state_.has_last = true;
  }
  result.state = has_last_pose ? TrackingState::kLost : TrackingState::kNotInitialized;
  result.reason = best_reason;
  result.T_world_cam = state_.T_world_cam;
  result.timings.relocalization_ms = MillisSince(start);
  return result;
}

TrackingResult Tracker::Initialize(const std::shared_ptr<Frame>& frame, TrackingResult result) {
  frame->DetectCorners(options_.tracker.corners);  // the first keyframe (or the KLT start)
  if (options_.mode == DepthMode::kMono) return InitializeMono(frame, result);
  MAVCORE_CHECK(frame->HasDepth(), "mode " << DepthModeName(options_.mode)
                                           << " needs a depth image on the first frame");
  KeyFrameCandidate kf;
  kf.tracker = id_;
  kf.frame = frame;
  kf.camera = camera_;
  kf.T_world_cam = state_.T_world_cam;
  kf.use_depth_for_points = true;
  try {
    SetReference(mapper_->InitializeFromDepth(kf), state_.T_world_cam);
  } catch (const std::invalid_argument&) {
    // Not enough depth or texture yet (e.g. a black frame): try again next frame.
    result.state = TrackingState::kNotInitialized;
    result.reason = LostReason::kNoDepth;
    return result;
  }
  state_.state = TrackingState::kOk;
  state_.has_last = true;
  state_.last_timestamp = frame->timestamp;
  RecordPublished(frame->timestamp);  // the map's origin; velocity zero
  state_.frames_since_keyframe = 0;
  state_.keyframe_inliers = 0;
  result.state = TrackingState::kOk;
  result.T_world_cam = state_.T_world_cam;
  result.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-12;  // the map's origin
  result.keyframe_added = true;
  return result;
}

void Tracker::TakeSnapshot(FrameWork& w) {
  // Constant-velocity prediction (thesis 3.1.1), none while lost.
  w.lost = state_.state == TrackingState::kLost;
  w.dt = state_.has_last ? w.timestamp - state_.last_timestamp : 0.0;
  auto lock = map_->ReadLock();
  // The last pose was estimated against the map as it was then; bring it to the
  // map as it is now (in this same lock, so pose and snapshot agree).
  ReanchorLocked();
  w.T_cw_last = state_.T_world_cam.inverse();
  w.T_cw_pred = w.lost ? w.T_cw_last : ExpSE3(state_.velocity * w.dt) * w.T_cw_last;
  SnapshotLocked(w, w.T_cw_pred);
  lock.unlock();
  SelectVisible(w, w.T_cw_pred);
}

void Tracker::TakeSnapshotAt(FrameWork& w, const Pose& T_cam_world) {
  w.keyframes.clear();
  w.candidates.clear();
  w.visible.clear();
  {
    auto lock = map_->ReadLock();
    SnapshotLocked(w, T_cam_world);
  }
  SelectVisible(w, T_cam_world);
}

void Tracker::SnapshotLocked(FrameWork& w, const Pose& T_cam_world) const {
  std::unordered_map<int, int> index;
  index.reserve(map_->keyframes.size());
  for (const auto& [kid, kf] : map_->keyframes) {
    index[kid] = static_cast<int>(w.keyframes.size());
    w.keyframes.push_back(
        KeyFrameRef{kid, kf.frame, kf.camera, kf.T_world_cam.inverse(), kf.mean_depth});
  }
  w.candidates.reserve(map_->points.size());
  for (const auto& [pid, p] : map_->points) {
    auto it = index.find(p.source_keyframe);
    if (it == index.end()) continue;
    const Eigen::Vector3d pc = T_cam_world * p.position;
    if (pc.z() < 1e-3) continue;
    if (!camera_.InImage(camera_.Project(pc), 0.0)) continue;
    Candidate c;
    c.point = pid;
    c.position = p.position;
    c.source = it->second;
    c.source_level = p.source_level;
    c.source_uv = ZeroToLevel(p.source_uv, p.source_level);
    w.candidates.push_back(c);
  }
}

void Tracker::SelectVisible(FrameWork& w, const Pose& T_cam_world) const {
  for (size_t i = 0; i < w.candidates.size(); ++i) {
    if (Project(T_cam_world, w.keyframes, &w.candidates[i]))
      w.visible.push_back(static_cast<int>(i));
  }
}

std::vector<PoseMeasurement> Tracker::Measurements(const FrameWork& w,
                                                   const std::vector<Match>& matches,
                                                   bool with_depth) const {
  const TrackerOptions& to = options_.tracker;
  std::vector<PoseMeasurement> ms;
  ms.reserve(matches.size());
  for (const Match& m : matches) {
    PoseMeasurement pm;
    pm.point_world = w.candidates[m.candidate].position;
    pm.uv = m.uv;
    pm.sigma = to.pixel_sigma * static_cast<double>(1 << m.level);
    if (with_depth) {
      const float z = w.frame->DepthAt(m.uv.x(), m.uv.y());
      if (z > 0) {
        pm.depth = z;
        pm.depth_sigma = to.depth_sigma_a + to.depth_sigma_b * z * z;
      }
    }
    ms.push_back(pm);
  }
  return ms;
}

Pose Tracker::CoarseStage(FrameWork& w, const Pose& T_start) {
  const TrackerOptions& to = options_.tracker;
  std::vector<int> coarse;
  for (int i : w.visible) {
    if (w.candidates[i].level >= to.coarse_min_level) coarse.push_back(i);
  }
  if (static_cast<int>(coarse.size()) < 10) return T_start;
  const std::vector<Match> matches =
      Search(*w.frame, w.keyframes, w.candidates, Spread(coarse, to.coarse_points), T_start,
             to.coarse_radius, w.lost);
  if (matches.size() < 10) return T_start;
  const PoseEstimate est =
      OptimizePose(camera_, Measurements(w, matches, false), T_start, to.pose_iterations);
  return est.num_inliers >= 8 ? est.T_cam_world : T_start;
}

Tracker::FineResult Tracker::FineStage(FrameWork& w, const Pose& T_start) {
  const TrackerOptions& to = options_.tracker;
  const bool rgbd = options_.mode == DepthMode::kRgbd;
  const bool mono = options_.mode == DepthMode::kMono;
  FineResult f;
  f.searched = Spread(w.visible, to.fine_points);
  f.matches = Search(*w.frame, w.keyframes, w.candidates, f.searched, T_start,
                     w.lost ? to.coarse_radius : to.fine_radius, w.lost);
  f.measurements = Measurements(w, f.matches, rgbd || !mono);
  std::vector<PoseMeasurement> pose_measurements = f.measurements;
  if (!rgbd) {
    for (PoseMeasurement& m : pose_measurements) m.depth = m.depth_sigma = 0.0;
  }
  f.est = OptimizePose(camera_, pose_measurements, T_start, to.pose_iterations);
  return f;
}

LostReason Tracker::Accept(const FrameWork& w, const FineResult& fine, bool recovering,
                           TrackingResult* result) const {
  const TrackerOptions& to = options_.tracker;
  const PoseEstimate& est = fine.est;
  const bool mono = options_.mode == DepthMode::kMono;
  result->searched = static_cast<int>(fine.searched.size());
  result->matched = static_cast<int>(fine.matches.size());
  result->inliers = est.num_inliers;
  result->quality =
      result->searched > 0 ? static_cast<double>(est.num_inliers) / result->searched : 0.0;
  if (static_cast<int>(w.visible.size()) < to.min_inliers) return LostReason::kFewVisiblePoints;
  if (result->matched < to.min_inliers) return LostReason::kFewMatches;
  if (!est.converged) return LostReason::kNotConverged;
  if (est.num_inliers < to.min_inliers) return LostReason::kFewInliers;
  if (est.num_inliers < to.min_inlier_ratio * std::max<int>(1, result->matched)) {
    return LostReason::kLowInlierRatio;
  }
  // Algorithm 1: scale between the visual map and the depth image. On a metric map
  // it stays near 1; far from 1 the pose is wrong (e.g. a false patch lock).
  if (!mono && w.frame->HasDepth()) {
    std::vector<double> visual, metric;
    for (size_t i = 0; i < fine.matches.size(); ++i) {
      const PoseMeasurement& m = fine.measurements[i];
      if (!est.inlier[i] || m.depth <= 0) continue;
      visual.push_back((est.T_cam_world * m.point_world).norm());   // (3.7)
      metric.push_back(camera_.Backproject(m.uv, m.depth).norm());  // (3.8)
    }
    if (visual.size() >= 10) {
      const ScaleEstimate s = EstimateScale(visual, metric);
      result->scale = s.scale;
      result->scale_inliers = s.num_kept;
      const double gate = options_.mode == DepthMode::kDepthFirstFrame
                              ? to.max_scale_deviation
                              : to.max_metric_scale_deviation;
      if (s.num_kept >= 10 && std::abs(s.scale - 1.0) > gate) return LostReason::kScaleGate;
    }
  }
  if (recovering) {
    // Recovery (after LOST, a rejected frame, or a relocalizer guess) is where false
    // locks happen: the normal-radius search around the found pose must give twice
    // the inliers tracking needs, explain a clear majority of its matches and, with
    // depth, a scale consistent with the metric map within 5%. The majority matters
    // with depth too: a pose shifted by a period of a repeating texture on a plane (a
    // floor grid) has the right scale and explains the grid's matches but not the
    // rest (a 0.49 m false join had 84 inliers of 181 matches; 99 % of the tracked
    // frames of the real Kinect sequence keep >= 66 %). The motion model is not
    // consulted: the camera may really have jumped (kidnapped, or a blackout), so the
    // evidence must carry the decision alone.
    const bool depth_checked = !mono && w.frame->HasDepth();
    const bool strong =
        est.num_inliers >= 2 * to.min_inliers && est.num_inliers >= 0.5 * result->matched &&
        (!depth_checked || (result->scale_inliers >= 10 && std::abs(result->scale - 1.0) < 0.05));
    return strong ? LostReason::kNone : LostReason::kRecoveryCheck;
  }
  if (!MotionIsPlausible(est.T_cam_world, w.T_cw_last, w.timestamp)) {
    return LostReason::kMotionCheck;
  }
  return LostReason::kNone;
}

void Tracker::RecordSearchStatistics(const FrameWork& w, const FineResult& fine, bool accepted) {
  std::vector<int> searched, found;
  searched.reserve(fine.searched.size());
  for (int index : fine.searched) searched.push_back(w.candidates[index].point);
  if (accepted) {
    for (size_t i = 0; i < fine.matches.size(); ++i) {
      if (fine.est.inlier[i]) found.push_back(w.candidates[fine.matches[i].candidate].point);
    }
  }
  {
    auto lock = map_->WriteLock();
    for (int point : searched) {
      auto it = map_->points.find(point);
      if (it != map_->points.end()) ++it->second.times_searched;
    }
    for (int point : found) {
      auto it = map_->points.find(point);
      if (it != map_->points.end()) ++it->second.times_found;
    }
  }
  mapper_->RecordSearches(searched, found);
}

void Tracker::MarkLost(double timestamp) {
  state_.state = TrackingState::kLost;
  state_.velocity.setZero();
  state_.good_streak = 0;
  state_.last_timestamp = timestamp;
  state_.has_last = true;
}

void Tracker::UpdateMotion(const FrameWork& w, const FineResult& fine) {
  const Pose T_cw_new = fine.est.T_cam_world;
  RecordMotionResidual(T_cw_new, w.T_cw_last, w.timestamp);  // before RecordPublished
  // Motion model update and prediction error scales (for the next search radius).
  if (!w.lost && w.dt > 0) {
    const Eigen::Matrix<double, 6, 1> error = LogSE3(T_cw_new * w.T_cw_pred.inverse());
    state_.sigma_translation = 0.7 * state_.sigma_translation + 0.3 * error.head<3>().norm();
    state_.sigma_rotation = 0.7 * state_.sigma_rotation + 0.3 * error.tail<3>().norm();
    state_.velocity = 0.9 * LogSE3(T_cw_new * w.T_cw_last.inverse()) / w.dt;  // damped as PTAM
  } else {
    state_.velocity.setZero();
  }
  state_.T_world_cam = T_cw_new.inverse();
  // The reference keyframe: the source of most inliers (the map region this pose is
  // tied to).
  std::vector<int> votes(w.keyframes.size(), 0);
  for (size_t i = 0; i < fine.matches.size(); ++i) {
    if (fine.est.inlier[i]) ++votes[w.candidates[fine.matches[i].candidate].source];
  }
  const int best = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  SetReference(w.keyframes[best].id, w.keyframes[best].T_cam_world.inverse());
  state_.last_timestamp = w.timestamp;
  state_.has_last = true;
  state_.state = TrackingState::kOk;
  RecordPublished(w.timestamp);
  ++state_.frames_since_keyframe;
}

bool Tracker::DecideKeyFrame(const FrameWork& w, const FineResult& fine, int searched) {
  const MapperOptions& mo = options_.mapper;
  const TrackerOptions& to = options_.tracker;
  if (state_.keyframe_inliers <= 0) state_.keyframe_inliers = fine.est.num_inliers;
  if (state_.frames_since_keyframe < mo.keyframe_min_frames) return false;
  // Moved (PTAM's rule, Klein & Murray 2007, 5.4; thesis 3.1: a keyframe only at a
  // minimum distance from the nearest keyframe, scaled by the scene depth, here with
  // the turn as a second axis): no keyframe lies within keyframe_distance_ratio of
  // its scene depth AND within keyframe_angle_deg of this pose. Not "the keyframe
  // nearest by position turned by more than keyframe_angle_deg": where several
  // keyframes sit close together in different orientations, which one is nearest is
  // arbitrary, and a view one of them already has counted as new (17 of the 27
  // keyframes of the first 1000 soak frames, which revisit the same 150 views).
  const Eigen::Vector3d centre = state_.T_world_cam.translation();
  const Eigen::Matrix3d R_world_cam = state_.T_world_cam.linear();
  const double max_angle = mo.keyframe_angle_deg * M_PI / 180.0;
  auto covers = [&](const Pose& T_world_kf, double mean_depth) {
    return (T_world_kf.translation() - centre).norm() <= mo.keyframe_distance_ratio * mean_depth &&
           Eigen::AngleAxisd(T_world_kf.linear().transpose() * R_world_cam).angle() <= max_angle;
  };
  // A view proposed but not in the map yet counts as a keyframe too: otherwise, while
  // the mapper (or the map server, a network round trip and a batch away) still works
  // on it, every later frame near it is "new" again and is proposed as soon as the
  // queue allows (distributed: 16-30 keyframes in 600 frames, 13 synchronously).
  const size_t pending = static_cast<size_t>(std::max(mapper_->Pending(), 0));
  while (proposed_views_.size() > pending) proposed_views_.pop_front();
  const bool moved =
      std::none_of(
          w.keyframes.begin(), w.keyframes.end(),
          [&](const KeyFrameRef& kf) { return covers(kf.T_cam_world.inverse(), kf.mean_depth); }) &&
      std::none_of(proposed_views_.begin(), proposed_views_.end(),
                   [&](const ProposedView& v) { return covers(v.T_world_cam, v.mean_depth); });
  // Weak: the map covers the view poorly, judged as ORB-SLAM does (Mur-Artal et al.
  // 2015, V.E: fewer points tracked than a fraction of the reference keyframe's),
  // here fewer inliers than keyframe_min_match_ratio x those of the tracker's last
  // keyframe: the same matcher on the same sensor, so the coverage is what changed.
  // Not an absolute share of the searched points: that share is set by the sensor and
  // the scene (~0.49 on the generated xyz desk with Kinect noise, 0.27 on 7-Scenes,
  // at any distance from the nearest keyframe), and the absolute 0.5 called almost
  // every frame weak and made every 5th one a keyframe wherever the camera was (139 of
  // the 143 keyframes of the first 1000 soak frames, 91 of 91 on 7-Scenes redkitchen).
  const bool weak = fine.est.num_inliers < mo.keyframe_min_match_ratio * state_.keyframe_inliers &&
                    searched > to.min_inliers;
  if (!(moved || weak)) return false;
  if (!mo.synchronous && mapper_->Pending() > 1) return false;  // at most one waiting, as PTAM
  w.frame->DetectCorners(options_.tracker.corners);             // all levels, before it is shared
  KeyFrameCandidate kf;
  kf.tracker = id_;
  kf.frame = w.frame;
  kf.camera = camera_;
  kf.T_world_cam = state_.T_world_cam;
  kf.use_depth_for_points =
      options_.mode == DepthMode::kRgbd || options_.mode == DepthMode::kDepthEveryFrame;
  kf.reference_keyframe = state_.reference_keyframe;
  kf.reference_T_world_kf = state_.reference_T_world_kf;
  // Its mean depth as the mapper will compute it: of the matched points.
  const Pose T_cam_world = state_.T_world_cam.inverse();
  double depth_sum = 0.0;
  int depth_count = 0;
  for (size_t i = 0; i < fine.matches.size(); ++i) {
    if (!fine.est.inlier[i]) continue;
    const Match& m = fine.matches[i];
    kf.matches.emplace_back(w.candidates[m.candidate].point,
                            Observation{-1, m.level, m.uv, fine.measurements[i].depth});
    const double z = (T_cam_world * w.candidates[m.candidate].position).z();
    if (z > 0) {
      depth_sum += z;
      ++depth_count;
    }
  }
  mapper_->Submit(std::move(kf));
  if (!mo.synchronous && depth_count > 0) {
    proposed_views_.push_back({state_.T_world_cam, depth_sum / depth_count});
  }
  state_.frames_since_keyframe = 0;
  state_.keyframe_inliers = fine.est.num_inliers;
  return true;
}

TrackingResult Tracker::InitializeMono(const std::shared_ptr<Frame>& frame, TrackingResult result) {
  const auto start = Clock::now();
  const cv::Mat& image = frame->levels[0].image;
  auto restart = [&] {
    init_reference_ = frame;
    init_reference_points_ = frame->levels[0].corners;
    init_tracked_points_ = init_reference_points_;
    init_previous_ = image;
    state_.state = TrackingState::kInitializing;
  };
  result.state = TrackingState::kInitializing;
  if (!init_reference_ || init_reference_points_.size() < 100) {
    restart();
    return result;
  }
  std::vector<cv::Point2f> next;
  std::vector<uint8_t> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(init_previous_, image, init_tracked_points_, next, status, error,
                           cv::Size(21, 21), 3);
  std::vector<cv::Point2f> ref, cur;
  for (size_t i = 0; i < next.size(); ++i) {
    if (status[i]) {
      ref.push_back(init_reference_points_[i]);
      cur.push_back(next[i]);
    }
  }
  init_reference_points_ = ref;
  init_tracked_points_ = cur;
  init_previous_ = image;
  if (ref.size() < 60) {
    restart();
    return result;
  }
  std::vector<double> disp;
  for (size_t i = 0; i < ref.size(); ++i) disp.push_back(cv::norm(cur[i] - ref[i]));
  std::nth_element(disp.begin(), disp.begin() + disp.size() / 2, disp.end());
  if (disp[disp.size() / 2] < 0.04 * camera_.width) return result;  // not enough parallax yet

  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << camera_.fx, 0, camera_.cx, 0, camera_.fy, camera_.cy, 0, 0, 1);
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(ref, cur, K, cv::RANSAC, 0.999, 1.0, mask);
  if (E.rows != 3) return result;
  cv::Mat R_cv, t_cv;
  cv::recoverPose(E, ref, cur, K, R_cv, t_cv, mask);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    t(r) = t_cv.at<double>(r);
    for (int c = 0; c < 3; ++c) R(r, c) = R_cv.at<double>(r, c);
  }
  Pose T_cur_ref = Pose::Identity();
  T_cur_ref.linear() = R;
  T_cur_ref.translation() = t;
  const Pose T_ref_cur = T_cur_ref.inverse();
  std::vector<PointSeed> seeds;
  std::vector<double> depths;
  for (size_t i = 0; i < ref.size(); ++i) {
    if (!mask.at<uint8_t>(static_cast<int>(i))) continue;
    const Eigen::Vector2d ua(ref[i].x, ref[i].y), ub(cur[i].x, cur[i].y);
    const Eigen::Vector3d da = camera_.Backproject(ua, 1.0);
    const Eigen::Vector3d db = T_ref_cur.linear() * camera_.Backproject(ub, 1.0);
    const Eigen::Vector3d cb = T_ref_cur.translation();
    // Midpoint of the two rays in the reference frame.
    const double a = da.dot(da), b = da.dot(db), c = db.dot(db), d = da.dot(-cb), e = db.dot(-cb);
    const double denom = a * c - b * b;
    if (denom < 1e-9) continue;
    const double sa = (b * e - c * d) / denom, sb = (a * e - b * d) / denom;
    if (sa <= 0 || sb <= 0) continue;
    const Eigen::Vector3d X = 0.5 * (sa * da + cb + sb * db);
    const Eigen::Vector3d pb = T_cur_ref * X;
    if (X.z() <= 0 || pb.z() <= 0) continue;
    if ((camera_.Project(X) - ua).norm() > 2.0 || (camera_.Project(pb) - ub).norm() > 2.0) continue;
    seeds.push_back(PointSeed{X, Observation{-1, 0, ua, 0.0}, Observation{-1, 0, ub, 0.0}});
    depths.push_back(X.z());
  }
  if (seeds.size() < 50) return result;
  // Arbitrary monocular scale: median depth of the reference view = 1.
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double s = 1.0 / depths[depths.size() / 2];
  for (PointSeed& seed : seeds) seed.position *= s;
  T_cur_ref.translation() *= s;

  KeyFrameCandidate first, second;
  first.tracker = second.tracker = id_;
  first.camera = second.camera = camera_;
  first.frame = init_reference_;
  first.T_world_cam = Pose::Identity();
  second.frame = frame;
  second.T_world_cam = T_cur_ref.inverse();
  mapper_->InitializeFromTwoViews(first, second, seeds);
  {
    auto lock = map_->ReadLock();
    const KeyFrame& newest = map_->keyframes.rbegin()->second;
    state_.T_world_cam = newest.T_world_cam;
    SetReference(newest.id, newest.T_world_cam);
  }
  state_.state = TrackingState::kOk;
  state_.has_last = true;
  state_.last_timestamp = frame->timestamp;
  state_.velocity.setZero();
  RecordPublished(frame->timestamp);
  state_.frames_since_keyframe = 0;
  state_.keyframe_inliers = 0;
  init_reference_.reset();
  result.state = TrackingState::kOk;
  result.T_world_cam = state_.T_world_cam;
  result.keyframe_added = true;
  result.timings.total_ms += MillisSince(start);
  return result;
}

}  // namespace mavcore::slam
