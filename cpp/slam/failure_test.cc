// Errors in the mapper surface at the caller instead of killing the process: an
// exception in the mapper thread used to reach std::terminate. Triggered here by
// the debug_fail_at_keyframe test hook (what any failed check in the mapper does).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "slam/system.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

struct Frames {
  std::vector<cv::Mat> gray, depth;
};

Frames Render(int n) {
  Frames f;
  testing::Room room(1);
  for (const Pose& T : testing::SwayTrajectory(n, 1.5)) {
    cv::Mat g, d;
    room.Render(testing::TestCamera(), T, &g, &d);
    f.gray.push_back(g);
    f.depth.push_back(d);
  }
  return f;
}

bool NamesTheCause(const MapperError& e) {
  const std::string what = e.what();
  return what.find("mapper failed") != std::string::npos &&
         what.find("debug_fail_at_keyframe=0") != std::string::npos;
}

TEST(SlamFailure, MapperThreadExceptionIsRethrownByTrackWaitAndSave) {
  const Frames f = Render(40);
  SlamOptions options;
  options.mapper.synchronous = false;
  options.mapper.debug_fail_at_keyframe = 0;  // the first queued keyframe
  SlamSystem slam(testing::TestCamera(), options);
  int i = 0;
  // Until the tracker queues a keyframe, nothing fails (the first keyframe starts
  // the map synchronously and is not a queued one).
  for (; i < 40; ++i) {
    const TrackingResult r = slam.Track(f.gray[i], f.depth[i], i / 30.0);
    ASSERT_EQ(r.state, TrackingState::kOk) << "frame " << i;
    if (i > 0 && r.keyframe_added) break;
  }
  ASSERT_LT(i, 40) << "no keyframe was queued";
  try {
    slam.WaitForMapper();
    FAIL() << "WaitForMapper did not report the failure";
  } catch (const MapperError& e) {
    EXPECT_TRUE(NamesTheCause(e)) << e.what();
  }
  // Failed for good: every later call reports it; the map stays readable.
  EXPECT_THROW(slam.Track(f.gray[i + 1], f.depth[i + 1], (i + 1) / 30.0), MapperError);
  EXPECT_THROW(slam.WaitForMapper(), MapperError);
  const std::string path = ::testing::TempDir() + "failed.mavmap";
  EXPECT_THROW(slam.Save(path), MapperError);
  EXPECT_FALSE(std::ifstream(path).good()) << "a failed system wrote a map";
  auto lock = slam.map()->ReadLock();
  EXPECT_GE(slam.map()->keyframes.size(), 1u);
}

TEST(SlamFailure, SynchronousMapperExceptionIsRethrownByTheSameTrack) {
  const Frames f = Render(40);
  SlamOptions options;
  options.mapper.synchronous = true;
  options.mapper.debug_fail_at_keyframe = 0;
  SlamSystem slam(testing::TestCamera(), options);
  ASSERT_EQ(slam.Track(f.gray[0], f.depth[0], 0.0).state, TrackingState::kOk);
  int failed_at = -1;
  for (int i = 1; i < 40 && failed_at < 0; ++i) {
    try {
      slam.Track(f.gray[i], f.depth[i], i / 30.0);
    } catch (const MapperError& e) {
      EXPECT_TRUE(NamesTheCause(e)) << e.what();
      failed_at = i;
    }
  }
  ASSERT_GT(failed_at, 0) << "the hook never fired";
  EXPECT_THROW(slam.Track(f.gray[failed_at + 1], f.depth[failed_at + 1], 2.0), MapperError);
  EXPECT_THROW(slam.WaitForMapper(), MapperError);
}

TEST(SlamFailure, WithoutTheHookNothingFails) {
  const Frames f = Render(40);
  SlamOptions options;
  options.mapper.synchronous = false;
  SlamSystem slam(testing::TestCamera(), options);
  for (int i = 0; i < 40; ++i)
    ASSERT_EQ(slam.Track(f.gray[i], f.depth[i], i / 30.0).state, TrackingState::kOk);
  EXPECT_NO_THROW(slam.WaitForMapper());
  EXPECT_GT(slam.mapper_stats().keyframes_processed, 0);
}

}  // namespace
}  // namespace mavcore::slam
