// Concurrent tracking and mapping: the threaded mapper writes the map while two
// trackers (two cameras, one map) read it from their own threads. Built in a
// ThreadSanitizer tree this is the race test of the SLAM core.
#include <gtest/gtest.h>

#include <thread>

#include "slam/system.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

TEST(SlamRace, TwoTrackersAndTheMapperThreadShareOneMap) {
  // OpenCV's own worker pool is not instrumented: keep its calls on this thread.
  cv::setNumThreads(0);
  const Intrinsics K{262.5, 262.5, 159.5, 119.5, 320, 240};
  testing::Room room(2);
  const auto first = testing::SwayTrajectory(40, 2.0);
  std::vector<Pose> second = testing::SwayTrajectory(40, 1.3);
  for (Pose& T : second) T.translation() += Eigen::Vector3d(0.15, 0.0, 0.1);
  std::vector<cv::Mat> g1, d1, g2, d2;
  for (size_t i = 0; i < first.size(); ++i) {
    cv::Mat g, d;
    room.Render(K, first[i], &g, &d);
    g1.push_back(g);
    d1.push_back(d);
    room.Render(K, second[i], &g, &d);
    g2.push_back(g);
    d2.push_back(d);
  }
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = false;
  options.mapper.global_ba_interval = 3;
  options.tracker.min_inliers = 15;
  SlamSystem slam(K, options);
  ASSERT_EQ(slam.Track(g1[0], d1[0], 0.0).state, TrackingState::kOk);
  const int other = slam.AddTracker(K);
  slam.SetTrackerPose(other, second[0]);

  int ok1 = 0, ok2 = 0;
  std::thread t1([&] {
    for (size_t i = 1; i < g1.size(); ++i)
      ok1 += slam.Track(g1[i], d1[i], i / 30.0, 0).state == TrackingState::kOk;
  });
  std::thread t2([&] {
    for (size_t i = 0; i < g2.size(); ++i)
      ok2 += slam.Track(g2[i], d2[i], i / 30.0, other).state == TrackingState::kOk;
  });
  t1.join();
  t2.join();
  slam.WaitForMapper();
  EXPECT_GT(ok1, 30);
  EXPECT_GT(ok2, 30);
  auto lock = slam.map()->ReadLock();
  EXPECT_GE(slam.map()->keyframes.size(), 2u);
}

}  // namespace
}  // namespace mavcore::slam
