// The relocalizer (small blurry images, ESM rotation, descriptors + PnP) and the
// tracker's recovery and LOST reasons, on the ray-cast test room.
#include "slam/relocalizer.h"

#include <gtest/gtest.h>

#include "slam/system.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

const testing::Room& TestRoom() {
  static const testing::Room room(3);
  return room;
}

void RenderView(const Pose& T_world_cam, cv::Mat* gray, cv::Mat* depth) {
  TestRoom().Render(testing::TestCamera(), T_world_cam, gray, depth);
}

cv::Mat RenderGray(const Pose& T_world_cam) {
  cv::Mat gray, depth;
  RenderView(T_world_cam, &gray, &depth);
  return gray;
}

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180 / M_PI;
}

using testing::Looking;
using testing::PositionError;

TEST(SmallImage, IsThe80x60ThesisSizeAndComparesViews) {
  const SmallImageOptions options;
  const Intrinsics K = testing::TestCamera();
  const SmallImage a(RenderGray(Looking(0, 0, {0, 0, 0})), K, options);
  EXPECT_EQ(a.width(), 80);
  EXPECT_EQ(a.height(), 60);
  EXPECT_NEAR(a.camera().fx, 525.0 / 8, 1e-9);
  EXPECT_EQ(a.Distance(a), 0);
  const SmallImage near(RenderGray(Looking(2, 0, {0.02, 0, 0})), K, options);
  const SmallImage other(RenderGray(Looking(60, 0, {0, 0, 0})), K, options);
  EXPECT_LT(a.Distance(near), a.Distance(other) / 3);
  // Unit variance: unrelated views differ by about 2 variances per pixel (x 256).
  EXPECT_GT(a.Distance(other), 256 * 4800);
  // Exposure does not matter (zero mean, unit variance).
  cv::Mat brighter;
  RenderGray(Looking(0, 0, {0, 0, 0})).convertTo(brighter, CV_8U, 0.6, 60);
  EXPECT_LT(a.Distance(SmallImage(brighter, K, options)), 256 * 4800 / 50);
}

TEST(SmallImage, EsmRecoversAKnownRotation) {
  const Intrinsics K = testing::TestCamera();
  const SmallImageOptions options;
  const Pose keyframe = Looking(10, -5, {0.1, 0.0, 0.2});
  const SmallImage kf(RenderGray(keyframe), K, options);
  // An in-plane roll, a pan and a tilt, about the keyframe's centre.
  for (const Eigen::Vector3d& rpy :
       {Eigen::Vector3d(0, 0, 6), Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(0, -3, 2)}) {
    Pose query = keyframe;
    query.linear() = keyframe.linear() * Looking(rpy.x(), rpy.y(), {0, 0, 0}, rpy.z()).linear();
    const SmallImage q(RenderGray(query), K, options);
    double rms = 0, overlap = 0;
    const Eigen::Matrix3d R_query_kf =
        q.AlignRotation(kf, Eigen::Matrix3d::Identity(), 30, &rms, &overlap);
    const Eigen::Matrix3d truth = query.linear().transpose() * keyframe.linear();
    EXPECT_LT(AngleDeg(R_query_kf, truth), 0.3) << rpy.transpose();
    EXPECT_LT(AngleDeg(Eigen::Matrix3d::Identity(), truth) - 1.0,
              AngleDeg(Eigen::Matrix3d::Identity(), truth));
    EXPECT_GT(overlap, 0.8);
    EXPECT_LT(rms, 0.3);
  }
}

// Another vehicle's camera: wider (EuRoC-like 752x480, 460 px focal length).
Intrinsics WideCamera() { return Intrinsics{460.0, 460.0, 375.5, 239.5, 752, 480}; }

TEST(SmallImage, ResampledIntoAnotherCameraMatchesThatCamerasView) {
  const SmallImageOptions options;
  const Pose view = Looking(10, -5, {0.1, 0.0, 0.2});
  cv::Mat wide_gray, wide_depth;
  TestRoom().Render(WideCamera(), view, &wide_gray, &wide_depth);
  const SmallImage wide(wide_gray, WideCamera(), options);
  EXPECT_EQ(wide.width(), 80);
  EXPECT_EQ(wide.height(), 51);
  const SmallImage narrow(RenderGray(view), testing::TestCamera(), options);
  EXPECT_FALSE(narrow.SameCamera(wide));
  const SmallImage as_wide = narrow.InCamera(wide.camera());
  EXPECT_TRUE(as_wide.SameCamera(wide));
  const SmallImage other(RenderGray(Looking(60, 0, {0, 0, 0})), testing::TestCamera(), options);
  const double same = as_wide.Distance(wide),
               unrelated = other.InCamera(wide.camera()).Distance(wide);
  // The narrow view covers the middle of the wide one; its border reads as the mean.
  EXPECT_LT(same, unrelated / 3) << same << " " << unrelated;
  // Half the resolution, same field of view: the same small camera, no resampling.
  const Intrinsics half{262.5, 262.5, 159.5, 119.5, 320, 240};
  cv::Mat half_gray, half_depth;
  TestRoom().Render(half, view, &half_gray, &half_depth);
  EXPECT_TRUE(SmallImage(half_gray, half, options).SameCamera(narrow));
}

// A mapped pan (keyframes every few degrees) to relocalize in, built once.
struct MappedPan {
  std::unique_ptr<SlamSystem> slam;
  std::vector<Pose> truth;    // room frame
  std::vector<Pose> tracked;  // map frame, as tracked
};

std::vector<Pose> PanPoses(int frames) {
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / (frames - 1);
    poses.push_back(Looking(-35 + 70 * s, 3 * std::sin(6 * s), {0.3 * s, 0.0, 0.1 * s}));
  }
  return poses;
}

SlamOptions DeterministicOptions() {
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = true;
  return options;
}

const MappedPan& Pan() {
  static const MappedPan pan = [] {
    MappedPan p;
    p.truth = PanPoses(90);
    p.slam = std::make_unique<SlamSystem>(testing::TestCamera(), DeterministicOptions());
    for (size_t i = 0; i < p.truth.size(); ++i) {
      cv::Mat gray, depth;
      // The first pose is the map's origin: world = the first camera.
      RenderView(p.truth[i], &gray, &depth);
      const TrackingResult r = p.slam->Track(gray, depth, i / 30.0);
      EXPECT_EQ(r.state, TrackingState::kOk) << i;
      p.tracked.push_back(r.T_world_cam);
    }
    return p;
  }();
  return pan;
}

// World (room) pose -> map pose: the map's origin is the first camera.
Pose ToMap(const Pose& T_room_cam) { return Pan().truth[0].inverse() * T_room_cam; }

TEST(Relocalizer, SmallImageFindsTheClosestKeyFrameAmongDistractors) {
  const MappedPan& pan = Pan();
  const Map& map = *pan.slam->map();
  int keyframes = 0;
  {
    auto lock = map.ReadLock();
    keyframes = static_cast<int>(map.keyframes.size());
    for (const auto& [id, kf] : map.keyframes) ASSERT_TRUE(kf.signature != nullptr) << id;
  }
  ASSERT_GE(keyframes, 6);
  const Relocalizer relocalizer(RelocalizerOptions{});
  const Intrinsics K = testing::TestCamera();
  for (const int frame : {15, 45, 75}) {
    // Near a mapped view: 3 cm aside, turned 4 degrees.
    const Pose truth = pan.truth[frame] * Looking(4, 1, {0.03, 0.0, 0.0});
    const SmallImage query(RenderGray(truth), K, RelocalizerOptions{}.small_image);
    std::vector<int> ranked;
    const auto candidates = relocalizer.SmallImageCandidates(map, query, &ranked);
    ASSERT_FALSE(candidates.empty());
    EXPECT_EQ(static_cast<int>(ranked.size()), keyframes);
    // The best small image belongs to the keyframe whose view direction is closest.
    int closest = -1;
    double best_angle = 1e9;
    {
      auto lock = map.ReadLock();
      for (const auto& [id, kf] : map.keyframes) {
        const double angle = AngleDeg(kf.T_world_cam.linear(), ToMap(truth).linear());
        if (angle < best_angle) best_angle = angle, closest = id;
      }
    }
    EXPECT_EQ(candidates.front().keyframe, closest) << "frame " << frame;
    EXPECT_EQ(candidates.front().method, RelocalizationMethod::kSmallImage);
    // ESM turned the keyframe's orientation onto the query's.
    EXPECT_LT(AngleDeg(candidates.front().T_world_cam.linear(), ToMap(truth).linear()), 1.0);
  }
}

TEST(Relocalizer, DescriptorsAndPnpPlaceAViewFarFromEveryKeyFrame) {
  const MappedPan& pan = Pan();
  // 40 cm closer to the back wall and 20 cm up: no keyframe saw the room from there.
  const Pose truth = pan.truth[45] * Looking(-6, 5, {0.05, -0.2, 0.4});
  cv::Mat gray, depth;
  RenderView(truth, &gray, &depth);
  Frame frame = Frame::Create(gray, depth, 100.0, DeterministicOptions().tracker.corners);
  const Relocalizer relocalizer(RelocalizerOptions{});
  const SmallImage query(gray, testing::TestCamera(), RelocalizerOptions{}.small_image);
  std::vector<int> ranked;
  const auto small = relocalizer.SmallImageCandidates(*pan.slam->map(), query, &ranked);
  ASSERT_FALSE(small.empty());
  EXPECT_GT(PositionError(small.front().T_world_cam, ToMap(truth)), 0.3);  // stage 1 cannot
  const auto c =
      relocalizer.DescriptorCandidate(*pan.slam->map(), frame, testing::TestCamera(), ranked);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->method, RelocalizationMethod::kDescriptors);
  EXPECT_GE(c->score, 30);
  // A start pose for the tracker (measured 7.3 cm off, against a map itself ~1 cm off;
  // 4 cm with the keyframes of the absolute weak-tracking rule), which the tracker's
  // search then refines (below).
  EXPECT_LT(PositionError(c->T_world_cam, ToMap(truth)), 0.09);
  EXPECT_LT(AngleDeg(c->T_world_cam.linear(), ToMap(truth).linear()), 2.0);
  // A new camera there registers (the tracker's wide search may already succeed from
  // the best small-image candidate, which is tried first).
  SlamSystem& slam = *pan.slam;
  const int id = slam.AddTracker(testing::TestCamera());
  const TrackingResult r = slam.Track(gray, depth, 20.0, id);
  ASSERT_EQ(r.state, TrackingState::kOk) << LostReasonName(r.reason);
  EXPECT_NE(r.recovered_by, RecoverySource::kNone);
  EXPECT_LT(PositionError(r.T_world_cam, ToMap(truth)), 0.02);
}

TEST(Tracker, KidnappedAfterABlackoutRecoversOnTheFirstFrame) {
  const std::vector<Pose> truth = PanPoses(90);
  SlamSystem slam(testing::TestCamera(), DeterministicOptions());
  cv::Mat gray, depth;
  // The map's own error (the pan drifts by up to ~1 cm, noise-free): a recovered pose
  // is judged against the tracked one of that place.
  std::vector<double> tracked_error;
  for (int i = 0; i < 90; ++i) {
    RenderView(truth[i], &gray, &depth);
    const TrackingResult t = slam.Track(gray, depth, i / 30.0);
    ASSERT_EQ(t.state, TrackingState::kOk);
    tracked_error.push_back(PositionError(t.T_world_cam, truth[0].inverse() * truth[i]));
  }
  const cv::Mat black = cv::Mat::zeros(gray.size(), CV_8UC1);
  const cv::Mat no_depth = cv::Mat::zeros(depth.size(), CV_32FC1);
  for (int k = 0; k < 5; ++k) {
    const TrackingResult r = slam.Track(black, no_depth, (90 + k) / 30.0);
    EXPECT_EQ(r.state, TrackingState::kLost);
    EXPECT_EQ(r.reason, LostReason::kNoFeatures);
  }
  // Carried back to the start of the pan, a little aside.
  for (const int frame : {12, 30}) {
    const Pose kidnapped = truth[frame] * Looking(-3, 0, {-0.04, 0.02, 0.0});
    RenderView(kidnapped, &gray, &depth);
    const TrackingResult r = slam.Track(gray, depth, (100 + frame) / 30.0);
    ASSERT_EQ(r.state, TrackingState::kOk) << LostReasonName(r.reason);
    EXPECT_NE(r.recovered_by, RecoverySource::kNone);
    EXPECT_LT(PositionError(r.T_world_cam, truth[0].inverse() * kidnapped),
              tracked_error[frame] + 0.003);
    // and tracks on from there
    RenderView(truth[frame + 1], &gray, &depth);
    const TrackingResult next = slam.Track(gray, depth, (101 + frame) / 30.0);
    ASSERT_EQ(next.state, TrackingState::kOk);
    EXPECT_LT(PositionError(next.T_world_cam, truth[0].inverse() * truth[frame + 1]),
              tracked_error[frame + 1] + 0.003);
    // Lost again before the next kidnap.
    EXPECT_EQ(slam.Track(black, no_depth, (102 + frame) / 30.0).reason, LostReason::kNoFeatures);
  }
}

TEST(Tracker, ANewCameraRegistersItselfByRelocalization) {
  const MappedPan& pan = Pan();
  SlamSystem& slam = *pan.slam;
  const int id = slam.AddTracker(testing::TestCamera());
  cv::Mat gray, depth;
  const Pose offset = Looking(2, -2, {0.02, 0.01, 0.0});
  RenderView(pan.truth[60] * offset, &gray, &depth);
  const TrackingResult r = slam.Track(gray, depth, 10.0, id);
  ASSERT_EQ(r.state, TrackingState::kOk) << LostReasonName(r.reason);
  EXPECT_EQ(r.recovered_by, RecoverySource::kSmallImage);
  // Where the map has that view (measured 3.4 mm; the map itself is ~1 cm off the
  // room, noise-free).
  EXPECT_LT(PositionError(r.T_world_cam, pan.tracked[60] * offset), 0.005);
  // A camera seeing none of the map stays unregistered and says so.
  const int lost_one = slam.AddTracker(testing::TestCamera());
  const cv::Mat black = cv::Mat::zeros(gray.size(), CV_8UC1);
  const TrackingResult none = slam.Track(black, depth, 10.0, lost_one);
  EXPECT_EQ(none.state, TrackingState::kNotInitialized);
  EXPECT_EQ(none.reason, LostReason::kNoFeatures);
}

TEST(Tracker, ACameraOfAnotherSizeRegistersAndTracksInTheMap) {
  const MappedPan& pan = Pan();
  SlamSystem& slam = *pan.slam;
  const int id = slam.AddTracker(WideCamera());
  const Pose offset = Looking(2, -2, {0.02, 0.01, 0.0});
  cv::Mat gray, depth;
  TestRoom().Render(WideCamera(), pan.truth[40] * offset, &gray, &depth);
  const TrackingResult r = slam.Track(gray, depth, 30.0, id);
  ASSERT_EQ(r.state, TrackingState::kOk) << LostReasonName(r.reason);
  EXPECT_NE(r.recovered_by, RecoverySource::kNone);
  EXPECT_LT(PositionError(r.T_world_cam, pan.tracked[40] * offset), 0.005);
  // It tracks on along the pan with its own camera.
  for (int i = 41; i < 50; ++i) {
    TestRoom().Render(WideCamera(), pan.truth[i] * offset, &gray, &depth);
    const TrackingResult t = slam.Track(gray, depth, 30.0 + (i - 40) / 30.0, id);
    ASSERT_EQ(t.state, TrackingState::kOk) << i << " " << LostReasonName(t.reason);
    EXPECT_LT(PositionError(t.T_world_cam, pan.tracked[i] * offset), 0.005) << i;
  }
}

// One test per LOST reason the tracker can be driven to deterministically.
class LostReasons : public ::testing::Test {
 protected:
  void TrackStart(SlamSystem& slam, int frames = 20) {
    for (int i = 0; i < frames; ++i) {
      cv::Mat gray, depth;
      RenderView(truth_[i], &gray, &depth);
      ASSERT_EQ(slam.Track(gray, depth, i / 30.0).state, TrackingState::kOk) << i;
    }
  }
  const std::vector<Pose> truth_ = PanPoses(90);
};

TEST_F(LostReasons, NoDepthOnTheFirstFrame) {
  SlamSystem slam(testing::TestCamera(), DeterministicOptions());
  cv::Mat gray, depth;
  RenderView(truth_[0], &gray, &depth);
  const TrackingResult r = slam.Track(gray, cv::Mat::zeros(depth.size(), CV_32FC1), 0.0);
  EXPECT_EQ(r.state, TrackingState::kNotInitialized);
  EXPECT_EQ(r.reason, LostReason::kNoDepth);
}

TEST_F(LostReasons, ScaleGateWhenTheDepthDisagreesWithTheMap) {
  for (const DepthMode mode : {DepthMode::kRgbd, DepthMode::kDepthEveryFrame}) {
    SlamOptions options = DeterministicOptions();
    options.mode = mode;
    SlamSystem slam(testing::TestCamera(), options);
    TrackStart(slam);
    cv::Mat gray, depth;
    RenderView(truth_[20], &gray, &depth);
    // Depth 30 % too far (a wrong depth factor mid-run): the images still match.
    const TrackingResult r = slam.Track(gray, depth * 1.3, 20 / 30.0);
    EXPECT_EQ(r.state, TrackingState::kLost) << DepthModeName(mode);
    EXPECT_EQ(r.reason, LostReason::kScaleGate) << DepthModeName(mode);
    EXPECT_NEAR(r.scale, 1 / 1.3, 0.02);
  }
}

TEST_F(LostReasons, FewMatchesOnAnotherRoom) {
  SlamSystem slam(testing::TestCamera(), DeterministicOptions());
  TrackStart(slam);
  // The same geometry with other textures: corners everywhere, none of them mapped.
  const testing::Room other(11);
  cv::Mat gray, depth;
  other.Render(testing::TestCamera(), truth_[20], &gray, &depth);
  const TrackingResult r = slam.Track(gray, depth, 20 / 30.0);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_EQ(r.reason, LostReason::kFewMatches);
  EXPECT_LT(r.matched, DeterministicOptions().tracker.min_inliers);
}

TEST_F(LostReasons, LowInlierRatioIsNamed) {
  SlamOptions options = DeterministicOptions();
  options.tracker.min_inlier_ratio = 1.01;  // no frame can pass: the check must fire
  SlamSystem slam(testing::TestCamera(), options);
  cv::Mat gray, depth;
  RenderView(truth_[0], &gray, &depth);
  ASSERT_EQ(slam.Track(gray, depth, 0.0).state, TrackingState::kOk);  // the map's origin
  RenderView(truth_[1], &gray, &depth);
  const TrackingResult r = slam.Track(gray, depth, 1 / 30.0);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_EQ(r.reason, LostReason::kLowInlierRatio);
  EXPECT_GE(r.inliers, options.tracker.min_inliers);
}

TEST_F(LostReasons, FewVisiblePointsFromAPoseFacingAway) {
  SlamOptions options = DeterministicOptions();
  options.relocalizer.enabled = false;  // only the given pose is tried
  SlamSystem slam(testing::TestCamera(), options);
  TrackStart(slam);
  // Registered by hand facing the side wall behind the start: no map point in view.
  const Pose away = Looking(170, 0, {0.0, 0.0, 0.0});
  slam.SetTrackerPose(0, truth_[0].inverse() * away);
  cv::Mat gray, depth;
  RenderView(away, &gray, &depth);
  const TrackingResult r = slam.Track(gray, depth, 20 / 30.0);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_EQ(r.reason, LostReason::kFewVisiblePoints);
}

TEST_F(LostReasons, NotRegisteredWithoutTheRelocalizer) {
  SlamOptions options = DeterministicOptions();
  options.relocalizer.enabled = false;
  SlamSystem slam(testing::TestCamera(), options);
  TrackStart(slam, 5);
  const int other = slam.AddTracker(testing::TestCamera());
  cv::Mat gray, depth;
  RenderView(truth_[3], &gray, &depth);
  const TrackingResult r = slam.Track(gray, depth, 1.0, other);
  EXPECT_EQ(r.state, TrackingState::kNotInitialized);
  EXPECT_EQ(r.reason, LostReason::kNotRegistered);
}

// few_inliers (matches found, but too few agree on one pose) and not_converged (the
// refinement diverges with enough matches) have no deterministic trigger on the
// noise-free room: there, the matches found agree. The real 7-Scenes test sees them;
// OptimizePose's own tests cover its failure cases.

TEST_F(LostReasons, RecoveryCheckWithoutTheRelocalizer) {
  SlamOptions options = DeterministicOptions();
  options.relocalizer.enabled = false;
  SlamSystem slam(testing::TestCamera(), options);
  TrackStart(slam);
  cv::Mat gray, depth;
  RenderView(truth_[20], &gray, &depth);
  // Depth 8 % too far: inside the tracking gate (10 %), outside the recovery one
  // (5 %); the frame after a blackout must pass the recovery checks.
  const cv::Mat black = cv::Mat::zeros(gray.size(), CV_8UC1);
  EXPECT_EQ(slam.Track(black, depth * 0.0f, 20 / 30.0).reason, LostReason::kNoFeatures);
  const TrackingResult r = slam.Track(gray, depth * 1.08, 21 / 30.0);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_EQ(r.reason, LostReason::kRecoveryCheck);
  // With the true depth it comes back.
  EXPECT_EQ(slam.Track(gray, depth, 22 / 30.0).state, TrackingState::kOk);
}

}  // namespace
}  // namespace mavcore::slam
