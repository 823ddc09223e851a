// Concurrent tracking and mapping: the threaded mapper writes the map while two
// trackers (two cameras, one map) read it from their own threads; with them a
// thread saving the map, and the occupancy and cube maps fed with the tracked
// frames while other threads query and save them. Built in a ThreadSanitizer tree
// this is the race test of the SLAM core and the maps.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "mapping/cube_map.h"
#include "mapping/occupancy.h"
#include "slam/system.h"
#include "slam/test_scene.h"

namespace mavcore::slam {
namespace {

const Intrinsics K{262.5, 262.5, 159.5, 119.5, 320, 240};

// Two cameras swaying side by side in one room: their images and depth.
struct TwoCameras {
  std::vector<Pose> second;
  std::vector<cv::Mat> g1, d1, g2, d2;
};

TwoCameras Render(int frames) {
  TwoCameras c;
  testing::Room room(2);
  const auto first = testing::SwayTrajectory(frames, 2.0);
  c.second = testing::SwayTrajectory(frames, 1.3);
  for (Pose& T : c.second) T.translation() += Eigen::Vector3d(0.15, 0.0, 0.1);
  for (size_t i = 0; i < first.size(); ++i) {
    cv::Mat g, d;
    room.Render(K, first[i], &g, &d);
    c.g1.push_back(g);
    c.d1.push_back(d);
    room.Render(K, c.second[i], &g, &d);
    c.g2.push_back(g);
    c.d2.push_back(d);
  }
  return c;
}

SlamOptions RaceOptions() {
  SlamOptions options;
  options.mode = DepthMode::kRgbd;
  options.mapper.synchronous = false;
  options.mapper.global_ba_interval = 3;
  options.tracker.min_inliers = 15;
  return options;
}

// Starts the map with camera 1's first frame and registers camera 2; returns its id.
int Start(SlamSystem& slam, const TwoCameras& c) {
  EXPECT_EQ(slam.Track(c.g1[0], c.d1[0], 0.0).state, TrackingState::kOk);
  const int other = slam.AddTracker(K);
  slam.SetTrackerPose(other, c.second[0]);
  return other;
}

TEST(SlamRace, TwoTrackersAndTheMapperThreadShareOneMap) {
  // OpenCV's own worker pool is not instrumented: keep its calls on this thread.
  cv::setNumThreads(0);
  const TwoCameras c = Render(40);
  const auto& g1 = c.g1;
  const auto& d1 = c.d1;
  const auto& g2 = c.g2;
  const auto& d2 = c.d2;
  const SlamOptions options = RaceOptions();
  SlamSystem slam(K, options);
  const int other = Start(slam, c);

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

// World points of a depth image (every 8th pixel), for the maps.
std::vector<float> Cloud(const Intrinsics& K, const cv::Mat& depth, const Pose& T_world_cam) {
  std::vector<float> xyz;
  for (int v = 0; v < depth.rows; v += 8) {
    for (int u = 0; u < depth.cols; u += 8) {
      const float z = depth.at<float>(v, u);
      if (!(z > 0)) continue;
      const Eigen::Vector3d p = T_world_cam * K.Backproject(Eigen::Vector2d(u, v), z);
      xyz.insert(xyz.end(),
                 {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
    }
  }
  return xyz;
}

TEST(SlamRace, SaveAndMapReadersWhileTwoTrackersInsertFrames) {
  cv::setNumThreads(0);
  const TwoCameras c = Render(30);
  const SlamOptions options = RaceOptions();
  SlamSystem slam(K, options);
  const int other = Start(slam, c);
  mapping::OccupancyOptions occupancy_options;
  occupancy_options.max_range = 4.0;
  mapping::OccupancyMap occupancy(occupancy_options);
  mapping::CubeMapOptions cube_options;
  cube_options.vanish_time = 0.5;
  mapping::CubeMap cubes(cube_options);

  std::atomic<int> running{2};
  // The trackers insert their tracked frames into the maps, as the map builder does.
  const auto track = [&](int id, const std::vector<cv::Mat>& g, const std::vector<cv::Mat>& d,
                         size_t from, int* ok) {
    for (size_t i = from; i < g.size(); ++i) {
      const TrackingResult r = slam.Track(g[i], d[i], i / 30.0, id);
      if (r.state != TrackingState::kOk) continue;
      ++*ok;
      const std::vector<float> xyz = Cloud(K, d[i], r.T_world_cam);
      occupancy.Insert(xyz.data(), xyz.size() / 3, r.T_world_cam.translation());
      if (id != 0) continue;  // the cube map follows one vehicle (its clock)
      cubes.Insert(xyz.data(), xyz.size() / 3, r.T_world_cam.translation(), i / 30.0);
      cubes.Vanish();
    }
    --running;
  };
  int ok1 = 0, ok2 = 0, saves = 0;
  size_t queries = 0;
  const std::string map_path = ::testing::TempDir() + "race.mavmap";
  const std::string bt_path = ::testing::TempDir() + "race.bt";
  std::thread t1(track, 0, std::cref(c.g1), std::cref(c.d1), 1, &ok1);
  std::thread t2(track, other, std::cref(c.g2), std::cref(c.d2), 0, &ok2);
  std::thread saver([&] {
    while (running > 0 && saves < 4) {  // each save flushes megabytes to the disk
      slam.Save(map_path);
      ++saves;
    }
  });
  std::thread readers([&] {
    const Eigen::Vector3d a(0, 0, 0), b(0.5, 0.2, 3.0);
    for (int round = 0; running > 0; ++round) {
      queries += occupancy.At(b) == mapping::Occupancy::kOccupied;
      queries += occupancy.Along(a, b).size() + occupancy.Cells(mapping::Occupancy::kFree).size();
      queries += occupancy.num_leaves() + occupancy.memory_bytes();
      queries += cubes.Along(a, b).size() + cubes.InBox(-b, b).size() + cubes.Snapshot().size();
      queries += static_cast<size_t>(cubes.StateAt(b)) + cubes.size();
      if (round % 20 == 0) occupancy.Save(bt_path);
    }
  });
  t1.join();
  t2.join();
  saver.join();
  readers.join();
  slam.WaitForMapper();
  EXPECT_GT(ok1, 20);
  EXPECT_GT(ok2, 20);
  EXPECT_GT(saves, 0);
  EXPECT_GT(queries, 0u);
  // What was saved last is a complete map and a complete occupancy file.
  const auto loaded = SlamSystem::Load(map_path, options);
  auto lock = loaded->map()->ReadLock();
  EXPECT_GE(loaded->map()->keyframes.size(), 1u);
  EXPECT_GT(mapping::OccupancyMap::Load(bt_path)->num_leaves(), 0u);
}

}  // namespace
}  // namespace mavcore::slam
