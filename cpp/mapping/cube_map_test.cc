#include "mapping/cube_map.h"

#include <gtest/gtest.h>

#include <atomic>
#include <limits>
#include <stdexcept>
#include <thread>

namespace mavcore::mapping {
namespace {

// n copies of one point (the centre of a cube).
std::vector<float> Repeated(float x, float y, float z, int n) {
  std::vector<float> xyz;
  for (int i = 0; i < n; ++i) xyz.insert(xyz.end(), {x, y, z});
  return xyz;
}

const Eigen::Vector3d kCamera(0.05, 0.05, 0.05);

TEST(MappingCubeMap, PointsTurnFreeIntoOccupiedThenObstacle) {
  CubeMapOptions o;
  o.obstacle_threshold = 3;
  CubeMap map(o);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kUnknown);
  auto one = Repeated(0.05f, 0.05f, 1.05f, 1);
  map.Insert(one.data(), 1, kCamera, 0.0);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kOccupied);
  // The ray from the camera crossed cubes z = 0.05 ... 0.95: observed empty.
  for (int k = 0; k < 10; ++k)
    EXPECT_EQ(map.StateAt({0.05, 0.05, 0.05 + 0.1 * k}), CubeState::kFree);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.15}), CubeState::kUnknown);
  map.Insert(one.data(), 1, kCamera, 0.1);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kOccupied);
  map.Insert(one.data(), 1, kCamera, 0.2);
  const std::optional<Cube> cube = map.Find(Eigen::Vector3d(0.05, 0.05, 1.05));
  ASSERT_TRUE(cube.has_value());
  EXPECT_EQ(cube->state, CubeState::kObstacle);
  EXPECT_EQ(cube->inliers, 3u);
  EXPECT_EQ(cube->last_camera, kCamera.cast<float>());
  EXPECT_DOUBLE_EQ(cube->last_time, 0.2);
}

TEST(MappingCubeMap, ThesisCountingNeverClearsACube) {
  CubeMapOptions o;
  o.free_weight = 0.0;
  CubeMap map(o);
  auto near = Repeated(0.05f, 0.05f, 0.55f, 1);
  auto far = Repeated(0.05f, 0.05f, 1.05f, 1);
  map.Insert(near.data(), 1, kCamera, 0.0);
  for (int k = 1; k <= 5; ++k) map.Insert(far.data(), 1, kCamera, 0.1 * k);  // rays cross it
  EXPECT_EQ(map.StateAt({0.05, 0.05, 0.55}), CubeState::kOccupied);
}

TEST(MappingCubeMap, RaysThroughACubeWearItsCountDown) {
  CubeMapOptions o;
  o.obstacle_threshold = 3;
  o.free_weight = 1.0;  // one inlier a ray, to follow the count step by step
  CubeMap map(o);
  auto near = Repeated(0.05f, 0.05f, 0.55f, 4);
  auto far = Repeated(0.05f, 0.05f, 1.05f, 1);
  map.Insert(near.data(), 4, kCamera, 0.0);
  ASSERT_EQ(map.StateAt({0.05, 0.05, 0.55}), CubeState::kObstacle);
  const CubeState expected[] = {CubeState::kObstacle, CubeState::kOccupied, CubeState::kOccupied,
                                CubeState::kFree};
  for (int k = 0; k < 4; ++k) {
    map.Insert(far.data(), 1, kCamera, 0.1 * (k + 1));  // 4 - (k + 1) inliers left
    EXPECT_EQ(map.StateAt({0.05, 0.05, 0.55}), expected[k]) << k;
  }
  // Points and rays of one cloud add up: 2 points in, 1 ray through.
  std::vector<float> both = Repeated(0.05f, 0.05f, 0.55f, 2);
  both.insert(both.end(), far.begin(), far.end());
  map.Insert(both.data(), 3, kCamera, 1.0);
  EXPECT_EQ(map.Find(Eigen::Vector3d(0.05, 0.05, 0.55))->inliers, 1u);
}

TEST(MappingCubeMap, DefaultWeightNeedsManyRaysPerPoint) {
  CubeMap map;  // free_weight 0.1
  auto near = Repeated(0.05f, 0.05f, 0.55f, 5);
  map.Insert(near.data(), 5, kCamera, 0.0);
  auto far = Repeated(0.05f, 0.05f, 1.05f, 4);  // 4 rays: round(0.4) = 0 lost
  map.Insert(far.data(), 4, kCamera, 0.1);
  EXPECT_EQ(map.Find(Eigen::Vector3d(0.05, 0.05, 0.55))->inliers, 5u);
  far = Repeated(0.05f, 0.05f, 1.05f, 20);  // 20 rays: 2 lost
  map.Insert(far.data(), 20, kCamera, 0.2);
  EXPECT_EQ(map.Find(Eigen::Vector3d(0.05, 0.05, 0.55))->inliers, 3u);
}

TEST(MappingCubeMap, TargetAndIgnoredCubesAlongTheRay) {
  CubeMap map;
  auto wall = Repeated(0.05f, 0.05f, 0.55f, 20);  // an obstacle on the way
  map.Insert(wall.data(), 20, kCamera, 0.0);
  ASSERT_EQ(map.StateAt({0.05, 0.05, 0.55}), CubeState::kObstacle);
  auto target = Repeated(0.05f, 0.05f, 2.05f, 1);
  map.MarkTarget(target.data(), 1, kCamera, 0.1);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 2.05}), CubeState::kTarget);
  // Every cube between the view point and the target is ignored, the obstacle included.
  for (int k = 0; k < 20; ++k)
    EXPECT_EQ(map.StateAt({0.05, 0.05, 0.05 + 0.1 * k}), CubeState::kIgnored) << k;
  // Points keep counting in ignored and target cubes without changing their state.
  map.Insert(target.data(), 1, {1.05, 0.05, 0.05}, 0.2);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 2.05}), CubeState::kTarget);
  EXPECT_EQ(map.Find(Eigen::Vector3d(0.05, 0.05, 2.05))->inliers, 1u);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 0.55}), CubeState::kIgnored);
}

TEST(MappingCubeMap, VanishingDropsStaleCubesByTime) {
  CubeMapOptions o;
  o.vanish_time = 1.0;
  CubeMap map(o);
  auto a = Repeated(0.05f, 0.05f, 1.05f, 1);
  auto b = Repeated(1.05f, 0.05f, 1.05f, 1);
  map.Insert(a.data(), 1, kCamera, 0.0);
  map.Insert(b.data(), 1, {1.05, 0.05, 0.05}, 0.9);  // a ray that shares no cube with a's
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kOccupied);
  map.UpdatePose(kCamera, 1.5);
  EXPECT_EQ(map.Vanish(), 11u);  // cube a and the 10 free cubes of its ray
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kUnknown);
  EXPECT_EQ(map.StateAt({1.05, 0.05, 1.05}), CubeState::kOccupied);
}

TEST(MappingCubeMap, VanishingDropsStaleCubesByTravelledDistance) {
  CubeMapOptions o;
  o.vanish_distance = 2.0;
  o.mark_free = false;
  CubeMap map(o);
  auto a = Repeated(0.05f, 0.05f, 1.05f, 1);
  map.Insert(a.data(), 1, kCamera, 0.0);
  // Travel 1.5 m there and back: 3 m on the odometer though the vehicle is back home.
  map.UpdatePose(kCamera + Eigen::Vector3d(1.5, 0, 0), 1.0);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kOccupied);
  map.UpdatePose(kCamera, 2.0);
  EXPECT_DOUBLE_EQ(map.odometer(), 3.0);
  EXPECT_EQ(map.Vanish(), 1u);
  EXPECT_EQ(map.size(), 0u);
}

TEST(MappingCubeMap, QueriesAlongASegmentAndInABox) {
  CubeMap map;
  auto a = Repeated(0.05f, 0.05f, 1.05f, 1);
  map.Insert(a.data(), 1, kCamera, 0.0);
  const auto line = map.Along({0.05, 0.05, 0.05}, {0.05, 0.05, 1.25});
  ASSERT_EQ(line.size(), 13u);
  EXPECT_EQ(line[10].second.state, CubeState::kOccupied);
  EXPECT_EQ(line[12].second.state, CubeState::kUnknown);  // not stored
  EXPECT_NEAR(map.Centre(line[12].first).z(), 1.25, 1e-6);
  const auto in_box = map.InBox({-0.2, -0.2, 0.5}, {0.2, 0.2, 1.2});
  EXPECT_EQ(in_box.size(), 6u);  // z = 0.55 ... 1.05 on the ray
  EXPECT_EQ(map.Snapshot().size(), map.size());
  EXPECT_THROW(map.InBox({1, 1, 1}, {0, 0, 0}), std::invalid_argument);
}

TEST(MappingCubeMap, OneThreadInsertsWhileAnotherQueries) {
  CubeMap map;
  std::atomic<bool> done{false};
  std::thread planner([&] {
    // At least 100 queries, and on until the inserts are done, whatever the scheduling.
    for (int queries = 0; queries < 100 || !done; ++queries) {
      EXPECT_EQ(map.Along(kCamera, {0.05, 0.05, 2.05}).size(), 21u);
      const auto cubes = map.Snapshot();
      for (const auto& [key, cube] : cubes) EXPECT_NE(cube.state, CubeState::kUnknown);
    }
  });
  for (int k = 0; k < 300; ++k) {
    auto wall = Repeated(0.05f + 0.1f * (k % 7), 0.05f, 1.05f + 0.1f * (k % 5), 3);
    map.Insert(wall.data(), 3, kCamera, 0.01 * k);
  }
  done = true;
  planner.join();
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kObstacle);
}

TEST(MappingCubeMap, RejectsBadInput) {
  CubeMapOptions o;
  o.cube_size = -1.0;
  EXPECT_THROW(CubeMap{o}, std::invalid_argument);
  CubeMap map;
  auto a = Repeated(0.05f, 0.05f, 1.05f, 1);
  map.Insert(a.data(), 1, kCamera, 1.0);
  EXPECT_THROW(map.Insert(a.data(), 1, kCamera, 0.5), std::invalid_argument);  // time going back
  // A cloud or a target with a NaN point is refused before the vehicle moves.
  std::vector<float> bad = Repeated(0.05f, 0.05f, 1.05f, 2);
  bad[4] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(map.Insert(bad.data(), 2, kCamera + Eigen::Vector3d(1, 0, 0), 2.0),
               std::invalid_argument);
  EXPECT_THROW(map.MarkTarget(bad.data(), 2, kCamera + Eigen::Vector3d(1, 0, 0), 2.0),
               std::invalid_argument);
  EXPECT_DOUBLE_EQ(map.odometer(), 0.0);
  EXPECT_DOUBLE_EQ(map.time(), 1.0);
  EXPECT_EQ(map.StateAt({0.05, 0.05, 1.05}), CubeState::kOccupied);
}

}  // namespace
}  // namespace mavcore::mapping
