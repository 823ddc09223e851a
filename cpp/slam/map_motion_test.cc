// The map moving under the trackers (issue 3, intermittent wrong poses under load):
// a bundle adjustment that writes back while a tracker runs, and a mapper slowed
// down as on a loaded machine (exactly: one BA iteration per 4 frames). Both used to
// lose tracking or publish wrong poses.
#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>

#include "slam/system.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

using Sequence = testing::RenderedSequence;
using testing::PositionError;

Sequence Render(const std::vector<Pose>& truth) { return testing::RenderSequence(truth); }

// A 69 degree pan with a small sidestep: the last views share nothing with the first
// keyframe, so tracking depends on the mapper inserting keyframes on time.
std::vector<Pose> Pan(int frames) {
  std::vector<Pose> poses;
  for (int i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / (frames - 1);
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(1.2 * s, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.2 * s, 0.0, 0.1 * s);
    poses.push_back(T);
  }
  return poses;
}

// A rigid move of the whole map, as a BA write-back with a new gauge (or a scale or
// loop correction) does to the part of the map around the tracker.
void MoveMap(Map& map, const Pose& G) {
  auto lock = map.WriteLock();
  for (auto& [id, kf] : map.keyframes) kf.T_world_cam = G * kf.T_world_cam;
  for (auto& [id, p] : map.points) p.position = G * p.position;
  ++map.version;
}

Pose SomeMove() {
  Pose G = Pose::Identity();
  G.linear() =
      Eigen::AngleAxisd(0.25, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  G.translation() = Eigen::Vector3d(0.3, -0.05, 0.2);
  return G;
}

TEST(SlamMapMotion, TrackerFollowsTheMapWhenTheMapperMovesIt) {
  const Sequence seq = Render(testing::SwayTrajectory(50, 1.5));
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = true;  // the move below is the only change of the map
  SlamSystem slam(testing::TestCamera(), options);
  for (int i = 0; i < 30; ++i)
    ASSERT_EQ(slam.Track(seq.gray[i], seq.depth[i], i / 30.0).state, TrackingState::kOk);
  const Pose G = SomeMove();
  MoveMap(*slam.map(), G);
  // The tracker's last pose was estimated against the map before the move: it must
  // follow the map, not search at the old place (LOST) or lock somewhere wrong.
  for (int i = 30; i < 50; ++i) {
    const TrackingResult r = slam.Track(seq.gray[i], seq.depth[i], i / 30.0);
    ASSERT_EQ(r.state, TrackingState::kOk) << "frame " << i;
    EXPECT_LT(PositionError(r.T_world_cam, G * seq.truth[i]), 0.005) << "frame " << i;
  }
}

// A view 10 cm to the side of the last pose within one frame at 30 Hz (300 m/s^2):
// what a false lock on the wrong texture, or a map region that slid, looks like to
// the tracker. The view itself is trackable, as the run with the motion check
// switched off shows; with the check it is LOST, and the next true view is OK.
TEST(SlamMapMotion, PhysicallyImpossibleJumpIsPublishedOnlyWithRecoveryEvidence) {
  // The view really jumps 10 cm in one frame (a kidnap, or a false lock's look-alike):
  // the motion check rejects the tracked pose; a metric map then re-acquires it with
  // the recovery checks (correct, and flagged as recovered), while a monocular map,
  // which cannot check its scale, leaves the frame LOST.
  const std::vector<Pose> truth = testing::SwayTrajectory(32);
  Pose jumped = truth[30];
  jumped.translation() += Eigen::Vector3d(0.10, 0.0, 0.0);
  std::vector<Pose> views(truth.begin(), truth.begin() + 30);
  views.push_back(jumped);
  views.push_back(truth[31]);
  const Sequence seq = Render(views);
  for (const DepthMode mode : {DepthMode::kRgbd, DepthMode::kDepthFirstFrame}) {
    for (const bool check : {true, false}) {
      SlamOptions options;
      options.mode = mode;
      options.mapper.synchronous = true;
      if (!check) options.tracker.max_acceleration = 1e9;
      SlamSystem slam(testing::TestCamera(), options);
      for (int i = 0; i < 30; ++i)
        ASSERT_EQ(slam.Track(seq.gray[i], seq.depth[i], i / 30.0).state, TrackingState::kOk);
      const TrackingResult r = slam.Track(seq.gray[30], seq.depth[30], 30 / 30.0);
      if (!check) {
        ASSERT_EQ(r.state, TrackingState::kOk);
        EXPECT_EQ(r.recovered_by, RecoverySource::kNone);
        EXPECT_LT(PositionError(r.T_world_cam, jumped), 0.005);
        continue;
      }
      if (mode == DepthMode::kRgbd) {
        ASSERT_EQ(r.state, TrackingState::kOk);
        EXPECT_EQ(r.recovered_by, RecoverySource::kLastPose);
        EXPECT_LT(PositionError(r.T_world_cam, jumped), 0.005);
      } else {
        EXPECT_EQ(r.state, TrackingState::kLost);
        EXPECT_EQ(r.reason, LostReason::kMotionCheck);
      }
      const TrackingResult next = slam.Track(seq.gray[31], seq.depth[31], 31 / 30.0);
      ASSERT_EQ(next.state, TrackingState::kOk);
      // depth-first-frame drifts on this sway (1.3 cm by frame 29, measured).
      EXPECT_LT(PositionError(next.T_world_cam, truth[31]),
                mode == DepthMode::kRgbd ? 0.005 : 0.03);
    }
  }
}

TEST(SlamMapMotion, QueuedKeyFrameMovesWithItsReference) {
  const Sequence seq = Render(testing::SwayTrajectory(11, 1.5));
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = true;
  auto map = std::make_shared<Map>();
  Mapper mapper(map, options);
  KeyFrameCandidate first;
  first.frame = std::make_shared<Frame>(
      Frame::Create(seq.gray[0], seq.depth[0], 0.0, options.tracker.corners));
  first.camera = testing::TestCamera();
  first.use_depth_for_points = true;
  const int reference = mapper.InitializeFromDepth(first);
  // A candidate tracked against keyframe 0 at the identity, submitted after a BA
  // moved keyframe 0 (and its points) by G.
  const Pose G = SomeMove();
  MoveMap(*map, G);
  KeyFrameCandidate later = first;
  later.frame = std::make_shared<Frame>(
      Frame::Create(seq.gray[10], seq.depth[10], 1.0, options.tracker.corners));
  later.T_world_cam = seq.truth[10];
  later.reference_keyframe = reference;
  later.reference_T_world_kf = Pose::Identity();
  mapper.Submit(later);
  auto lock = map->ReadLock();
  ASSERT_EQ(map->keyframes.size(), 2u);
  EXPECT_LT(PositionError(map->keyframes.rbegin()->second.T_world_cam, G * seq.truth[10]), 1e-4);
}

TEST(SlamMapMotion, SlowBundleAdjustmentDoesNotStarveTheTracker) {
  const Sequence seq = Render(Pan(90));
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = false;
  // A BA far slower than the camera, made exact: every BA iteration waits at a gate
  // that the test opens once per 4 frames (150 ms iterations on a loaded machine
  // against 30 Hz frames). An 8-iteration local BA then spans a second of frames
  // while the tracker crosses into unmapped view: BA must yield to waiting keyframes.
  // Between frames the mapper always runs until it is parked (at the gate or idle),
  // so the interleaving, and the outcome, is the same on any machine.
  auto gate = std::make_shared<StepGate>();
  options.mapper.debug_ba_gate = gate;
  SlamSystem slam(testing::TestCamera(), options);
  int ok = 0;
  double worst = 0.0;
  for (size_t i = 0; i < seq.gray.size(); ++i) {
    const TrackingResult r = slam.Track(seq.gray[i], seq.depth[i], i / 30.0);
    if (i % 4 == 3) {
      gate->Step();
    } else {
      gate->WaitParked();
    }
    if (r.state != TrackingState::kOk) continue;
    ++ok;
    worst = std::max(worst, PositionError(r.T_world_cam, seq.truth[i]));
  }
  gate->Open();
  slam.WaitForMapper();
  EXPECT_EQ(ok, static_cast<int>(seq.gray.size()));
  EXPECT_LT(worst, 0.02);  // 0.010 without the gate (exact data, 69 degree pan)
  EXPECT_GT(slam.mapper_stats().ba_stopped_early, 0);
}

// A map server a network round trip away, made exact: the tracker's keyframe
// candidates wait here until the test delivers them (the map start goes through).
class HeldSink : public KeyFrameSink {
 public:
  explicit HeldSink(Mapper* mapper) : mapper_(mapper) {}
  int InitializeFromDepth(KeyFrameCandidate keyframe) override {
    return mapper_->InitializeFromDepth(std::move(keyframe));
  }
  void InitializeFromTwoViews(KeyFrameCandidate, KeyFrameCandidate,
                              const std::vector<PointSeed>&) override {
    throw std::logic_error("not used");
  }
  void Submit(KeyFrameCandidate keyframe) override { held.push_back(std::move(keyframe)); }
  int Pending() const override { return static_cast<int>(held.size()); }
  std::vector<KeyFrameCandidate> held;

 private:
  Mapper* mapper_;
};

TEST(SlamMapMotion, AViewOnItsWayToTheMapIsNotProposedAgain) {
  // A 1 deg/frame pan for 20 frames, then 20 frames still: the keyframe rule wants a
  // new view every 8 deg (the room is 3 m away, 8 % of it is beyond the sidestep).
  std::vector<Pose> truth;
  for (int i = 0; i < 40; ++i) truth.push_back(testing::Looking(std::min(i, 20), 0, {0, 0, 0}));
  const Sequence seq = Render(truth);
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = false;  // the tracker's view: keyframes take a while
  SlamOptions inline_mapper = options;
  inline_mapper.mapper.synchronous = true;
  auto map = std::make_shared<Map>();
  Mapper mapper(map, inline_mapper);
  HeldSink sink(&mapper);
  Tracker tracker(0, map, &sink, testing::TestCamera(), options);
  for (size_t i = 0; i < seq.gray.size(); ++i) {
    ASSERT_EQ(tracker.Track(seq.gray[i], seq.depth[i], i / 30.0).state, TrackingState::kOk) << i;
  }
  // Two may wait (as PTAM: one more while one waits), but not two of the same view:
  // before, the second came 5 frames (5 deg) after the first, since only the map's
  // keyframe counted (9 and 14 deg from it).
  ASSERT_EQ(sink.held.size(), 2u);
  const Pose& a = sink.held[0].T_world_cam;
  const Pose& b = sink.held[1].T_world_cam;
  const double turn_deg =
      Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
  EXPECT_GT(turn_deg, options.mapper.keyframe_angle_deg);
}

}  // namespace
}  // namespace mavcore::slam
